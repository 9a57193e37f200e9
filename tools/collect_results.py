"""Copy each finished run's small outputs from a campaign directory into results/ (for committing).

    python tools/collect_results.py "$CAMPAIGN/fb" results/fb

Per finished run (final/summary.json present): config.yaml, final/summary.json,
final/network.pt (a baseline run's final/agent.pt), final/curve.csv and an evolved run's
final/population.npz (its last population, for tools/rescore_population.py) go to
results/DOMAIN/ARCH_seedN/. No checkpoints, no per-episode training tables. Runs still
going are listed. Baseline campaigns: python tools/collect_results.py "$CAMPAIGN/baseline_fb" results/fb;
the domain's study is rebuilt once all of its runs are in (``make results``).

    python tools/collect_results.py --rows results/ll      # a results/README.md table row per committed run
    python tools/collect_results.py --costs results/fb     # env steps and wall time per approach, side by side
    python tools/collect_results.py --facts results/ll/cs_seed3   # what results/README.md says of one run
    python tools/collect_results.py --readme results/README.md    # its generated tables, from the committed runs

results/README.md's tables are generated: each block between ``<!-- generated: KIND FOLDER -->`` and
``<!-- /generated -->`` is rewritten from the committed files (KIND ``rows``, ``costs``, ``luck`` or ``pergen``
from results/FOLDER's summaries, FOLDER being FOLDER,FOLDER,... for ``pergen``; ``tuning`` from the tuning
runs of results/FOLDER_tune_*/; ``claim``, ``ablations``, ``baselines`` or ``ppo_arch`` from the stats.json of
the study directory FOLDER), and a test checks that the committed file is what ``--readme`` writes.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the checkout's cskill, run as a script
from cskill.study.results import SeedTest, StudyResults  # noqa: E402
from cskill.summary import RunSummary  # noqa: E402


def row(s: RunSummary) -> str:
    """One run as a row of results/README.md's table: run, stopping rule, final network's scores on its
    training episodes and on the validation episodes (the two objectives, in the summary's order), wall time."""
    names = list(s.final)[:2]
    arch = f"`{s.arch}`" if s.is_baseline else s.arch.upper() if len(s.arch) <= 2 else s.arch.capitalize()
    rule = s.rule if s.rule_met else f"**not met** in {s.budget}"
    final = ", ".join(f"{s.final[n]:.2f}" for n in names)
    if s.final_is_safe is False:
        final += " (no safe individual)"
    valid = ", ".join(f"{v:.2f}" for v in (s.validation_mean(n) for n in names) if v is not None) or "n/a"
    return f"| {arch} seed {s.seed} | {rule} | {final} | {valid} | {s.wall_time_s / 60:.0f} min |"


@dataclass(frozen=True)
class Committed:
    """A committed run of results/FOLDER: its summary, and the evaluation processes its config.yaml names."""

    summary: RunSummary
    workers: int = 1


def costs(runs: list[Committed]) -> list[str]:
    """Per architecture or algorithm: runs, how many met the rule, parameters, env steps, wall time and
    core time per run (mean and range): what each approach cost, side by side. Core time is the wall time
    times the run's evaluation processes (a summary's ``workers``, 1 if absent: a baseline trains in one
    process), so a run on both cores is not counted as half the cost of one on one core. Env steps are every
    step an approach played to be trained and stopped, and wall time the time it took
    (``RunSummary.training_cost``: a baseline's rule checks included, validation left out of both)."""
    by: dict[str, list[Committed]] = {}
    for r in runs:
        by.setdefault(r.summary.arch, []).append(r)
    out = [
        "| approach | runs | met the rule | parameters | env steps per run, training and rule checks "
        "(mean; min-max) | wall time per run, the same work (mean; min-max) | core time per run: wall time x "
        "processes (mean; min-max) |",
        "|---|---|---|---|---|---|---|",
    ]
    from cskill.networks import ARCHS

    order = list(ARCHS)
    for arch, runs in sorted(by.items(), key=lambda kv: (order.index(kv[0]) if kv[0] in order else 9, kv[0])):
        cost = [r.summary.training_cost() for r in runs]  # a baseline's rule checks are extra steps and seconds
        steps = [c[0] for c in cost]
        mins = [c[1] / 60 for c in cost]
        cores = [c[1] / 60 * r.workers for c, r in zip(cost, runs)]  # workers 0: one per core, not recorded
        core_cell = (
            f"{sum(cores) / len(cores):.0f} min; {min(cores):.0f}-{max(cores):.0f} min"
            if all(r.workers for r in runs)
            else "n/a (a run with workers=0: one per core)"
        )
        params = runs[0].summary.n_params
        out.append(
            f"| {arch} | {len(runs)} | {sum(r.summary.rule_met for r in runs)} | "
            f"{'n/a' if params is None else f'{params:,}'} | "
            f"{sum(steps) / len(steps) / 1e6:,.1f} M; {min(steps) / 1e6:,.1f}-{max(steps) / 1e6:,.1f} M | "
            f"{sum(mins) / len(mins):.0f} min; {min(mins):.0f}-{max(mins):.0f} min | "
            f"{core_cell} |"
        )
    return out


ROWS_HEADER = [
    "| run | stopping rule | final network's scores on its training episodes | on the validation episodes | "
    "wall time |",
    "|---|---|---|---|---|",
]


def luck(runs: list[Committed]) -> list[str]:
    """Per run that met its rule: when, and on how many of 5 fresh sets of training episodes the individual
    that met it meets it again (``rule_recheck``, the luck of the rule)."""
    out = ["| run | met at generation | meets it again on fresh episode sets |", "|---|---|---|"]
    for s in (r.summary for r in runs):
        check = s.rule_recheck
        if s.rule_met and check:
            arch = s.arch.upper() if len(s.arch) <= 2 else s.arch.capitalize()
            out.append(f"| {arch} seed {s.seed} | {s.rule_met_at} | {check['met']} of {check['sets']} |")
    return out


def _num(x, fmt: str = ".3g") -> str:
    return "n/a" if x is None else "inf" if x == float("inf") else format(x, fmt)


def claim_table(study: Path, analyses: tuple[str, ...] = ("primary", "all_runs")) -> list[str]:
    """The claim's verdicts of a committed study (its stats.json), per analysis, pair and objective, with the
    difference of per-seed means, the permutation p and the smallest difference the test detects at 80 % power."""
    st = StudyResults.read(study)
    out = [
        "| analysis (family size) | pair | objective | verdict | seeds | mean difference | uncorrected p "
        "| Holm p | BH q | CS's largest compatible advantage (share) | detectable at 80 % power |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in analyses:
        c = st.claim.get(name)
        for r in c.rows if c else []:
            out.append(
                f"| {name} ({'n/a' if c.tests is None else c.tests}) | "
                f"{r.pair.replace('-', ' vs ', 1) if r.pair.count('-') == 1 else _pair(r.pair)} | "
                f"{r.objective} ({r.sense}) | **{r.verdict}** | {r.seeds[0]} vs {r.seeds[1]} | "
                f"{_num(r.mean_diff, '.2f')} | {_num(r.perm_p)} | {_num(r.holm_p)} | "
                f"{_num(r.bh_q)} | {r.bound_text} | {r.detectable_text} |"
            )
    return out


# ablations whose runs are the paper protocol's own runs at an earlier point (results/fb_public: the fb runs at
# generation 250, with the same seeds): they are compared paired by seed, never as independent groups
PAIRED_ABLATIONS = ("public",)


def paired_difference(first: dict, second: dict) -> tuple[float | None, float | None]:
    """(mean of the per-seed differences first - second over the seeds both have, the exact two-sided sign-flip
    permutation p of that mean), or (None, None) with fewer than two common seeds."""
    import itertools

    import numpy as np

    seeds = sorted(set(first) & set(second))
    if len(seeds) < 2:
        return None, None
    d = np.array([first[k] - second[k] for k in seeds], float)
    t = abs(d.mean())
    flips = np.array(list(itertools.product((1.0, -1.0), repeat=len(d))))
    return float(d.mean()), float(np.mean(np.abs((flips * d).mean(1)) >= t - 1e-12))


def ablation_table(study: Path) -> list[str]:
    """Each ablation's group against the paper protocol's group of the same architecture (``cs@NAME`` vs
    ``cs``), per objective, from a committed study's seed tests: all runs of each (the secondary analysis's
    grouping when the study has one, else the primary's)."""
    st = StudyResults.read(study)
    tests, groups = st.all_runs.seed_tests, st.all_runs.groups
    out = [
        "| ablation vs paper protocol | objective | seeds | mean difference [95 % interval] | permutation p | "
        "paired by seed (the same runs): mean of differences, sign-flip p |",
        "|---|---|---|---|---|---|",
    ]
    objectives = st.claimed_objectives
    for key, entry in tests.items():
        a, b = _pair(key).split(" vs ")
        if "@" not in a or "@" in b:
            continue
        for obj, e in entry.items():
            if obj not in objectives or obj not in groups.get(a, {}):
                continue
            n = [groups[g][obj].seeds for g in (a, b)]
            ci = e.interval
            paired = "n/a (independent runs)"
            if a.partition("@")[2] in PAIRED_ABLATIONS:
                x, y = groups[a][obj].per_seed, groups[b][obj].per_seed
                d, p = paired_difference(x, y)
                paired = f"{_num(d, '.2f')}, p = {_num(p)} ({len(set(x) & set(y))} pairs)"
            out.append(
                f"| {a} vs {b} | {obj} | {n[0]} vs {n[1]} | {_num(e.mean_diff, '.2f')} "
                f"[{_num(ci[0], '.2f')}, {_num(ci[1], '.2f')}] | {_num(e.perm_p)} | {paired} |"
            )
    return out


# the columns of the baselines table: evolution's architectures, then the gradient-RL agents
APPROACHES = ("cs", "c", "s", "s_large", "ppo-cs", "ppo-c", "ppo-s", "ppo_stack", "recurrent_ppo")


def baselines_table(study: Path) -> list[str]:
    """Evolved architectures and gradient-RL agents side by side, from a committed study's secondary analysis
    (every run of each): each objective's mean per test episode (across seeds, the best in bold), the share of
    test episodes that meet the safety rule on their own, and each of CS's and S's seed-level tests against
    each baseline with both two-sided permutation p (twice the smaller one-sided p, and ``|T| >= |t|``; they
    differ for unequal groups)."""
    from cskill.config import load_domain
    from cskill.domain import Domain

    st = StudyResults.read(study)
    groups = st.all_runs.groups
    names = [a for a in APPROACHES if a in groups]
    baselines = [a for a in names if a in ("ppo_stack", "recurrent_ppo")]
    if not baselines:
        return ["*(no gradient-RL baseline in this study)*"]
    objectives = Domain(load_domain(st.domain)).objectives
    out = [
        "| mean per test episode, all runs | " + " | ".join(f"`{a}`" if "_" in a else a.upper() for a in names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for ob in objectives:
        means = [groups[a][ob.name].mean for a in names]
        best = (min if ob.sense.value == "min" else max)(means)
        cells = [f"**{m:.1f}**" if m == best else f"{m:.1f}" for m in means]
        sense = "lower" if ob.sense.value == "min" else "higher"
        out.append(f"| {ob.name} ({sense} is better) | " + " | ".join(cells) + " |")
    values = [st.safe_share(a) for a in names]
    if all(v is not None for v in values):
        cells = [f"**{100 * v:.1f} %**" if v == max(values) else f"{100 * v:.1f} %" for v in values]
        rule = st.by_distance.get("safety", "the safety rule")
        out.append(f"| test episodes meeting the safety rule on their own ({rule}) | " + " | ".join(cells) + " |")
    out += [
        "",
        "| pair | objective | seeds | mean difference [95 % interval] | permutation p: twice the smaller "
        "one-sided; abs(T) >= abs(t) |",
        "|---|---|---|---|---|",
    ]
    tests = st.all_runs.seed_tests
    for first in ("cs", "s"):
        for second in baselines:
            entry = tests.get(f"{first}-{second}")
            if first not in groups or entry is None:
                continue
            for ob in objectives:
                x, y = (groups[g][ob.name].values() for g in (first, second))
                out.append(
                    f"| {first} vs {second} | {ob.name} | {len(x)} vs {len(y)} | {_test_cells(entry[ob.name], x, y)} |"
                )
    return out


def _test_cells(e: SeedTest | None, x: list[float], y: list[float]) -> str:
    """A seed test's two cells, "difference [95 % interval] | doubled p; abs p" (n/a without a test)."""
    from cskill.study.power import permutation_p

    if e is None or e.perm_p is None:  # a group of one seed has no test
        return "n/a | n/a"
    ci = e.interval
    return (
        f"{_num(e.mean_diff, '.2f')} [{_num(ci[0], '.2f')}, {_num(ci[1], '.2f')}] | "
        f"{_num(e.perm_p)}; {_num(permutation_p(x, y)['absolute'])}"
    )


def ppo_arch_table(study: Path) -> list[str]:
    """Each architecture evolved and trained by PPO (``algo=ppo_arch``: the same networks), from a committed
    study's secondary analysis (every run of each): per objective, both groups' means per test episode and the
    seed-level test evolved - PPO with both two-sided permutation p (as in the baselines table)."""
    from cskill.config import load_domain
    from cskill.domain import Domain

    st = StudyResults.read(study)
    groups, tests = st.all_runs.groups, st.all_runs.seed_tests
    archs = [a for a in ("cs", "c", "s") if a in groups and f"ppo-{a}" in groups]
    if not archs:
        return ["*(no architecture trained by PPO in this study)*"]
    out = [
        "| architecture | objective | evolved: mean per test episode | trained by PPO | seeds | evolved - PPO "
        "[95 % interval] | permutation p: twice the smaller one-sided; abs(T) >= abs(t) |",
        "|---|---|---|---|---|---|---|",
    ]
    objectives = Domain(load_domain(st.domain)).objectives
    for a in archs:
        entry = tests.get(f"{a}-ppo-{a}", {})
        for ob in objectives:
            x, y = (groups[g][ob.name].values() for g in (a, f"ppo-{a}"))
            means = (groups[a][ob.name].mean, groups[f"ppo-{a}"][ob.name].mean)
            out.append(
                f"| {a.upper()} | {ob.name} | {means[0]:.1f} | {means[1]:.1f} | {len(x)} vs {len(y)} | "
                f"{_test_cells(entry.get(ob.name), x, y)} |"
            )
    return out


def per_generation(folders: list[tuple[str, list[Committed]]]) -> list[str]:
    """Per results/ folder of evolved runs: what a generation cost its campaign, in core-minutes (the run's wall
    time, validation included, times its evaluation processes, over the generations it ran: mean and range over
    its runs), with the commits that made the runs. Machine time, so read it as this 2-core machine's cost while
    another run shared it, not as a benchmark (``make bench`` is that)."""
    out = [
        "| folder | domain | runs | generations run | core-minutes per generation (mean; min-max) | commit |",
        "|---|---|---|---|---|---|",
    ]
    for name, runs in folders:
        runs = [r for r in runs if not r.summary.is_baseline and r.summary.generations]
        if not runs:
            continue
        per = [r.summary.wall_time_s / 60 * max(r.workers, 1) / r.summary.generations for r in runs]
        commits = sorted({(r.summary.code.get("git") or "")[:7] or "?" for r in runs})
        out.append(
            f"| {name} | {runs[0].summary.domain} | {len(runs)} | {sum(r.summary.generations for r in runs):,} | "
            f"{sum(per) / len(per):.3f}; {min(per):.3f}-{max(per):.3f} | {', '.join(commits)} |"
        )
    return out


def _pair(key: str) -> str:
    """'cs@public-c@public' -> 'cs@public vs c@public', 'ppo-cs-ppo-c' -> 'ppo-cs vs ppo-c' (a group name may
    hold one '-', after 'ppo')."""
    parts = key.split("-")
    if parts[0] == "ppo":
        a, rest = "-".join(parts[:2]), parts[2:]
    else:
        a, rest = parts[0], parts[1:]
    return f"{a} vs {'-'.join(rest)}"


# the tables read off a study's stats.json
STUDY_TABLES = {
    "claim": claim_table,
    "ablations": ablation_table,
    "baselines": baselines_table,
    "ppo_arch": ppo_arch_table,
}


def block(kind: str, folder: Path) -> list[str]:
    """A generated table of results/README.md."""
    if kind in STUDY_TABLES:  # folder: a study directory (results/fb/study, ...)
        if not (folder / "stats.json").exists():
            return ["*(the study is not built yet: `make results`)*"]
        return STUDY_TABLES[kind](folder)
    if kind == "verdict":  # the current studies, all of them (the folder names none: "all")
        forest = _forest()
        return forest.verdict_table(forest.rows()) + [""] + forest.summary_lines()
    if kind == "claims":  # the paper's claims point by point, from the current studies
        return _forest().claims_table()
    if kind == "tuning":  # folder: results/DOMAIN, whose tuning runs are in results/DOMAIN_tune_*/
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import tuning

        found = tuning.runs(folder.name, folder.parent)
        if not found:
            return [f"*(no tuning runs in {folder.name}_tune_*/ yet)*"]
        return tuning.table(folder.name, found, tuning.choose(folder.name, found))
    if kind == "pergen":  # folder: FOLDER,FOLDER,... under results/
        return per_generation([(f, load(folder.parent / f)) for f in folder.name.split(",")])
    found = load(folder)
    if kind == "rows":
        return ROWS_HEADER + [row(r.summary) for r in found]
    if kind == "costs":
        return costs(found)
    if kind == "luck":
        return luck(found)
    raise ValueError(
        f"unknown table kind {kind!r} (rows, costs, luck, claim, ablations, baselines, ppo_arch, pergen, "
        "tuning, verdict, claims)"
    )


def _forest():
    """tools/forest.py, beside this file: the report's picture, verdict table and claims table."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import forest

    return forest


def readme(path: Path) -> str:
    """``path``'s text with every generated block rewritten from the committed runs."""
    import re

    root = path.resolve().parent  # results/

    def fill(m: re.Match) -> str:
        kind, folder = m.group(1), m.group(2)
        return f"{m.group(0).splitlines()[0]}\n" + "\n".join(block(kind, root / folder)) + "\n<!-- /generated -->"

    return re.sub(r"<!-- generated: (\w+) (\S+) -->\n.*?<!-- /generated -->", fill, path.read_text(), flags=re.S)


def workers(run: Path) -> int:
    """The evaluation processes a run (its run directory or results/ folder) names in its config.yaml's
    ``workers``: 1 when it names none (a baseline trains in one process), 0 for one per core."""
    import yaml

    cfg = run / "config.yaml"
    try:
        data = yaml.safe_load(cfg.read_text()) if cfg.is_file() else {}
    except (yaml.YAMLError, RecursionError) as err:
        raise ValueError(f"{cfg} is not a readable config ({type(err).__name__})") from None
    value = (data if isinstance(data, dict) else {}).get("workers", 1)
    if value is None:
        return 1
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise ValueError(f"{cfg}: workers={str(value)[:40]!r} is not a whole number >= 0")
    return value


def load(folder: Path) -> list[Committed]:
    """The committed runs of results/FOLDER, in run-name order, each with its evaluation processes."""
    return [
        Committed(RunSummary.read(p), workers(p.parent))
        for p in sorted(folder.glob("*_seed*/summary.json"), key=lambda p: p.parent.name)
    ]


def facts(run: Path) -> str:
    """What results/README.md's paragraph on one evolved run reads off its files: the steps of the best recorded
    first objective (its value and the generation it first appeared), the last generation's best and median
    offspring, the validation mean and median, env steps and wall time."""
    import csv

    s = RunSummary.read(run / "summary.json")
    f0 = list(s.final)[0]
    rows = list(csv.DictReader((run / "curve.csv").open()))
    steps, last = [], None
    for r in rows:
        v = float(r[f"train_{f0}_best"])
        if v != last:
            steps.append(f"{v:.1f} ({r['generation']})")
            last = v
    end = rows[-1]
    val = ((s.validation or {}).get("scores") or {}).get(f0, {})
    return "\n".join(
        [
            f"{s.arch.upper()} seed {s.seed}: rule {s.rule}",
            f"best recorded {f0} (generation first seen): " + ", ".join(steps),
            f"generation {end['generation']}: best offspring {float(end[f'eval_{f0}_best']):.1f}, "
            f"median offspring {float(end[f'eval_{f0}_median']):.1f}",
            f"validation {f0}: mean {val.get('mean', float('nan')):.2f}, median {val.get('median', float('nan')):.2f}",
            f"{s.env_steps / 1e6:.0f} M env steps, {s.wall_time_s / 60:.0f} min",
        ]
    )


def _destination(summary_path: Path, s: RunSummary, out: Path) -> Path:
    """results/FOLDER/ARCH_seedN for a summary read from a received run: its ``arch`` one of the known groups and
    its ``seed`` a whole number, so the name built from them never leaves ``out`` (else a one-line ValueError)."""
    from cskill.trust import closed_name, run_groups

    arch = closed_name(s.arch, run_groups(), "arch", str(summary_path))
    seed = s.seed
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**32:
        raise ValueError(f"{summary_path}: seed={str(seed)[:40]!r} is not a whole number in [0, 2**32)")
    return out / f"{arch}_seed{seed}"


def collect(campaign: Path, out: Path) -> None:
    """Copy each finished run's small outputs into ``out`` (never through a symlink, never outside ``out``)."""
    from cskill.trust import refuse_symlinks

    done, going = [], []
    for run in sorted(p for p in campaign.iterdir() if p.is_dir() and not p.is_symlink()):
        summary = run / "final" / "summary.json"
        if not summary.exists():
            going.append(run.name)
            continue
        refuse_symlinks(run)
        s = RunSummary.read(summary)  # every field type-checked
        dest = _destination(summary, s, out)
        dest.mkdir(parents=True, exist_ok=True)
        refuse_symlinks(dest, "results folder")
        _copy(run / "config.yaml", dest / "config.yaml")
        weights = "agent.pt" if (run / "final" / "agent.pt").exists() else "network.pt"
        for name in ("summary.json", weights, "curve.csv"):
            _copy(run / "final" / name, dest / name)
        if (run / "final" / "population.npz").exists():  # an evolved run's last population (0.1 MB): rescoring
            _copy(run / "final" / "population.npz", dest / "population.npz")
        done.append(f"{dest.name}: rule {s.rule}, {s.wall_time_s / 60:.0f} min")
    print("\n".join(["finished:", *done, "still going:", *going]))


def _copy(src: Path, dest: Path) -> None:
    """A file's bytes, written atomically to ``dest`` (replacing, never writing through, a link there)."""
    from cskill.checkpoint import write_atomic

    write_atomic(dest, src.read_bytes(), what="result file")


if __name__ == "__main__":
    if sys.argv[1:2] in (["--rows"], ["--costs"]) and len(sys.argv) == 3:
        found = load(Path(sys.argv[2]))
        print("\n".join(costs(found) if sys.argv[1] == "--costs" else (row(r.summary) for r in found)))
    elif sys.argv[1:2] == ["--facts"] and len(sys.argv) == 3:
        print(facts(Path(sys.argv[2])))
    elif sys.argv[1:2] == ["--readme"] and len(sys.argv) == 3:
        target = Path(sys.argv[2])
        target.write_text(readme(target))
        print(f"{target}: generated tables rewritten")
    elif len(sys.argv) == 3:
        from cskill.checkpoint import CheckpointError

        try:
            collect(Path(sys.argv[1]), Path(sys.argv[2]))
        except (ValueError, OSError, CheckpointError) as err:
            sys.exit(f"error: {err}")
    else:
        sys.exit(__doc__)
