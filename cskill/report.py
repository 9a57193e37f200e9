"""The study's figures (difference histograms, score maps) and its Markdown summary."""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cskill.domain import Domain  # noqa: E402
from cskill.study import PAIRS, Network, paired  # noqa: E402


def difference_histograms(table, nets: list[Network], domain: Domain):
    """The paper's Figures 3-5: per pair (rows) and objective (columns), per-episode differences, pooled over seeds."""
    by = {(n.arch, n.seed): i for i, n in enumerate(nets)}
    pairs = [(a, b) for a, b in PAIRS if {s for x, s in by if x == a} & {s for x, s in by if x == b}]
    fig, axes = plt.subplots(max(len(pairs), 1), 2, figsize=(9, 2.8 * max(len(pairs), 1)), squeeze=False, dpi=90)
    for r, (a, b) in enumerate(pairs):
        seeds = sorted({s for x, s in by if x == a} & {s for x, s in by if x == b})
        for j, ob in enumerate(domain.objectives):
            d = np.concatenate([paired(table, by[(a, s)], by[(b, s)], f"f{j}") for s in seeds])
            ax = axes[r, j]
            lo, hi = np.percentile(d, [0.5, 99.5])
            inside = d[(d >= lo) & (d <= hi)]
            ax.hist(inside, bins=_bins(inside), color="tab:blue", alpha=0.85)
            ax.axvline(0, color="k", linestyle="--", linewidth=1)
            better = "left" if ob["sense"] == "min" else "right"
            ax.set_title(f"{a.upper()} - {b.upper()}: {ob['name']} ({better} is better for {a.upper()})", fontsize=9)
            ax.set_xlabel(f"difference per episode\n({len(seeds)} seed pair(s), {len(d)} episodes; "
                          f"{len(d) - len(inside)} outside the central 99 % not drawn)", fontsize=7)
    fig.tight_layout()
    return fig


def _bins(d: np.ndarray):
    """Unit-wide bins centred on the integers for integer data of small range, else 60 bins."""
    if len(d) and np.all(d == np.round(d)) and np.ptp(d) <= 80:
        return np.arange(d.min() - 0.5, d.max() + 1.5)
    return 60


def score_maps(table, nets: list[Network], domain: Domain, objective: int):
    """Mean score of each architecture (averaged over seeds) over every pair of parameter axes."""
    names = domain.names
    archs = sorted({n.arch for n in nets})
    axis_pairs = list(itertools.combinations(range(len(names)), 2))
    fig, axes = plt.subplots(len(archs), len(axis_pairs), figsize=(3.1 * len(axis_pairs), 3.0 * len(archs)),
                             squeeze=False, dpi=80, layout="constrained")
    ob = domain.objectives[objective]
    values = table[f"f{objective}"]
    lo, hi = np.percentile(values, [2, 98])
    for r, arch in enumerate(archs):
        mask = np.isin(table["network"], [i for i, n in enumerate(nets) if n.arch == arch])
        for c, (i, j) in enumerate(axis_pairs):
            xi, xj = table[names[i]][mask], table[names[j]][mask]
            ui, uj = np.unique(xi), np.unique(xj)
            ii, jj = np.searchsorted(ui, xi), np.searchsorted(uj, xj)
            total = np.zeros((len(uj), len(ui)))
            count = np.zeros_like(total)
            np.add.at(total, (jj, ii), values[mask])
            np.add.at(count, (jj, ii), 1)
            grid = total / np.maximum(count, 1)
            ax = axes[r, c]
            im = ax.imshow(grid, origin="lower", aspect="auto", vmin=lo, vmax=hi,
                           cmap="viridis_r" if ob["sense"] == "min" else "viridis",
                           extent=(ui[0], ui[-1], uj[0], uj[-1]))
            _mark_training_box(ax, domain, names[i], names[j])
            ax.set_xlabel(names[i], fontsize=8)
            ax.set_ylabel(names[j], fontsize=8)
            ax.set_title(f"{arch.upper()}: {ob['name']}", fontsize=9)
    fig.colorbar(im, ax=axes, shrink=0.6, label=f"mean {ob['name']} ({ob['sense']})")
    return fig


def _mark_training_box(ax, domain: Domain, x: str, y: str) -> None:
    (x0, x1), (y0, y1) = domain.cfg["parameters"][x]["train"], domain.cfg["parameters"][y]["train"]
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="w", linewidth=1)


def markdown(domain: Domain, nets: list[Network], comparison: dict, summary: dict, n_episodes: int,
             seconds: float, behaviour: dict | None, figures: list[str]) -> str:
    """The study's summary page."""
    lines = [f"# Generalization study: {domain.name}", "",
             f"{len(nets)} networks x {n_episodes} paired test episodes (all parameters varied at once over the "
             f"generalization ranges); {seconds:.0f} s.", "", "## Networks", "", "| network | run |", "|---|---|"]
    lines += [f"| {n.label} | `{n.run}` |" for n in nets]
    lines += ["", "## Scores per architecture (mean over test episodes; mean +- std across seeds)", "",
              "| arch | " + " | ".join(ob["name"] + f" ({ob['sense']})" for ob in domain.objectives) + " | seeds |",
              "|---|" + "---|" * (len(domain.objectives) + 1)]
    for arch, s in summary.items():
        cells = [f"{s[ob['name']]['mean']:.3f} +- {s[ob['name']]['std']:.3f}" for ob in domain.objectives]
        lines.append(f"| {arch} | " + " | ".join(cells) + f" | {len(s[domain.obj_names[0]]['per_seed'])} |")
    lines += ["", "## Paired comparisons (Wilcoxon signed-rank over episodes, pooled over seed pairs)", ""]
    if not comparison:
        lines.append("None: the study has one architecture; give runs of two or more (cs, c, s) to compare them.")
    else:
        lines += ["| pair | objective | median diff | mean diff | effect (rank-biserial) | p | first wins on seeds |",
                  "|---|---|---|---|---|---|---|"]
    for pair, entry in comparison.items():
        for name, e in entry.items():
            p = e["pooled"]
            lines.append(f"| {pair} | {name} | {p['median_diff']:.3f} | {p['mean_diff']:.3f} | {p['effect']:+.3f} "
                         f"| {p['p']:.2g} | {e['first_wins_on']}/{len(e['seeds'])} |")
    if behaviour:
        lines += ["", "## Behaviour analysis (the paper's Table 3 layout)", "", behaviour["table_md"], "",
                  "Action use on the behaviour task:", "", behaviour["actions_md"]]
    lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def save(fig, path: Path) -> None:
    """Save a figure as PNG and close it."""
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
