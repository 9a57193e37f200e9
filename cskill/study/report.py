"""The study's figures (difference histograms, score maps) and its Markdown summary."""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cskill.domain import Domain  # noqa: E402
from cskill.network_file import Network  # noqa: E402
from cskill.study.runs import UNFINISHED  # noqa: E402
from cskill.study.stats import columns, groups_of, paired  # noqa: E402

# (pair name, [(network a, network b), ...], what the pairs are)
PairSet = list[tuple[str, list[tuple[int, int]], str]]


def difference_histograms(table, domain: Domain, pairs: PairSet):
    """The paper's Figures 3-5: per pair (rows) and objective (columns), the per-episode differences."""
    rows = max(len(pairs), 1)
    fig, axes = plt.subplots(rows, 2, figsize=(9, 2.8 * rows), squeeze=False, dpi=90)
    for r, (name, nets, what) in enumerate(pairs):
        a, b = (x.upper() for x in name.split("-"))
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
    fig, axes = plt.subplots(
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


def _arch_order(archs) -> list[str]:
    """The paper's architectures first, in its order, then the others (the baselines) by name."""
    order = ["cs", "c", "s", "s_large"]
    return sorted(archs, key=lambda a: (order.index(a) if a in order else len(order), a))


def seed_plot(st: dict, domain: Domain):
    """What the claim is decided on: each training seed's mean over the grid, per group (filled: runs that met
    their rule; hollow: ``-unfinished``), with the group's mean and its 95 % bootstrap interval, per objective;
    one colour per architecture."""
    arch = {g: g.removesuffix(UNFINISHED) for g in st["groups"]}
    archs = _arch_order(set(arch.values()))
    groups = sorted(st["groups"], key=lambda g: (archs.index(arch[g]), g.endswith(UNFINISHED)))
    fig, axes = plt.subplots(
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
            e = st["groups"][g][ob.name]
            y = np.array(list(e["per_seed"].values()))
            colour = f"C{archs.index(arch[g]) % 10}"
            ax.scatter(
                x + rng.uniform(-0.12, 0.12, len(y)),
                y,
                s=24,
                zorder=3,
                edgecolors=colour,
                facecolors="none" if g.endswith(UNFINISHED) else colour,
            )
            ax.plot([x - 0.25, x + 0.25], [e["mean"]] * 2, color="k", linewidth=1.5, zorder=2)
            lo, hi = e["ci95"]
            if np.isfinite(lo) and np.isfinite(hi):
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


def distance_plot(st: dict, domain: Domain):
    """Each architecture's score by how far out of the training ranges a test point lies (``by_distance``): per
    objective, the mean over its seeds of each seed's mean in the shell, with the seeds' standard deviation;
    every run counts, met rule or not."""
    from cskill.study.stats import SHELLS

    bd = st["by_distance"]
    shells = [k for k in SHELLS if bd["points"][k]]
    archs = _arch_order(bd["groups"])
    panels = [(ob.name, ob.sense.value) for ob in domain.objectives] + (
        [("safe_share", "max")] if "safety" in bd else []
    )
    fig, axes = plt.subplots(
        1, len(panels), figsize=(4.6 * len(panels), 3.6), squeeze=False, dpi=90, layout="constrained"
    )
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
        ax.set_xticks(range(len(shells)), [f"{k}\n({_points(bd['points'][k])})" for k in shells], fontsize=7)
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
    fig, axes = plt.subplots(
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


def _references(st: dict, domain: Domain) -> list[str]:
    ref = st.get("references")
    if not ref:
        return []
    names = domain.obj_names
    out = ["", "## Against what is achievable (reference controllers on the same episodes)", ""]
    if "grid_points" in ref:
        gp = ref["grid_points"]
        out += [
            f"The references played {gp['played']} of the {gp['of']} grid points (a grid of "
            f"{gp['steps_per_axis']} steps per axis inside the study's); every number of this section, the "
            "networks' included, is over those points only.",
            "",
        ]
    out += ["| reference | " + " | ".join(f"mean {n}" for n in names) + " |", "|---|" + "---|" * len(names)]
    for name, r in ref["references"].items():
        out.append(f"| {name} | " + " | ".join(_f(r["mean"][n]) for n in names) + " |")
    if ref.get("better_than_floor"):
        out += [
            "",
            "Share of the grid points where a group's networks score better than the heuristic (per point: "
            "the network's mean over the point's episodes against the heuristic's; averaged over networks):",
            "",
            "| group | " + " | ".join(names) + " |",
            "|---|" + "---|" * len(names),
        ]
        for g, share in ref["better_than_floor"].items():
            out.append(f"| {g} | " + " | ".join(f"{share[n]:.0%}" for n in names) + " |")
    if "feasible" not in ref:
        return out
    f = ref["feasible"]
    out += [
        "",
        f"Feasible part of the grid ({f['rule']}): {f['points']} of {f['of']} points ({f['share']:.0%}).",
        "",
        f"Normalized {names[0]} per grid point: (network - heuristic) / (planner - heuristic), 0 = the "
        "heuristic, 1 = the planner, undefined where the two score alike; the median is the summary (where "
        "the two references are close, the ratio has long tails).",
        "",
        f"| group | normalized {names[0]}: median | mean | points | share of {names[0]} in worlds the "
        "planner does not solve |",
        "|---|---|---|---|---|",
    ]
    for g, e in ref["groups"].items():
        share = e.get("share_of_f0_in_infeasible_worlds")
        out.append(
            f"| {g} | {_f(e['normalized_median'])} | {_f(e['normalized_mean'])} | {e['normalized_points']} "
            f"| {'n/a' if share is None else f'{share:.0%}'} |"
        )
    for key, title in (
        ("feasible_seed_tests", "Seed-level comparisons on the feasible part only"),
        ("feasible_all_runs_seed_tests", "The same, all runs of each architecture (the secondary analysis's grouping)"),
    ):
        if not ref.get(key):
            continue
        out += [
            "",
            f"{title}:",
            "",
            "| pair | column | mean diff | 95 % interval | permutation p | Hedges' g | P(first seed better) | "
            "first better |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for pair, entry in ref[key].items():
            for name, e in entry.items():
                out.append(
                    f"| {pair} | {name} | {e['mean_diff']:.3f} | [{_f(e['ci95'][0])}, {_f(e['ci95'][1])}] | "
                    f"{_p(e['perm_p'])} | {_f(e.get('hedges_g'))} | {_f(e.get('prob_first_better'))} | "
                    f"{'yes' if e['first_better'] else 'no'} |"
                )
    return out


def _mark_training_box(ax, domain: Domain, x: str, y: str) -> None:
    (x0, x1), (y0, y1) = domain.cfg.parameters[x].train, domain.cfg.parameters[y].train
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="w", linewidth=1)


def _points(n: int) -> str:
    return f"{n} point" if n == 1 else f"{n} points"


def _distance(st: dict, domain: Domain) -> list[str]:
    from cskill.study.stats import SHELLS

    bd = st.get("by_distance")
    if not bd:
        return []
    shells = [k for k in SHELLS if bd["points"][k]]
    out = [
        "",
        "## Outside the training ranges (descriptive)",
        "",
        "Each test point's distance from the training ranges: per parameter, how far beyond the nearer training "
        "bound it lies as a share of the way to the generalization range's edge (0 inside), the largest over the "
        "parameters; the points are grouped as inside every training range and in thirds of the way out. Per "
        "architecture, every run counted (met rule or not): the mean over seeds of each seed's mean in the shell, "
        "+- the seeds' standard deviation. Not a test; it shows where each architecture's scores fall off "
        "(`distance.png`).",
        "",
    ]
    for ob in domain.objectives:
        out += [
            f"{ob.name} ({ob.sense.value}):",
            "",
            "| architecture | " + " | ".join(f"{k} ({_points(bd['points'][k])})" for k in shells) + " |",
            "|---|" + "---|" * len(shells),
        ]
        for a in _arch_order(bd["groups"]):
            e = bd["groups"][a][ob.name]
            out.append(f"| {a} | " + " | ".join(f"{_f(e[k]['mean'])} +- {_f(e[k]['std'])}" for k in shells) + " |")
        out.append("")
    if "safety" in bd:
        out += [
            f"Share of test episodes that meet the safety rule on their own ({bd['safety']}, one episode's "
            "scores against the rule's thresholds):",
            "",
            "| architecture | " + " | ".join(f"{k} ({_points(bd['points'][k])})" for k in shells) + " | whole grid |",
            "|---|" + "---|" * (len(shells) + 1),
        ]
        for a in _arch_order(bd["groups"]):
            e = bd["groups"][a]["safe_share"]
            out.append(
                f"| {a} | "
                + " | ".join(f"{100 * e[k]['mean']:.1f} % +- {100 * e[k]['std']:.1f}" for k in [*shells, "all"])
                + " |"
            )
        out.append("")
    return out


def _f(x: float) -> str:
    return "n/a" if x is None or (isinstance(x, float) and np.isnan(x)) else f"{x:.3f}"


def _p(x: float) -> str:
    return "n/a" if x is None or np.isnan(x) else f"{x:.3g}"


def markdown(domain: Domain, nets: list[Network], st: dict, behaviour: dict | None, figures: list[str]) -> str:
    """The study's summary page from its stats (see :func:`cskill.study.pipeline.run`)."""
    lines = [
        f"# Generalization study: {domain.name}",
        "",
        f"{len(nets)} networks x {st['episodes_per_network']} paired test episodes (all parameters varied at "
        f"once over the generalization ranges); {st['total_seconds']:.0f} s. Training protocol of the runs: "
        f"{', '.join(st['protocols']) or 'unknown'}.",
        "",
    ]
    lines += (
        _networks(nets, domain)
        + _claim(st)
        + _groups(st, domain)
        + _seed_tests(st)
        + _all_runs(st, domain)
        + _paper_view(st)
    )
    lines += _episodes(st) + _distance(st, domain) + _references(st, domain)
    if behaviour:
        lines += [
            "",
            "## Behaviour analysis (the paper's Table 3 layout)",
            "",
            f"Networks: {', '.join(behaviour['chosen'].values())}.",
            "",
            behaviour["table_md"],
            "",
            "Action use on the behaviour task:",
            "",
            behaviour["actions_md"],
        ]
    lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def _networks(nets: list[Network], domain: Domain) -> list[str]:
    names = domain.obj_names
    out = [
        "## Networks",
        "",
        "| network | group | rule met at | "
        + " | ".join(f"validation {n}" for n in names)
        + " | parameters | training env steps | training wall time | run |",
        "|---|---|---|" + "---|" * len(names) + "---|---|---|---|",
    ]
    from cskill.study.runs import group, training_cost

    for n in nets:
        s = n.summary
        at = s.get("rule_met_at")
        unit = s.get("rule_met_at_unit")  # baselines: env steps; evolved runs: a generation
        met = "not met" if at is None else f"{at} {unit}" if unit else str(at)
        val = s.get("validation", {}).get("scores", {})
        cells = [_f(val[k]["mean"]) if k in val else "n/a" for k in names]
        cost = training_cost(s)
        steps = f"{cost[0]:,}" if cost else "n/a"
        wall = f"{cost[1] / 60:.0f} min" if cost else "n/a"
        params = f"{s['n_params']:,}" if "n_params" in s else "n/a"
        out.append(
            f"| {n.label} | {group(n)} | {met} | " + " | ".join(cells) + f" | {params} | {steps} | {wall} | `{n.run}` |"
        )
    out += [
        "",
        "Parameters: the evolved genome's length, or the baseline policy's weights (actor and critic). "
        "Env steps: every step of every rollout of training (evolution: all individuals of all "
        "generations, whose episodes its stopping rule reads; a baseline: its SB3 steps and its rule checks' "
        "episodes). Wall time: the same work, on the machine and cores the run had. Validation is counted "
        "for neither.",
    ]
    return out


def _claim(st: dict) -> list[str]:
    """The paper's claim per analysis, pair and objective (:func:`cskill.study.stats.claim`)."""
    if not st.get("claim"):
        return []
    out = [
        "",
        "## The paper's claim: CS better than C and than S, per objective",
        "",
        "Read off the seed-level tests of this report (the unit is the training seed): **holds** when CS is "
        "better with exact permutation p < 0.05, **reversed** when it is worse with p < 0.05, **not "
        "reproduced** otherwise, **not testable** with fewer than two seeds on a side. No correction for "
        "multiple comparisons; each analysis says how many tests it has. Effect sizes: Hedges' g of the "
        "per-seed means (CS minus the other, in pooled standard deviations: negative when CS scores less) "
        "and the probability that a CS seed beats a seed of the other architecture in the objective's sense "
        "(0.5 = no difference).",
    ]
    for name, c in st["claim"].items():
        out += [
            "",
            f"`{name}`: {c['what']}; {c['tests']} test{'' if c['tests'] == 1 else 's'}.",
            "",
            "| pair | objective | verdict | seeds | mean diff [95 % interval] | permutation p | Hedges' g | "
            "P(CS seed better) |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in c["rows"]:
            ci = r.get("ci95", [float("nan")] * 2)
            diff = f"{r['mean_diff']:.3f} [{_f(ci[0])}, {_f(ci[1])}]" if "mean_diff" in r else "n/a"
            out.append(
                f"| {r['pair']} | {r['objective']} ({r['sense']}) | **{r['verdict']}** | "
                f"{r['seeds'][0]} vs {r['seeds'][1]} | {diff} | {_p(r.get('perm_p', float('nan')))} | "
                f"{_f(r.get('hedges_g'))} | {_f(r.get('prob_first_better'))} |"
            )
    return out


def _groups(st: dict, domain: Domain) -> list[str]:
    cols = [name for _, name in columns(domain)]
    senses = {ob.name: ob.sense.value for ob in domain.objectives}
    out = [
        "",
        "## Scores per group (each network's mean over the test grid; across seeds: mean +- std "
        "[95 % bootstrap interval of the mean], and the median of the networks' medians)",
        "",
        "| group | seeds | " + " | ".join(f"{c} ({senses.get(c, 'metric')})" for c in cols) + " |",
        "|---|---|" + "---|" * len(cols),
    ]
    for g, s in st["groups"].items():
        cells = []
        for c in cols:
            e = s[c]
            ci = "" if np.isnan(e["ci95"][0]) else f" [{e['ci95'][0]:.2f}, {e['ci95'][1]:.2f}]"
            cells.append(f"{e['mean']:.3f} +- {e['std']:.3f}{ci}; median {e['median_of_medians']:.2f}")
        out.append(f"| {g} | {len(s[cols[0]]['per_seed'])} | " + " | ".join(cells) + " |")
    return out


def _why_no_pair(st: dict, what: str) -> str:
    """Why a section that compares two architectures has nothing to show, from the groups the study has."""
    groups = list(st.get("groups", {}))
    met = [g for g in groups if not g.endswith(UNFINISHED)]
    missed = [g for g in groups if g.endswith(UNFINISHED)]
    if not missed:
        return f"None: {what} needs two architectures; this study has {', '.join(groups) or 'none'}."
    if not met:
        return (
            f"None: {what} takes only runs that met their stopping rule, and no run here did "
            f"({', '.join(missed)}); the secondary analysis compares all runs."
        )
    return (
        f"None: {what} takes only runs that met their stopping rule, of two architectures; here only "
        f"{', '.join(met)} did (the others: {', '.join(missed)})."
    )


def _seed_tests(st: dict) -> list[str]:
    out = ["", "## Seed-level comparisons (the unit is the training seed)", ""]
    if not st["seed_tests"]:
        return out + [_why_no_pair(st, "a comparison")]
    out += [
        "Per-seed means of the first group against the second: difference of means with a 95 % bootstrap "
        "interval, exact permutation test on the difference of means, Mann-Whitney U; effect sizes: Hedges' "
        "g and the probability that a seed of the first beats one of the second.",
        "",
        "| pair | column | mean diff | 95 % interval | permutation p | Mann-Whitney U (p) | Hedges' g | "
        "P(first seed better) | first better |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for pair, entry in st["seed_tests"].items():
        for name, e in entry.items():
            ci = f"[{_f(e['ci95'][0])}, {_f(e['ci95'][1])}]"
            out.append(
                f"| {pair} | {name} | {e['mean_diff']:.3f} | {ci} | {_p(e['perm_p'])} | "
                f"{_f(e['mw_U'])} ({_p(e['mw_p'])}) | {_f(e.get('hedges_g'))} | "
                f"{_f(e.get('prob_first_better'))} | {'yes' if e['first_better'] else 'no'} |"
            )
    return out


def _all_runs(st: dict, domain: Domain) -> list[str]:
    """The secondary analysis: every run of an architecture together, met rule or not."""
    if "all_runs" not in st:
        return []
    sub = {"groups": st["all_runs"]["groups"], "seed_tests": st["all_runs"]["seed_tests"]}
    head = [
        "",
        "## Secondary analysis: all runs of each architecture, whether or not they met the rule",
        "",
        "Fixed before any result was seen: the primary analysis above follows the paper (runs that missed "
        "their stopping rule form their own groups); an architecture's runs that missed it in the same "
        "budget are still what it produces, so here they count with the others.",
    ]
    groups = _groups(sub, domain)[1:]
    groups[0] = "### Scores per architecture"
    tests = _seed_tests(sub)[1:]
    tests[0] = "### Seed-level comparisons, all runs"
    view = []
    if "paper_view" in st["all_runs"]:
        view = _paper_view({"groups": sub["groups"], "paper_view": st["all_runs"]["paper_view"]})[1:]
        view[0] = "### The paper's view, all runs (descriptive)"
        view[1:1] = [
            "",
            "Added after the FB study, outside the analysis plan: one network per architecture chosen "
            "by its validation score among all its runs, met rule or not, so that a domain whose runs "
            "missed the rule still has the paper's per-episode differences "
            "(`differences_all_runs.png`). Never used to decide the claim.",
        ]
    return head + [""] + groups + [""] + tests + ([""] + view if view else [])


def _paper_view(st: dict) -> list[str]:
    pv = st["paper_view"]
    out = ["", "## The paper's view (one network per architecture, chosen by its validation score)", ""]
    if not pv["pairs"]:
        return out + [_why_no_pair(st, "the paper's view (validation-chosen networks)")]
    out += [
        f"Chosen: {', '.join(f'{g}: {lab}' for g, lab in pv['chosen'].items())}. Per-episode differences "
        "(Wilcoxon signed-rank, descriptive).",
        "",
        "| pair | objective | median diff | mean diff | effect (rank-biserial) | p |",
        "|---|---|---|---|---|---|",
    ]
    for pair, entry in pv["pairs"].items():
        for name, p in entry.items():
            out.append(
                f"| {pair} | {name} | {p['median_diff']:.3f} | {p['mean_diff']:.3f} | {p['effect']:+.3f} "
                f"| {p['p']:.2g} |"
            )
    return out


def _episodes(st: dict) -> list[str]:
    out = ["", "## Per-episode comparisons of same-seed networks (descriptive; Wilcoxon pooled over seed pairs)", ""]
    if not st["episode_tests"]:
        return out + [_why_no_pair(st, "a per-episode comparison of same-seed networks")]
    out += [
        "| pair | objective | median diff | mean diff | effect (rank-biserial) | p | first wins on seeds |",
        "|---|---|---|---|---|---|---|",
    ]
    for pair, entry in st["episode_tests"].items():
        for name, e in entry.items():
            p = e["pooled"]
            out.append(
                f"| {pair} | {name} | {p['median_diff']:.3f} | {p['mean_diff']:.3f} | {p['effect']:+.3f} "
                f"| {p['p']:.2g} | {e['first_wins_on']}/{len(e['seeds'])} |"
            )
    return out


def save(fig, path: Path) -> None:
    """Save a figure as PNG and close it."""
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
