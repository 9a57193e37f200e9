"""The study's Markdown summary (its figures are :mod:`cskill.study.figures`)."""

from __future__ import annotations

import numpy as np

from cskill.domain import Domain
from cskill.network_file import Network
from cskill.study.figures import PairSet, arch_order, points_label  # noqa: F401
from cskill.study.results import Analysis, StudyResults
from cskill.study.runs import UNFINISHED
from cskill.study.stats import columns

CLAIM_HEADING = "## The paper's claim: CS better than C and than S, per objective"


def _references(ref: dict, domain: Domain) -> list[str]:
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


def _distance(bd: dict, domain: Domain) -> list[str]:
    from cskill.study.stats import SHELLS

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
            "| architecture | " + " | ".join(f"{k} ({points_label(bd['points'][k])})" for k in shells) + " |",
            "|---|" + "---|" * len(shells),
        ]
        for a in arch_order(bd["groups"]):
            e = bd["groups"][a][ob.name]
            out.append(f"| {a} | " + " | ".join(f"{_f(e[k]['mean'])} +- {_f(e[k]['std'])}" for k in shells) + " |")
        out.append("")
    if "safety" in bd:
        out += [
            f"Share of test episodes that meet the safety rule on their own ({bd['safety']}, one episode's "
            "scores against the rule's thresholds):",
            "",
            "| architecture | "
            + " | ".join(f"{k} ({points_label(bd['points'][k])})" for k in shells)
            + " | whole grid |",
            "|---|" + "---|" * (len(shells) + 1),
        ]
        for a in arch_order(bd["groups"]):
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


def _num(x: float | None, fmt: str = ".3f") -> str:
    """A number as the tables print it, or n/a when the study did not compute it."""
    return "n/a" if x is None else format(x, fmt)


def markdown(
    domain: Domain, nets: list[Network], results: StudyResults, behaviour: dict | None, figures: list[str]
) -> str:
    """The study's summary page from its results (see :func:`cskill.study.pipeline.run`)."""
    st = results
    lines = [
        f"# Generalization study: {domain.name}",
        "",
        f"{len(nets)} networks x {st.episodes_per_network} paired test episodes (all parameters varied at "
        f"once over the generalization ranges); {st.total_seconds:.0f} s. Training protocol of the runs: "
        f"{', '.join(st.protocols) or 'unknown'}.",
        "",
    ]
    lines += (
        _networks(nets, domain)
        + claim_lines(st)
        + _groups(st.primary, domain)
        + _seed_tests(st.primary)
        + _all_runs(st, domain)
        + _paper_view(st.primary)
    )
    lines += _episodes(st) + _distance(st.by_distance, domain) + _references(st.references, domain)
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
    from cskill.study.runs import group, is_agent

    for n in nets:
        s = n.summary
        at = None if s is None else s.rule_met_at
        met = "not met" if at is None else f"{at} env steps" if s.is_baseline else str(at)  # a generation's index
        if s is not None and s.stop_early is False and not is_agent(n):  # a fixed budget: the rule decided nothing
            met = f"rule off ({'not met' if at is None else f'met at {at}'}; {s.generations} generations)"
        val = [None if s is None else s.validation_mean(k) for k in names]
        cells = ["n/a" if v is None else _f(v) for v in val]
        cost = None if s is None else s.training_cost()
        steps = f"{cost[0]:,}" if cost else "n/a"
        wall = f"{cost[1] / 60:.0f} min" if cost else "n/a"
        params = f"{s.n_params:,}" if s is not None and s.n_params is not None else "n/a"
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


def claim_lines(results: StudyResults) -> list[str]:
    """The paper's claim per analysis, pair and objective (:func:`cskill.study.stats.claim`): the report's
    section under :data:`CLAIM_HEADING`."""
    if not results.claim:
        return []
    out = [
        "",
        CLAIM_HEADING,
        "",
        "Read off the seed-level tests of this report (the unit is the training seed): **holds** when CS is "
        "better with exact permutation p < 0.05, **reversed** when it is worse with p < 0.05, **not "
        "reproduced** otherwise, **not testable** with fewer than two seeds on a side; the verdict reads the "
        "uncorrected p. Each analysis is one family of tests: beside its uncorrected p, each test has Holm's "
        "adjusted p (the family-wise error rate) and Benjamini-Hochberg's q (the false discovery rate) within "
        "that family. CS's advantage bound: the largest advantage of CS over the other architecture that the "
        "data leave standing (one-sided 95 %, Welch's t on the per-seed means), in the objective's units and "
        "as a share of the other's mean; a negative bound rules out any advantage. Effect sizes: Hedges' g of the "
        "per-seed means (CS minus the other, in pooled standard deviations: negative when CS scores less) "
        "and the probability that a CS seed beats a seed of the other architecture in the objective's sense "
        "(0.5 = no difference). Power: the smallest difference of per-seed means the test detects with 80 % "
        "power at p < 0.05, simulated for normal per-seed means with the pair's pooled spread (inf: with so "
        "few seeds no p below 0.05 exists); a verdict of not reproduced says nothing about differences below "
        "it. The p used is the doubled one-sided one; the |T| >= |t| one is given beside it (they differ only "
        "for unequal groups).",
    ]
    for name, c in results.claim.items():
        out += [
            "",
            f"`{name}`: {c.what}; a family of {c.tests} test{'' if c.tests == 1 else 's'}"
            f"{' (' + c.family + ')' if c.family else ''}.",
            "",
            "| pair | objective | verdict | seeds | mean diff [95 % interval] | uncorrected permutation p "
            "(\\|T\\| p) | Holm p | BH q | CS's advantage: largest compatible (share of the other's mean) | "
            "detectable at 80 % power | Hedges' g | P(CS seed better) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in c.rows:
            ci = r.ci95 or [None, None]
            diff = f"{r.mean_diff:.3f} [{_f(ci[0])}, {_f(ci[1])}]" if r.mean_diff is not None else "n/a"
            out.append(
                f"| {r.pair} | {r.objective} ({r.sense}) | **{r.verdict}** | "
                f"{r.seeds[0]} vs {r.seeds[1]} | {diff} | {_p(r.perm_p)}"
                f"{' (' + _p(r.perm_p_abs) + ')' if r.perm_p_abs is not None else ''} | "
                f"{_p(r.holm_p)} | {_p(r.bh_q)} | {r.bound_text} | "
                f"{_f(r.detectable_80)} | {_f(r.hedges_g)} | {_f(r.prob_first_better)} |"
            )
    return out


def _groups(analysis: Analysis, domain: Domain) -> list[str]:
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
    for g, s in analysis.groups.items():
        cells = []
        for c in cols:
            e = s[c]
            lo, hi = e.ci95 or (None, None)
            ci = "" if lo is None or np.isnan(lo) else f" [{lo:.2f}, {hi:.2f}]"
            cells.append(f"{e.mean:.3f} +- {_num(e.std)}{ci}; median {_num(e.median_of_medians, '.2f')}")
        out.append(f"| {g} | {s[cols[0]].seeds} | " + " | ".join(cells) + " |")
    return out


def _why_no_pair(analysis: Analysis, what: str) -> str:
    """Why a section that compares two architectures has nothing to show, from the groups the study has."""
    groups = list(analysis.groups)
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


def _seed_tests(analysis: Analysis) -> list[str]:
    out = ["", "## Seed-level comparisons (the unit is the training seed)", ""]
    if not analysis.seed_tests:
        return out + [_why_no_pair(analysis, "a comparison")]
    out += [
        "Per-seed means of the first group against the second: difference of means with a 95 % bootstrap "
        "interval, exact permutation test on the difference of means, Mann-Whitney U; effect sizes: Hedges' "
        "g and the probability that a seed of the first beats one of the second.",
        "",
        "| pair | column | mean diff | 95 % interval | permutation p | Mann-Whitney U (p) | Hedges' g | "
        "P(first seed better) | first better |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for pair, entry in analysis.seed_tests.items():
        for name, e in entry.items():
            lo, hi = e.interval
            out.append(
                f"| {pair} | {name} | {_num(e.mean_diff)} | [{_f(lo)}, {_f(hi)}] | {_p(e.perm_p)} | "
                f"{_f(e.mw_U)} ({_p(e.mw_p)}) | {_f(e.hedges_g)} | "
                f"{_f(e.prob_first_better)} | {'yes' if e.first_better else 'no'} |"
            )
    return out


def _all_runs(results: StudyResults, domain: Domain) -> list[str]:
    """The secondary analysis: every run of an architecture together, met rule or not."""
    sub = results.secondary
    if sub is None:
        return []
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
    if sub.paper_view is not None:
        view = _paper_view(sub)[1:]
        view[0] = "### The paper's view, all runs (descriptive)"
        view[1:1] = [
            "",
            "Outside the analysis plan (descriptive): one network per architecture chosen "
            "by its validation score among all its runs, met rule or not, so that a domain whose runs "
            "missed the rule still has the paper's per-episode differences "
            "(`differences_all_runs.png`). Never used to decide the claim.",
        ]
    return head + [""] + groups + [""] + tests + ([""] + view if view else [])


def _paper_view(analysis: Analysis) -> list[str]:
    pv = analysis.paper_view
    out = ["", "## The paper's view (one network per architecture, chosen by its validation score)", ""]
    if not pv["pairs"]:
        return out + [_why_no_pair(analysis, "the paper's view (validation-chosen networks)")]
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


def _episodes(results: StudyResults) -> list[str]:
    out = ["", "## Per-episode comparisons of same-seed networks (descriptive; Wilcoxon pooled over seed pairs)", ""]
    if not results.episode_tests:
        return out + [_why_no_pair(results.primary, "a per-episode comparison of same-seed networks")]
    out += [
        "| pair | objective | median diff | mean diff | effect (rank-biserial) | p | first wins on seeds |",
        "|---|---|---|---|---|---|---|",
    ]
    for pair, entry in results.episode_tests.items():
        for name, e in entry.items():
            p = e["pooled"]
            out.append(
                f"| {pair} | {name} | {p['median_diff']:.3f} | {p['mean_diff']:.3f} | {p['effect']:+.3f} "
                f"| {p['p']:.2g} | {e['first_wins_on']}/{len(e['seeds'])} |"
            )
    return out
