"""The generalization study: ``python generalize.py runs=[DIR,...]`` (glob patterns allowed).

Examples:
    python generalize.py runs='[runs/fb/cs/seed0,runs/fb/c/seed0,runs/fb/s/seed0]'
    python generalize.py runs='runs/sweeps/2026-12-14_10-00-00/*' out=runs/study/fb
    python generalize.py +domain=fb runs='[...]' grid_steps=3 episodes=1   # a quick look
Writes to ``out``: episodes.npz (the per-episode table), report.md, PNG figures,
stats.json, GIFs of the behaviour task, and TensorBoard images under tb/.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from cskill.config import register

register()


@hydra.main(version_base="1.3", config_path="conf", config_name="generalize")
def main(cfg: DictConfig) -> dict:
    from tqdm import tqdm

    from cskill.domain import Domain
    from cskill.study import load_networks, study_tasks
    from cskill import study_run

    plain = OmegaConf.to_container(cfg, resolve=True)
    runs = plain["runs"] if isinstance(plain["runs"], list) else [plain["runs"]]
    try:
        nets = load_networks(runs)
    except (FileNotFoundError, ValueError) as err:
        sys.exit(f"error: {err}")
    if not nets:
        sys.exit("error: no runs given; pass runs=[DIR,...] or a glob such as runs='runs/fb/*/seed*'")
    domain = Domain(plain["domain"] or nets[0].domain)
    if domain.name != nets[0].domain["name"]:
        sys.exit(f"error: the runs were trained on {nets[0].domain['name']!r}, not {domain.name!r}")
    tasks = study_tasks(domain, plain["seed"], plain["grid_steps"], plain["episodes"])
    workers = plain["workers"] or os.cpu_count() or 1
    out = Path(plain["out"])
    out.mkdir(parents=True, exist_ok=True)
    print(f"{len(nets)} networks x {tasks.n_tasks * tasks.seeds.shape[1]} test episodes "
          f"({tasks.n_tasks} grid points x {tasks.seeds.shape[1]}) on {workers} processes -> {out}")
    start = time.perf_counter()
    with tqdm(total=tasks.n_tasks * len(nets), unit="task", disable=not plain["progress"]) as bar:
        result = study_run.run(nets, domain, tasks, workers, out, plain, bar.update, start)
    print(result["headline"])
    return result


if __name__ == "__main__":
    main()
