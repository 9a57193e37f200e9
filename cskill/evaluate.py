"""Score final networks on fresh episodes at fixed parameters.

    python -m cskill.evaluate runs/fb/cs/seed0 --episodes 100            # nominal
    python -m cskill.evaluate runs/fb/*/seed0 --param gravity=0.6 --seed 7

Each episode is its own task (fresh context memory); seeds come from ``--seed``.
"""

from __future__ import annotations

import argparse

import numpy as np

from cskill.checks import seed_errors
from cskill.domain import Domain
from cskill.evaluation import make_evaluator
from cskill.limits import episodes_errors
from cskill.study.runs import load_networks
from cskill.study.stats import evaluate_networks
from cskill.trust import trusted_domain
from envs.parameters import parse_assignments, positive_int


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seed must be an integer >= 0, got {text!r}") from None
    if seed_errors(value, "--seed"):
        raise argparse.ArgumentTypeError(seed_errors(value, "--seed")[0])
    return value


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="run directories (or glob patterns) holding final/network.pt")
    ap.add_argument("--episodes", type=positive_int, default=100, help="fresh episodes per network (default: 100)")
    ap.add_argument("--param", action="append", default=[], help="NAME=VALUE, others nominal (repeatable)")
    ap.add_argument("--seed", type=_seed, default=2026, help="seed of the episodes, an integer >= 0 (default: 2026)")
    ap.add_argument("--workers", type=int, default=0, help="processes (default: 0, one per core)")
    args = ap.parse_args(argv)
    if args.workers < 0:
        ap.error(f"--workers must be >= 0, got {args.workers}")
    if episodes_errors(args.episodes, "--episodes"):
        ap.error(episodes_errors(args.episodes, "--episodes")[0])
    try:
        nets = load_networks(args.runs, include_unfinished=True)
        domain = Domain(trusted_domain(nets[0].domain, source=nets[0].run))
        for net in nets[1:]:
            trusted_domain(net.domain, domain.cfg, source=net.run)
        point = domain.nominal()
        for name, value in parse_assignments(args.param).items():
            if name not in domain.names:
                raise ValueError(f"unknown parameter {name!r}; known: {list(domain.names)}")
            point[domain.names.index(name)] = value
        tasks = domain.fixed_tasks(np.repeat(point[None], args.episodes, 0), 1, args.seed)
        evaluator = make_evaluator(domain, args.workers)
        try:
            table = evaluate_networks(nets, domain, tasks, evaluator)
        finally:
            evaluator.close()
    except (FileNotFoundError, ValueError) as err:  # a bad run, a bad --param, or a value the env refuses
        raise SystemExit(f"error: {err}") from None
    results = {}
    cols = [(f"f{j}", ob.name) for j, ob in enumerate(domain.objectives)] + [(m, m) for m in domain.metric_names]
    for i, net in enumerate(nets):
        m = table["network"] == i
        results[net.run] = {name: float(table[c][m].mean()) for c, name in cols}
        scores = ", ".join(f"{k} {v:.3f}" for k, v in results[net.run].items())
        print(f"{net.label:>14}  {net.run}: mean over {int(m.sum())} episodes: {scores}")
    return results


if __name__ == "__main__":
    main()
