"""The whole verdict in one picture and one table, from the committed studies' stats.json files.

    python tools/forest.py                    # results/forest.png, and the verdict table on stdout

Every CS vs C and CS vs S difference of per-seed means with its 95 % bootstrap interval, per domain, objective
and group (paper protocol, its ablations, the architectures trained by PPO), in each of the two analyses of the
claim (runs that met their rule; all runs). Each is signed so that the right-hand side is the paper's direction
(CS better); the grey band is the difference the test detects with 80 % power (smaller ones go unseen).
``make results`` writes it; ``tests/test_results.py`` checks that its numbers are the stats files'.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"
sys.path.insert(0, str(ROOT))  # the checkout's cskill, run as a script
from cskill.study.results import ClaimRow, StudyResults  # noqa: E402
from cskill.summary import RunSummary  # noqa: E402

# the current studies of the report, in its order: (label, stats.json under results/)
STUDIES = (
    ("Flappy Ball", "fb/study/stats.json"),
    ("LunarLander", "ll/study/stats.json"),
    ("CartPole", "cartpole/study/stats.json"),
    ("Pendulum", "pendulum/study/stats.json"),
    ("driving, track A", "drive/study/A/stats.json"),
    ("driving, track B", "drive/study/B/stats.json"),
    ("driving 500 gen., track A", "drive_long/study/A/stats.json"),
    ("driving 500 gen., track B", "drive_long/study/B/stats.json"),
)
ANALYSES = ("primary", "all_runs")  # drawn and tabled; the report-wide family also counts the feasible parts
FAMILY_ANALYSES = ("primary", "all_runs", "feasible", "feasible_all_runs")
GROUP_NAMES = {"": "paper protocol", "fair": "parents replayed", "public": "public script"}


def group_of(pair: str) -> str:
    """The group of runs a claim pair compares (its architectures' ablation or optimizer)."""
    if pair.startswith("rppo-"):
        return "PPO-trained (one algorithm)"
    if pair.startswith("ppo-"):
        return "PPO-trained (two algorithms)"  # CS and C by RecurrentPPO with a context-reading critic, S by PPO
    ablation = pair.split("-")[0].partition("@")[2]
    return GROUP_NAMES.get(ablation, ablation)


def label_of(pair: str) -> str:
    """``cs@fair-c@fair`` -> ``CS vs C``."""
    a, b = re.sub(r"\br?ppo-", "", pair).split("-", 1)
    return f"{a.split('@')[0].upper()} vs {b.split('@')[0].upper()}"


def rows(studies=STUDIES, results: Path = RESULTS, analyses: tuple[str, ...] = ANALYSES) -> list[dict]:
    """Each testable claim row of the studies, signed to the paper's direction: ``advantage`` is CS's advantage
    (the mean difference for a maximised objective, its negative for a minimised one), ``low``/``high`` its 95 %
    interval, ``detectable`` the 80 %-power difference (None when no p below 0.05 is possible)."""
    out = []
    for label, rel in studies:
        path = results / rel
        if not path.exists():
            continue
        st = StudyResults.read(path)
        for analysis in analyses:
            c = st.claim.get(analysis)
            if not c or not c.rows:
                continue
            for r in c.rows:
                if not r.testable:
                    continue
                sign = 1.0 if r.sense == "max" else -1.0
                lo, hi = sorted(sign * v for v in r.ci95)
                out.append(
                    {
                        "study": label,
                        "stats": rel,
                        "analysis": analysis,
                        "family_size": c.tests,
                        "pair": r.pair,
                        "group": group_of(r.pair),
                        "comparison": label_of(r.pair),
                        "objective": r.objective,
                        "sense": r.sense,
                        "advantage": sign * r.mean_diff,
                        "low": lo,
                        "high": hi,
                        "p": r.perm_p,
                        "holm_p": r.holm_p,
                        "bh_q": r.bh_q,
                        "bound": r.advantage_bound95,
                        "bound_share": r.bound_share,
                        "detectable": r.detectable_80,
                        "verdict": r.verdict,
                        "seeds": tuple(r.seeds),
                    }
                )
    return out


def plot(found: list[dict], out: Path) -> None:
    """The forest plot: a panel per study and objective, a line per group, comparison and analysis."""
    import matplotlib.pyplot as plt

    from cskill.checkpoint import savefig_atomic

    panels: dict[tuple[str, str], list[dict]] = {}
    for r in found:
        panels.setdefault((r["study"], r["objective"]), []).append(r)
    keys = list(panels)
    ncol = 2
    nrow = -(-len(keys) // ncol)
    heights = [max(len(panels[k]) for k in keys[i * ncol : (i + 1) * ncol]) for i in range(nrow)]
    fig, axes = plt.subplots(
        nrow, ncol, figsize=(13, 0.32 * sum(heights) + 1.2 * nrow), dpi=100, squeeze=False,
        gridspec_kw={"height_ratios": heights},
    )  # fmt: skip
    for ax, key in zip(axes.flat, keys):
        lines = panels[key]
        for y, r in enumerate(lines):
            if r["detectable"] is not None:
                ax.fill_betweenx([y - 0.4, y + 0.4], -r["detectable"], r["detectable"], color="0.88", lw=0)
            filled = r["analysis"] == "primary"
            color = "tab:red" if r["verdict"] == "reversed" else "tab:green" if r["verdict"] == "holds" else "k"
            ax.plot([r["low"], r["high"]], [y, y], color=color, lw=1.2)
            ax.plot(r["advantage"], y, "o", color=color, mfc=color if filled else "white", ms=5)
        x0, x1 = ax.get_xlim()
        for y, r in enumerate(lines):  # no p below 0.05 possible with so few seeds: no difference is detectable
            if r["detectable"] is None:
                ax.fill_betweenx([y - 0.4, y + 0.4], x0, x1, color="0.94", hatch="///", edgecolor="0.8", lw=0)
        ax.set_xlim(x0, x1)
        ax.axvline(0, color="0.4", lw=0.8, ls=":")
        ax.set_yticks(range(len(lines)))
        names = [f"{r['group']}: {r['comparison']} ({_analysis(r['analysis'])})" for r in lines]
        ax.set_yticklabels(names, fontsize=7)
        ax.invert_yaxis()
        ax.set_title(f"{key[0]}: {key[1]} ({lines[0]['sense']}imised)", fontsize=9)
        ax.set_xlabel(f"CS's advantage in {key[1]} (right: the paper's direction)", fontsize=8)
        ax.tick_params(axis="x", labelsize=7)
    for ax in list(axes.flat)[len(keys) :]:
        ax.axis("off")
    fig.suptitle(
        "CS against its ablations: difference of per-seed means, 95 % interval; "
        "filled: runs that met their rule, "
        "open: all runs;\ngrey: the difference detectable at 80 % power (hatched: none is, with so few seeds); "
        "red: CS worse at uncorrected p < 0.05",
        fontsize=9,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    try:
        savefig_atomic(fig, out)
    finally:
        plt.close(fig)


def _analysis(name: str) -> str:
    return "rule met" if name == "primary" else "all runs"


def _fmt(x, spec: str = ".3g") -> str:
    return "n/a" if x is None else format(x, spec)


def verdict_table(found: list[dict]) -> list[str]:
    """Per study and analysis: the family's size, how many tests have p < 0.05 (and how many of those go against
    the paper), the best uncorrected p, the smallest Holm p and BH q, and the largest advantage of CS over an
    ablation that the data leave standing (one-sided 95 %, as a share of the ablation's mean), over the paper
    protocol's comparisons."""
    out = [
        "| domain | analysis | tests in the family | p < 0.05 (against the paper) | best uncorrected p | "
        "smallest Holm p | smallest BH q | largest advantage of CS compatible with the data (paper protocol) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    seen = []
    for r in found:
        key = (r["study"], r["analysis"])
        if key not in seen:
            seen.append(key)
    for study, analysis in seen:
        fam = [r for r in found if (r["study"], r["analysis"]) == (study, analysis)]
        low = [r for r in fam if r["p"] < 0.05]
        paper = [r for r in fam if r["group"] == "paper protocol" and r["bound_share"] is not None]
        best = max(paper, key=lambda r: r["bound_share"], default=None)
        bound = (
            f"{100 * best['bound_share']:.0f} % of {best['comparison'].split(' vs ')[1]}'s mean {best['objective']} "
            f"({best['comparison']})"
            if best
            else "n/a"
        )
        out.append(
            f"| {study} | {'rule met' if analysis == 'primary' else 'all runs'} | {fam[0]['family_size']} | "
            f"{len(low)} ({sum(r['verdict'] == 'reversed' for r in low)}) | {_fmt(min(r['p'] for r in fam))} | "
            f"{_fmt(min(r['holm_p'] for r in fam))} | {_fmt(min(r['bh_q'] for r in fam))} | {bound} |"
        )
    return out


def report_family(found: list[dict]) -> dict:
    """Every distinct test of the report as one family: a comparison that a second analysis repeats (in one study,
    the same pair, objective and seeds with the same p: all runs when every run met the rule, the feasible part
    when it is nearly the whole grid) counts once; Holm and BH over all of them."""
    from cskill.study.families import benjamini_hochberg, holm

    distinct: dict[tuple, dict] = {}
    for r in found:
        distinct.setdefault((r["study"], r["pair"], r["objective"], r["seeds"], r["p"]), r)
    ps = [r["p"] for r in distinct.values()]
    low = [r for r in distinct.values() if r["p"] < 0.05]
    return {
        "tests": len(ps),
        "below_05": len(low),
        "reversed_below_05": sum(r["verdict"] == "reversed" for r in low),
        "expected_by_chance": 0.05 * len(ps),
        "smallest_p": min(ps) if ps else None,
        "smallest_holm": min(holm(ps)) if ps else None,
        "smallest_bh": min(benjamini_hochberg(ps)) if ps else None,
        "repeated": len(found) - len(ps),
    }


def summary_lines() -> list[str]:
    """The report-wide family in words: every claim test of the current studies, the feasible parts' included."""
    fam = report_family(rows(analyses=FAMILY_ANALYSES))
    return [
        "All claim tests of these studies as one family (the feasible-part analyses included): "
        f"{fam['tests']} distinct tests ({fam['repeated']} repeated by a second analysis, counted once). "
        f"{fam['below_05']} have an uncorrected p < 0.05, about what chance alone gives "
        f"({fam['expected_by_chance']:.1f}); {fam['reversed_below_05']} of them go against the paper. "
        f"The smallest p is {_fmt(fam['smallest_p'])}; adjusted over the family, the smallest Holm p is "
        f"{_fmt(fam['smallest_holm'])} and the smallest Benjamini-Hochberg q {_fmt(fam['smallest_bh'])}.",
    ]


def main(argv: list[str] | None = None) -> None:
    args = argv if argv is not None else sys.argv[1:]
    if args and args[0] in ("-h", "--help"):
        print(f"{__doc__}\n    python tools/forest.py [OUT.png]   (default results/forest.png; prints the verdict)")
        return
    out = Path((args or [str(RESULTS / "forest.png")])[0])
    found = rows()
    plot(found, out)
    print("\n".join(verdict_table(found) + [""] + summary_lines()))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()


# ------------------------------------------------------------------ the paper's claims, point by point
def _stats(rel: str) -> StudyResults:
    return StudyResults.read(RESULTS / rel)


def _claim_rows(rel: str, analysis: str, pairs: tuple[str, ...]) -> list[ClaimRow]:
    c = _stats(rel).claim.get(analysis)
    return [r for r in (c.rows if c else []) if r.pair in pairs]


def _seed_verdicts(rel: str, analysis: str, pairs=("cs-c", "cs-s")) -> str:
    """``CS vs C hits: not reproduced (p 0.2); ...`` for a study's claim rows."""
    out = []
    for r in _claim_rows(rel, analysis, pairs):
        p = f" (p {r.perm_p:.2g})" if r.perm_p is not None and r.verdict != "not testable" else ""
        out.append(f"{label_of(r.pair)} {r.objective}: {r.verdict}{p}")
    return "; ".join(out) or "n/a"


def _view(rel: str, pair: str, objectives: tuple[str, ...]) -> str:
    """The paper's one-network view: the chosen networks' mean per-episode difference (CS minus the other)."""
    pv = _stats(rel).paper_view["pairs"].get(pair, {})
    return ", ".join(f"{pv[o]['mean_diff']:+.1f} {o}" for o in objectives if o in pv)


def _rule_generations(folder: str) -> str:
    """Per architecture, the median generation at which its runs met the rule (and how many of them did)."""
    import statistics

    by: dict[str, list[int]] = {}
    n: dict[str, int] = {}
    for f in sorted((RESULTS / folder).glob("*_seed*/summary.json")):
        s = RunSummary.read(f)
        if s.is_baseline:
            continue
        n[s.arch] = n.get(s.arch, 0) + 1
        if s.rule_met:
            by.setdefault(s.arch, []).append(int(s.rule_met_at))
    return ", ".join(
        f"{a.upper()} {statistics.median(by[a]):g} ({len(by[a])} of {n[a]})"
        if a in by
        else f"{a.upper()} none of {n[a]}"
        for a in ("s", "cs", "c", "s_large")
        if a in n
    )


def _seed_test(rel: str, analysis_key: str, pair: str, objective: str) -> str:
    st = _stats(rel)
    analysis = st.secondary if analysis_key == "all_runs" else st.primary
    e = analysis.seed_tests[pair][objective]
    return f"{e.mean_diff:+.2f} (uncorrected p {e.perm_p:.2g})"


def _actions(rel: str) -> str:
    acts = _stats(rel).behaviour["actions"]
    return ", ".join(f"{a.upper()} {acts[a].get('flap', 0)}" for a in ("cs", "c", "s") if a in acts)


def _msd(rel: str) -> str:
    rows = {(r[0], r[1]): r[2] for r in _stats(rel).behaviour["rows"]}
    pcs = [("cs", "Context-PC1", "c"), ("cs", "Context-PC2", "c"), ("cs", "Skill-PC1", "s"), ("cs", "Skill-PC2", "s")]
    return "; ".join(
        f"{pc}: CS {rows[(a, pc)]:.3f} vs {b.upper()} {rows[(b, pc)]:.3f}" for a, pc, b in pcs if (b, pc) in rows
    )


def claims_table() -> list[str]:
    """Each specific claim of the paper beside what the committed studies give for it, with its test and file."""
    fb, ll = "fb/study/stats.json", "ll/study/stats.json"
    da, db, lb = "drive/study/A/stats.json", "drive/study/B/stats.json", "drive_long/study/B/stats.json"
    rows = [
        ("FB: CS better than C and S in safety (hits) and performance (pipes)", _seed_verdicts(fb, "primary"),
         "seed-level permutation, runs that met the rule", "`fb/study/report.md`"),
        ("LL: the same (reward, landing time)", _seed_verdicts(ll, "all_runs"),
         "seed-level permutation, all runs (too few met the rule)", "`ll/study/report.md`"),
        ("CARLA (here a driving stand-in): the same (path cost, target cost), track A",
         _seed_verdicts(da, "primary"), "seed-level permutation", "`drive/study/A/report.md`"),
        ("the same, the unseen track B", _seed_verdicts(db, "primary"), "seed-level permutation",
         "`drive/study/B/report.md`"),
        ("the paper's one-network view, FB: CS better than C and S",
         f"CS vs C {_view(fb, 'cs-c', ('hits', 'pipes'))}; CS vs S {_view(fb, 'cs-s', ('hits', 'pipes'))} "
         "per test episode", "one validation-chosen network each, descriptive", "`fb/study/report.md`"),
        ("the same view, driving track B",
         f"stopped by the rule: CS vs C {_view(db, 'cs-c', ('path_cost',))}, "
         f"CS vs S {_view(db, 'cs-s', ('path_cost',))}; "
         f"500 generations: CS vs C {_view(lb, 'cs-c', ('path_cost',))}, CS vs S {_view(lb, 'cs-s', ('path_cost',))}",
         "one network each, descriptive", "`drive/study/B/`, `drive_long/study/B/`"),
        ("S took the fewest generations", f"median generation of meeting the rule: FB {_rule_generations('fb')}; "
         f"driving {_rule_generations('drive')}; LL {_rule_generations('ll')}", "run summaries", "`*/ARCH_seedN/`"),
        ("the larger S generalized worse than S",
         f"S_large vs S, FB hits {_seed_test(fb, 'all_runs', 's_large-s', 'hits')}, "
         f"pipes {_seed_test(fb, 'all_runs', 's_large-s', 'pipes')}", "seed-level permutation, all runs",
         "`fb/study/report.md`"),
        ("CS never flaps up alone in the behaviour task", f"steps of flap-up alone: {_actions(fb)}",
         "the behaviour task, one network each", "`fb/study/report.md`"),
        ("Table 3: CS's modules change least between the nominal and the generalization task", _msd(fb),
         "mean squared difference of the PCs, one network each", "`fb/study/report.md`"),
        ("CARLA: CS less wobbly than C", f"steering change, CS minus C: track A "
         f"{_seed_test(da, 'groups', 'cs-c', 'steer_change')}, "
         f"track B {_seed_test(db, 'groups', 'cs-c', 'steer_change')}",
         "seed-level permutation", "`drive/study/*/report.md`"),
        ("CARLA: CS closer to the lane than S", f"lane distance, CS minus S: track A "
         f"{_seed_test(da, 'groups', 'cs-s', 'centre')}, track B {_seed_test(db, 'groups', 'cs-s', 'centre')}",
         "seed-level permutation", "`drive/study/*/report.md`"),
    ]  # fmt: skip
    out = ["| the paper's claim | this package's result | test | where |", "|---|---|---|---|"]
    return out + [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
