"""Does a larger budget still improve a planner? Its scores per budget on grid episodes (FB or driving).

    python tools/planner_budget.py --points 100 --seed 0
    python tools/planner_budget.py --domain drive --points 24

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

BUDGETS = [
    pl.Budget(8, 15, 5),
    pl.Budget(16, 25, 5),
    pl.Budget(32, 25, 5),
    pl.Budget(32, 50, 5),
    pl.Budget(32, 100, 5),
    pl.Budget(64, 50, 5),
    pl.Budget(128, 50, 5),
]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=100, help="grid points drawn (3 episodes each)")
    ap.add_argument("--seed", type=int, default=0, help="study seed (episode seeds) and draw of the points")
    ap.add_argument("--domain", choices=("fb", "drive"), default="fb", help="whose planner")
    args = ap.parse_args(argv)
    if args.domain == "drive":
        return driving(args.points, args.seed)
    domain = Domain(load_domain("fb"))
    tasks = study_tasks(domain, args.seed)
    pick = np.random.default_rng(args.seed).choice(tasks.n_tasks, args.points, replace=False)
    params = {n: tasks.params[pick, :, j].ravel() for j, n in enumerate(tasks.names)}
    seeds = tasks.seeds[pick].ravel()
    floor = pl.heuristic_episodes(params, seeds)
    print(f"{len(seeds)} episodes ({args.points} grid points x 3)")
    print(
        "| budget (candidates, horizon, replan) | simulated ball-steps per step | mean hits | mean pipes | "
        "episodes with 0 hits | seconds |"
    )
    print("|---|---|---|---|---|---|")
    print(
        f"| heuristic floor | 1 | {floor['hits'].mean():.2f} | {floor['pipes'].mean():.2f} | "
        f"{(floor['hits'] == 0).mean():.0%} | |"
    )
    for b in BUDGETS:
        start = time.perf_counter()
        r = pl.plan_episodes(params, seeds, b)
        print(
            f"| {b.candidates}, {b.horizon}, {b.replan} | {b.ball_steps_per_step:.0f} | {r['hits'].mean():.2f} | "
            f"{r['pipes'].mean():.2f} | {(r['hits'] == 0).mean():.0%} | {time.perf_counter() - start:.0f} |",
            flush=True,
        )


def driving(points: int, seed: int) -> None:
    """The driving planner on ``points`` points of the 35 x 35 grid, on track A and on track B."""
    from envs.driving import planner as dp
    from envs.driving.reference import heuristic_reference

    budgets = [dp.Budget(16, 100, 15), dp.Budget(32, 150, 15), dp.Budget(32, 200, 10), dp.Budget(64, 200, 10)]
    tasks = study_tasks(Domain(load_domain("drive")), seed)
    pick = np.random.default_rng(seed).choice(tasks.n_tasks, points, replace=False)
    names = tasks.names
    params = tasks.params[pick, 0]
    seeds = tasks.seeds[pick, 0]
    print(f"{points} grid points, each on track A and on track B")
    print("| budget (candidates, horizon, replan) | track | mean f0 (path cost) | median f0 | reached | seconds |")
    print("|---|---|---|---|---|---|")
    for track in ("A", "B"):
        opts = {"track": np.array([track] * points)}
        floor = heuristic_reference(names, params, seeds, opts)
        print(
            f"| heuristic floor | {track} | {floor['f0'].mean():.0f} | {np.median(floor['f0']):.0f} | "
            f"{floor['reached'].mean():.0%} | |"
        )
        for b in budgets:
            start = time.perf_counter()
            r = dp.planner_reference(names, params, seeds, opts, budget=b)
            print(
                f"| {b.candidates}, {b.horizon}, {b.replan} | {track} | {r['f0'].mean():.0f} | "
                f"{np.median(r['f0']):.0f} | {r['reached'].mean():.0%} | {time.perf_counter() - start:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
