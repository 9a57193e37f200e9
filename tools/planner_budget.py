"""Does a larger budget still improve the Flappy Ball planner? Mean hits and pipes per budget on grid episodes.

    python tools/planner_budget.py --points 100 --seed 0

Draws ``--points`` points of the study grid (conf/domain/fb.yaml: 10 steps per axis over
the generalization ranges, all four parameters at once) with their study episode seeds,
plays them with each budget and prints one row per budget (and the heuristic floor).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cskill.config import load_domain
from cskill.domain import Domain
from cskill.study.grid import study_tasks
from envs.flappy_ball import planner as pl

BUDGETS = [pl.Budget(8, 15, 5), pl.Budget(16, 25, 5), pl.Budget(32, 25, 5), pl.Budget(32, 50, 5), pl.Budget(32, 100, 5),
           pl.Budget(64, 50, 5), pl.Budget(128, 50, 5)]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=100, help="grid points drawn (3 episodes each)")
    ap.add_argument("--seed", type=int, default=0, help="study seed (episode seeds) and draw of the points")
    args = ap.parse_args(argv)
    domain = Domain(load_domain("fb"))
    tasks = study_tasks(domain, args.seed)
    pick = np.random.default_rng(args.seed).choice(tasks.n_tasks, args.points, replace=False)
    params = {n: tasks.params[pick, :, j].ravel() for j, n in enumerate(tasks.names)}
    seeds = tasks.seeds[pick].ravel()
    floor = pl.heuristic_episodes(params, seeds)
    print(f"{len(seeds)} episodes ({args.points} grid points x 3)")
    print("| budget (candidates, horizon, replan) | simulated ball-steps per step | mean hits | mean pipes | "
          "episodes with 0 hits | seconds |")
    print("|---|---|---|---|---|---|")
    print(f"| heuristic floor | 1 | {floor['hits'].mean():.2f} | {floor['pipes'].mean():.2f} | "
          f"{(floor['hits'] == 0).mean():.0%} | |")
    for b in BUDGETS:
        start = time.perf_counter()
        r = pl.plan_episodes(params, seeds, b)
        print(f"| {b.candidates}, {b.horizon}, {b.replan} | {b.ball_steps_per_step:.0f} | {r['hits'].mean():.2f} | "
              f"{r['pipes'].mean():.2f} | {(r['hits'] == 0).mean():.0%} | {time.perf_counter() - start:.0f} |",
              flush=True)


if __name__ == "__main__":
    main()
