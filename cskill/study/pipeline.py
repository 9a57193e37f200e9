"""One generalization study from networks to report: the steps ``generalize.py`` runs.

The output directory holds ``INCOMPLETE`` from the first file written until the
last, so an interrupted study is never mistaken for a finished one.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from cskill.checkpoint import savez_atomic, write_text_atomic
from cskill.config import StudyConfig
from cskill.dashboard import Dashboard
from cskill.domain import Domain, TaskSet
from cskill.evaluation import Evaluator, Table
from cskill.network_file import Network
from cskill.study import behaviour, report
from cskill.study import figures as plots
from cskill.study.results import StudyResults
from cskill.study.runs import family, group, is_agent
from cskill.study.stats import (
    by_distance,
    claim,
    compare_episodes,
    evaluate_networks,
    groups_of,
    paper_view,
    seed_summary,
    seed_tests,
    validation_choice,
)

MARKER = "INCOMPLETE"


def run(
    nets: list[Network],
    domain: Domain,
    tasks: TaskSet,
    evaluator: Evaluator,
    out: Path,
    cfg: StudyConfig,
    progress=None,
) -> dict:
    """Evaluate, test, draw, write; returns the stats with a one-paragraph headline."""
    start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / MARKER, "This study was interrupted or failed before it finished; its files are partial.\n")
    table = evaluate_networks(nets, domain, tasks, evaluator, progress, cfg.episode_cache)
    eval_seconds = time.perf_counter() - start
    save_table(out / "episodes.npz", table, nets)
    st: dict[str, Any] = {
        "domain": domain.name,
        "episodes_per_network": tasks.n_episodes,
        "networks": [n.label for n in nets],
        "groups_of_networks": [group(n) for n in nets],
        "protocols": sorted({n.summary.protocol if n.summary else "unknown" for n in nets}),
        "evaluation_seconds": eval_seconds,
    }
    st["groups"] = seed_summary(table, nets, domain, cfg.seed, cfg.bootstrap)
    st["seed_tests"] = seed_tests(st["groups"], domain, cfg.seed, cfg.bootstrap)
    if any(group(n) != family(n) for n in nets):  # secondary analysis, fixed before the results: every run counts
        by_arch = seed_summary(table, nets, domain, cfg.seed, cfg.bootstrap, by_arch=True)
        st["all_runs"] = {
            "note": "secondary analysis: every run of an architecture in one group, whether or not "
            "it met its stopping rule (the primary analysis above keeps them apart)",
            "groups": by_arch,
            "seed_tests": seed_tests(by_arch, domain, cfg.seed, cfg.bootstrap),
            # descriptive, outside the analysis plan: the paper's view when runs missed their rule
            "paper_view": paper_view(table, nets, domain, by_arch=True),
        }
    st["paper_view"] = paper_view(table, nets, domain)
    st["episode_tests"] = compare_episodes(table, nets, domain)
    st["by_distance"] = by_distance(table, nets, domain)
    figures = _figures(table, nets, domain, out, st)
    if cfg.references and domain.cfg.references:
        from cskill.study import references

        sub = references.subset(tasks, domain.cfg.reference_grid_steps)  # every task unless the domain asks
        rtasks = tasks.take(sub)
        refs = references.evaluate(domain, rtasks, Path(cfg.reference_cache))
        rtable = references.restrict(table, sub)
        st["references"], arrays = references.analyse(rtable, nets, domain, refs, cfg.seed, cfg.bootstrap)
        if len(sub) < tasks.n_tasks:
            st["references"]["grid_points"] = {
                "played": int(len(sub)),
                "of": int(tasks.n_tasks),
                "steps_per_axis": domain.cfg.reference_grid_steps,
            }
        if arrays and len(domain.names) >= 2:
            figures.append("references.png")
            plots.save(plots.reference_maps(rtasks.params[:, 0, :], arrays, domain), out / figures[-1])
    st["claim"] = claim(st, domain)
    beh = _behaviour(nets, domain, cfg, out, figures)
    st["behaviour"] = None if beh is None else {"chosen": beh["chosen"], "rows": beh["rows"], "actions": beh["actions"]}
    st["total_seconds"] = time.perf_counter() - start
    write_text_atomic(
        out / "report.md",
        report.markdown(domain, nets, StudyResults.from_dict(st, out / "stats.json"), beh, figures),
        what="study report",
    )
    dump_json(out / "stats.json", st)
    _tensorboard(out, figures)
    (out / MARKER).unlink()
    st["headline"] = headline(st)
    return st


def _figures(table: Table, nets: list[Network], domain: Domain, out: Path, st: dict) -> list[str]:
    names = ["seeds.png"]
    plots.save(plots.seed_plot(StudyResults.from_dict(st, out / "stats.json").primary, domain), out / names[-1])
    names.append("distance.png")
    plots.save(plots.distance_plot(st["by_distance"], domain), out / names[-1])
    for name, by_arch in (("differences.png", False), ("differences_all_runs.png", True)):
        pairs = _histogram_pairs(nets, domain, by_arch) if not by_arch or "all_runs" in st else []
        if pairs:
            names.append(name)
            plots.save(plots.difference_histograms(table, domain, pairs), out / names[-1])
    if len(domain.names) >= 2:
        senses = {ob.name: ob.sense.value for ob in domain.objectives}
        for j, name in enumerate(domain.obj_names + domain.metric_names):
            col = f"f{j}" if j < 2 else name
            names.append(f"map_{name}.png")
            plots.save(plots.score_maps(table, nets, domain, col, name, senses.get(name, "min")), out / names[-1])
    return names


def _histogram_pairs(nets: list[Network], domain: Domain, by_arch: bool = False) -> report.PairSet:
    """The paper's view (validation-chosen networks) when every run has validation scores, else seed pairs;
    ``by_arch``: the validation-chosen networks among all runs of each architecture, and nothing else."""
    from cskill.study.stats import pairs_of

    chosen = validation_choice(nets, domain, by_arch)
    groups = groups_of(nets)
    out = []
    for a, b in pairs_of(set(chosen) | set(groups)):
        if a in chosen and b in chosen:
            out.append(
                (
                    (a, b),
                    [(chosen[a], chosen[b])],
                    f"{nets[chosen[a]].label} vs {nets[chosen[b]].label}, chosen by validation score"
                    f"{' among all runs' if by_arch else ''}",
                )
            )
        elif not by_arch and a in groups and b in groups:
            by_b = {nets[i].seed: i for i in groups[b]}
            seed_pairs = [(i, by_b[nets[i].seed]) for i in groups[a] if nets[i].seed in by_b]
            if seed_pairs:
                out.append(((a, b), seed_pairs, f"{len(seed_pairs)} same-seed pair(s), pooled"))
    return out


def _behaviour(nets: list[Network], domain: Domain, cfg: StudyConfig, out: Path, figures: list[str]) -> dict | None:
    if not (cfg.behaviour and domain.cfg.behaviour.task):
        return None
    chosen_idx = validation_choice(nets, domain)
    chosen = {g: nets[i] for g, i in chosen_idx.items()}
    for g, idx in groups_of(nets).items():  # runs without validation scores: the lowest seed
        chosen.setdefault(g, nets[idx[0]])
    chosen = {g: n for g, n in chosen.items() if not is_agent(n)}  # baselines have no Context/Skill modules
    if not chosen:
        return None
    beh = behaviour.analyse(chosen, domain, cfg.seed, out, cfg.animate)
    beh["table_md"], beh["actions_md"] = behaviour.tables_md(beh)
    fig = behaviour.trajectory_figure(beh, domain)
    if fig is not None:
        plots.save(fig, out / "trajectories.png")
        figures.append("trajectories.png")
    return beh


def _tensorboard(out: Path, figures: list[str]) -> None:
    from PIL import Image

    board = Dashboard(out / "tb")
    for name in figures:
        board.image(f"study/{Path(name).stem}", np.asarray(Image.open(out / name).convert("RGB")), 0)
    board.close()


def save_table(path: Path, table: Table, nets: list[Network]) -> None:
    """The per-episode table plus the list of networks it refers to."""
    savez_atomic(
        path,
        "per-episode table",
        **table,
        network_run=np.array([n.run for n in nets]),
        network_arch=np.array([n.arch for n in nets]),
        network_seed=np.array([n.seed for n in nets]),
        network_group=np.array([group(n) for n in nets]),
    )


def write_index(out: Path, domain: Domain, results: dict[str, dict]) -> None:
    """``out/report.md`` linking the study of each variant (e.g. driving's tracks A and B)."""
    lines = [f"# Generalization study: {domain.name}, {len(results)} variants", ""]
    for name, st in results.items():
        options = ", ".join(f"{k}={v}" for k, v in domain.cfg.study_variants[name].items())
        lines += [
            f"## {name} ({options})",
            "",
            f"Report: [{name}/report.md]({name}/report.md)",
            "",
            "```",
            st["headline"],
            "```",
            "",
        ]
        lines += [
            f"![{f}]({name}/{f})"
            for f in ("map_" + domain.obj_names[0] + ".png", "map_" + domain.obj_names[1] + ".png")
            if (out / name / f).exists()
        ] + [""]
    write_text_atomic(out / "report.md", "\n".join(lines), what="study index")


def dump_json(path: Path, obj) -> None:
    """JSON with numpy scalars, NaN (as null) and int keys made plain."""

    def fix(o):
        if isinstance(o, dict):
            return {str(k): fix(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [fix(v) for v in o]
        if isinstance(o, np.generic):
            o = o.item()
        if isinstance(o, float) and not np.isfinite(o):
            return None
        return o

    write_text_atomic(path, json.dumps(fix(obj), indent=2), what="study numbers")


def headline(st: dict) -> str:
    """A few lines a person reads first."""
    r = StudyResults.from_dict(st)
    lines = [
        f"{r.domain}: {len(st['networks'])} networks x {r.episodes_per_network} episodes "
        f"in {r.total_seconds:.0f} s (evaluation {st['evaluation_seconds']:.0f} s)"
    ]
    for g, s in r.primary.groups.items():
        lines.append(
            f"  {g:>10} ({next(iter(s.values())).seeds} seeds): "
            + ", ".join(f"{k} {v.mean:.3f} +- {v.std:.3f}" for k, v in s.items())
        )
    for pair, entry in r.primary.seed_tests.items():
        for name, e in entry.items():
            lines.append(
                f"  {pair:>10} {name}: mean diff {e.mean_diff:+.3f}, permutation p {e.perm_p:.3g}, "
                f"first better: {'yes' if e.first_better else 'no'}"
            )
    for name, c in r.claim.items():
        lines.append(
            f"  claim, {name} ({c.tests} tests): " + "; ".join(f"{x.pair} {x.objective} {x.verdict}" for x in c.rows)
        )
    return "\n".join(lines)
