"""The study's figures: difference histograms, score maps, seed and distance plots, reference maps."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from cskill.domain import Domain
from cskill.figure import subplots
from cskill.network_file import Network
from cskill.networks import ARCHS
from cskill.study.results import Analysis
from cskill.study.runs import UNFINISHED
from cskill.study.stats import groups_of, paired

# ((group a, group b), [(network a, network b), ...], what the pairs are); a group's name may hold "-" (ppo-cs)
PairSet = list[tuple[tuple[str, str], list[tuple[int, int]], str]]


def difference_histograms(table, domain: Domain, pairs: PairSet):
    """The paper's Figures 3-5: per pair (rows) and objective (columns), the per-episode differences."""
    rows = max(len(pairs), 1)
    fig, axes = subplots(rows, 2, figsize=(9, 2.8 * rows), squeeze=False, dpi=90)
    for r, ((a, b), nets, what) in enumerate(pairs):
        a, b = a.upper(), b.upper()
        for j, ob in enumerate(domain.objectives):
            d = np.concatenate([paired(table, ia, ib, f"f{j}") for ia, ib in nets])
            ax = axes[r, j]
            lo, hi = np.percentile(d, [0.5, 99.5])
            inside = d[(d >= lo) & (d <= hi)]
            ax.hist(inside, bins=_bins(inside), color="tab:blue", alpha=0.85)
            ax.axvline(0, color="k", linestyle="--", linewidth=1)
            side = "left" if ob.sense.value == "min" else "right"
            ax.set_title(f"{a} - {b}: {ob.name} ({side} is better for {a})", fontsize=9)
            ax.set_xlabel(
                f"difference per episode\n({what};\n{len(d)} episodes, "
                f"{len(d) - len(inside)} outside the central 99 % not drawn)",
                fontsize=7,
            )
    fig.tight_layout()
    return fig


def _bins(d: np.ndarray):
    """Unit-wide bins centred on the integers for integer data of small range, else 60 bins."""
    if len(d) and np.all(d == np.round(d)) and np.ptp(d) <= 80:
        return np.arange(d.min() - 0.5, d.max() + 1.5)
    return 60


def score_maps(table, nets: list[Network], domain: Domain, column: str, name: str, sense: str):
    """Mean of one column for each group (averaged over seeds) over every pair of parameter axes."""
    names = domain.names
    groups = groups_of(nets)
    axis_pairs = list(itertools.combinations(range(len(names)), 2))
    fig, axes = subplots(
        len(groups),
        len(axis_pairs),
        figsize=(3.1 * len(axis_pairs), 3.0 * len(groups)),
        squeeze=False,
        dpi=80,
        layout="constrained",
    )
    values = table[column]
    lo, hi = np.percentile(values, [2, 98])
    for r, (g, idx) in enumerate(groups.items()):
        mask = np.isin(table["network"], idx)
        for c, (i, j) in enumerate(axis_pairs):
            xi, xj = table[names[i]][mask], table[names[j]][mask]
            ui, uj = np.unique(xi), np.unique(xj)
            ii, jj = np.searchsorted(ui, xi), np.searchsorted(uj, xj)
            total = np.zeros((len(uj), len(ui)))
            count = np.zeros_like(total)
            np.add.at(total, (jj, ii), values[mask])
            np.add.at(count, (jj, ii), 1)
            ax = axes[r, c]
            im = ax.imshow(
                total / np.maximum(count, 1),
                origin="lower",
                aspect="auto",
                vmin=lo,
                vmax=hi,
                cmap="viridis_r" if sense == "min" else "viridis",
                extent=(ui[0], ui[-1], uj[0], uj[-1]),
            )
            _mark_training_box(ax, domain, names[i], names[j])
            ax.set_xlabel(names[i], fontsize=8)
            ax.set_ylabel(names[j], fontsize=8)
            ax.set_title(f"{g.upper()} ({len(idx)} seeds): {name}", fontsize=9)
    fig.colorbar(im, ax=axes, shrink=0.6, label=f"mean {name} ({sense})")
    return fig


def arch_order(archs) -> list[str]:
    """The paper's architectures first, in its order, then the others (the baselines) by name."""
    order = list(ARCHS)
    return sorted(archs, key=lambda a: (order.index(a) if a in order else len(order), a))


def seed_plot(analysis: Analysis, domain: Domain):
    """What the claim is decided on: each training seed's mean over the grid, per group (filled: runs that met
    their rule; hollow: ``-unfinished``), with the group's mean and its 95 % bootstrap interval, per objective;
    one colour per architecture."""
    arch = {g: g.removesuffix(UNFINISHED) for g in analysis.groups}
    archs = arch_order(set(arch.values()))
    groups = sorted(analysis.groups, key=lambda g: (archs.index(arch[g]), g.endswith(UNFINISHED)))
    fig, axes = subplots(
        1,
        len(domain.objectives),
        figsize=(max(4.2, 0.9 * len(groups) + 1.5) * len(domain.objectives), 3.6),
        squeeze=False,
        dpi=90,
        layout="constrained",
    )
    rng = np.random.default_rng(0)  # the horizontal jitter of the dots only
    for j, ob in enumerate(domain.objectives):
        ax = axes[0, j]
        for x, g in enumerate(groups):
            e = analysis.groups[g][ob.name]
            y = np.array(e.values())
            colour = f"C{archs.index(arch[g]) % 10}"
            ax.scatter(
                x + rng.uniform(-0.12, 0.12, len(y)),
                y,
                s=24,
                zorder=3,
                edgecolors=colour,
                facecolors="none" if g.endswith(UNFINISHED) else colour,
            )
            ax.plot([x - 0.25, x + 0.25], [e.mean] * 2, color="k", linewidth=1.5, zorder=2)
            lo, hi = e.ci95 or (None, None)
            if lo is not None and hi is not None and np.isfinite(lo) and np.isfinite(hi):
                ax.plot([x, x], [lo, hi], color="k", linewidth=0.8, zorder=2)
        labels = [f"{arch[g]}\n{'missed' if g.endswith(UNFINISHED) else 'met'}" for g in groups]
        ax.set_xticks(range(len(groups)), labels, fontsize=7)
        ax.set_xlim(-0.6, len(groups) - 0.4)
        ax.set_ylabel(f"mean {ob.name} over the test grid", fontsize=8)
        better = "lower" if ob.sense.value == "min" else "higher"
        ax.set_title(f"{ob.name} per training seed ({better} is better)", fontsize=9)
    fig.suptitle(
        "dots: training seeds (met / missed: the run's stopping rule; hollow: missed); bar: the group's "
        "mean; line: its 95 % bootstrap interval",
        fontsize=8,
    )
    return fig


def distance_plot(bd: dict, domain: Domain):
    """Each architecture's score by how far out of the training ranges a test point lies (``by_distance``): per
    objective, the mean over its seeds of each seed's mean in the shell, with the seeds' standard deviation;
    every run counts, met rule or not."""
    from cskill.study.stats import SHELLS

    shells = [k for k in SHELLS if bd["points"][k]]
    archs = arch_order(bd["groups"])
    panels = [(ob.name, ob.sense.value) for ob in domain.objectives] + (
        [("safe_share", "max")] if "safety" in bd else []
    )
    fig, axes = subplots(1, len(panels), figsize=(4.6 * len(panels), 3.6), squeeze=False, dpi=90, layout="constrained")
    for j, (name, sense) in enumerate(panels):
        ax = axes[0, j]
        scale = 100.0 if name == "safe_share" else 1.0
        for a_i, a in enumerate(archs):
            e = bd["groups"][a][name]
            x = np.arange(len(shells)) + (a_i - (len(archs) - 1) / 2) * 0.06
            ax.errorbar(
                x,
                [scale * e[k]["mean"] for k in shells],
                yerr=[scale * e[k]["std"] for k in shells],
                marker="o",
                markersize=4,
                capsize=2,
                linewidth=1.2,
                color=f"C{a_i % 10}",
                label=f"{a} ({len(e[shells[0]]['per_seed'])} seeds)",
            )
        ax.set_xticks(range(len(shells)), [f"{k}\n({points_label(bd['points'][k])})" for k in shells], fontsize=7)
        better = "lower" if sense == "min" else "higher"
        if name == "safe_share":
            ax.set_ylabel(f"% of test episodes with {bd['safety']}", fontsize=8)
            ax.set_title(f"episodes meeting the safety rule ({better} is better)", fontsize=9)
        else:
            ax.set_ylabel(f"mean {name} per test episode", fontsize=8)
            ax.set_title(f"{name} ({better} is better)", fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle(
        "by distance from the training ranges (largest over parameters, 1 = the generalization range's "
        "edge); every run; bars: std over seeds",
        fontsize=8,
    )
    return fig


def reference_maps(points: np.ndarray, arrays: dict, domain: Domain):
    """Per grid point: the planner's feasibility and each group's normalized f0 (0 = heuristic, 1 = planner),
    over every pair of parameter axes (medians over the other axes, NaN points left out); and their histograms."""
    names = domain.names
    rows = ["feasible"] + [k for k in arrays if k.startswith("normalized_")]
    axis_pairs = list(itertools.combinations(range(len(names)), 2))
    fig, axes = subplots(
        len(rows),
        len(axis_pairs) + 1,
        figsize=(3.1 * (len(axis_pairs) + 1), 3.0 * len(rows)),
        squeeze=False,
        dpi=80,
        layout="constrained",
    )
    for r, key in enumerate(rows):
        values = arrays[key].astype(np.float64)
        for c, (i, j) in enumerate(axis_pairs):
            ui, uj = np.unique(points[:, i]), np.unique(points[:, j])
            ii, jj = np.searchsorted(ui, points[:, i]), np.searchsorted(uj, points[:, j])
            grid = np.full((len(uj), len(ui)), np.nan)
            for a in range(len(uj)):  # the median per cell: normalized scores have long tails
                for b in range(len(ui)):
                    cell = values[(jj == a) & (ii == b)]
                    cell = cell[np.isfinite(cell)]
                    if len(cell):
                        grid[a, b] = np.median(cell)
            ax = axes[r, c]
            im = ax.imshow(
                grid,
                origin="lower",
                aspect="auto",
                vmin=0,
                vmax=1,
                cmap="RdYlGn",
                extent=(ui[0], ui[-1], uj[0], uj[-1]),
            )
            _mark_training_box(ax, domain, names[i], names[j])
            ax.set_xlabel(names[i], fontsize=8)
            ax.set_ylabel(names[j], fontsize=8)
            title = (
                "planner solves the world (share)"
                if key == "feasible"
                else f"{key[11:].upper()}: normalized {domain.obj_names[0]}"
            )
            ax.set_title(title, fontsize=9)
        ax = axes[r, -1]
        finite = values[np.isfinite(values)]
        ax.hist(np.clip(finite, -1, 2), bins=30, color="tab:green" if key == "feasible" else "tab:blue")
        ax.set_title(f"distribution ({len(finite)} points; clipped to [-1, 2])", fontsize=8)
    fig.colorbar(im, ax=axes, shrink=0.6, label="0 = heuristic, 1 = planner")
    return fig


def points_label(n: int) -> str:
    return f"{n} point" if n == 1 else f"{n} points"


def _mark_training_box(ax, domain: Domain, x: str, y: str) -> None:
    (x0, x1), (y0, y1) = domain.cfg.parameters[x].train, domain.cfg.parameters[y].train
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="w", linewidth=1)


def save(fig, path: Path) -> None:
    """Save a figure as PNG and close it."""
    from cskill.checkpoint import savefig_atomic

    savefig_atomic(fig, path, bbox_inches="tight")
