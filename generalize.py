"""The generalization study: ``python generalize.py runs=[DIR,...]`` (glob patterns allowed).

Examples:
    python generalize.py runs='[runs/fb/cs/seed0,runs/fb/c/seed0,runs/fb/s/seed0]'
    python generalize.py runs='runs/sweeps/2026-12-14_10-00-00/*' out=runs/study/fb
    python generalize.py runs='[...]' grid_steps=3 episodes=1   # a quick look
Writes to ``out``: episodes.npz (the per-episode table), report.md, PNG figures,
stats.json, GIFs of the behaviour task, and TensorBoard images under tb/. Until it
has finished, ``out`` holds a file INCOMPLETE.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from cskill.config import register

register()


def prepare(cfg):
    """Check everything before a file is written: settings, networks, domain; returns (nets, domain, tasks)."""
    from cskill.config import check_study
    from cskill.domain import Domain
    from cskill.study.grid import study_tasks
    from cskill.study.runs import load_networks

    check_study(cfg)
    runs = cfg.runs if isinstance(cfg.runs, list) else [cfg.runs]
    nets = load_networks(runs, cfg.include_unfinished)
    if not nets:
        raise ValueError("no runs given; pass runs=[DIR,...] or a glob such as runs='runs/fb/*/seed*'")
    domain = Domain(cfg.domain or nets[0].domain)
    if domain.name != nets[0].domain.name:
        raise ValueError(f"the runs were trained on {nets[0].domain.name!r}, not {domain.name!r}")
    return nets, domain, study_tasks(domain, cfg.seed, cfg.grid_steps, cfg.episodes)


@hydra.main(version_base="1.3", config_path="conf", config_name="generalize")
def main(cfg: DictConfig) -> dict:
    from tqdm import tqdm

    from cskill.evaluation import make_evaluator
    from cskill.study import pipeline

    cfg = OmegaConf.to_object(cfg)
    try:
        nets, domain, tasks = prepare(cfg)
    except (FileNotFoundError, ValueError) as err:
        sys.exit(f"error: {err}")
    out = Path(cfg.out)
    try:
        evaluator = make_evaluator(domain, cfg.workers, cfg.evaluator)
    except RuntimeError as err:  # EvaluatorError: no cluster there
        sys.exit(f"error: {err}")
    print(f"{len(nets)} networks x {tasks.n_episodes} test episodes ({tasks.n_tasks} grid points x "
          f"{tasks.seeds.shape[1]}) -> {out}", flush=True)
    interrupted = False
    try:
        with tqdm(total=tasks.n_tasks * len(nets), unit="task", disable=not cfg.progress) as bar:
            result = pipeline.run(nets, domain, tasks, evaluator, out, cfg, bar.update)
    except KeyboardInterrupt:
        interrupted = True
        sys.exit(f"\ninterrupted: {out} is incomplete (it holds {pipeline.MARKER}); run the study again")
    finally:
        evaluator.close(force=interrupted)
    print(result["headline"])
    return result


if __name__ == "__main__":
    main()
