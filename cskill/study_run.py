"""One generalization study from networks to report: the steps ``generalize.py`` runs."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

from cskill import behaviour, report
from cskill.dashboard import Dashboard
from cskill.domain import Domain, TaskSet
from cskill.study import Network, arch_summary, compare, dump_json, evaluate_networks, save_table


def run(nets: list[Network], domain: Domain, tasks: TaskSet, workers: int, out: Path, cfg: dict,
        progress: Callable[[int], None], start: float) -> dict:
    """Evaluate, test, draw, write; returns the stats with a one-paragraph headline."""
    table = evaluate_networks(nets, domain, tasks, workers, progress)
    eval_seconds = time.perf_counter() - start
    save_table(out / "episodes.npz", table, nets)
    comparison, summary = compare(table, nets, domain), arch_summary(table, nets, domain)
    figures = _figures(table, nets, domain, out)
    beh = None
    if cfg["behaviour"] and domain.cfg.get("behaviour_task"):
        beh = behaviour.analyse(nets, domain, cfg["seed"], out, cfg["animate"])
        beh["table_md"], beh["actions_md"] = behaviour.tables_md(beh)
        report.save(behaviour.trajectory_figure(beh, domain), out / "trajectories.png")
        figures.append("trajectories.png")
    seconds = time.perf_counter() - start
    n_eps = tasks.n_tasks * tasks.seeds.shape[1]
    (out / "report.md").write_text(report.markdown(domain, nets, comparison, summary, n_eps, seconds, beh, figures))
    stats = {"domain": domain.name, "episodes_per_network": n_eps, "networks": [n.label for n in nets],
             "evaluation_seconds": eval_seconds, "total_seconds": seconds, "comparison": comparison,
             "architectures": summary,
             "behaviour": None if beh is None else {"rows": beh["rows"], "actions": beh["actions"]}}
    dump_json(out / "stats.json", stats)
    _tensorboard(out, figures)
    stats["headline"] = headline(stats, domain)
    return stats


def _figures(table, nets, domain: Domain, out: Path) -> list[str]:
    names = ["differences.png"]
    report.save(report.difference_histograms(table, nets, domain), out / names[0])
    if len(domain.names) >= 2:
        for j, ob in enumerate(domain.objectives):
            names.append(f"map_{ob['name']}.png")
            report.save(report.score_maps(table, nets, domain, j), out / names[-1])
    return names


def _tensorboard(out: Path, figures: list[str]) -> None:
    import numpy as np
    from PIL import Image

    board = Dashboard(out / "tb")
    for name in figures:
        img = np.asarray(Image.open(out / name).convert("RGB"))
        board.image(f"study/{Path(name).stem}", img, 0)
    board.close()


def headline(stats: dict, domain: Domain) -> str:
    """A few lines a person reads first."""
    lines = [f"{stats['domain']}: {len(stats['networks'])} networks x {stats['episodes_per_network']} episodes "
             f"in {stats['total_seconds']:.0f} s (evaluation {stats['evaluation_seconds']:.0f} s)"]
    for arch, s in stats["architectures"].items():
        lines.append(f"  {arch:>8}: " + ", ".join(f"{k} {v['mean']:.3f} +- {v['std']:.3f}" for k, v in s.items()))
    for pair, entry in stats["comparison"].items():
        for name, e in entry.items():
            p = e["pooled"]
            lines.append(f"  {pair:>6} {name}: median diff {p['median_diff']:+.3f}, mean diff {p['mean_diff']:+.3f}, "
                         f"effect {p['effect']:+.3f}, p={p['p']:.2g}; first wins on {e['first_wins_on']}/"
                         f"{len(e['seeds'])} seeds")
    return "\n".join(lines)
