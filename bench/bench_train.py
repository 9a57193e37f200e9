"""Training benchmark: one Flappy Ball generation, batched engine vs the authors' naive path."""

from __future__ import annotations

import resource
import time

import gymnasium
import numpy as np
import torch

import envs  # noqa: F401
from cskill.config import load_domain
from cskill.domain import Domain
from cskill.evaluation import make_evaluator
from cskill.networks import count_params, genome_to_module


def naive_rollouts(genomes: np.ndarray, domain: Domain, tasks, n: int) -> int:
    """The authors' way: one env and one torch module per rollout, Python loops; returns steps."""
    env = gymnasium.make(domain.env_id)
    steps = 0
    for p in range(n):
        net = genome_to_module(genomes[p], "cs", 6, 2)
        net.reset_memory()
        params = dict(zip(tasks.names, tasks.params[0, 0]))
        obs, _ = env.reset(seed=int(tasks.seeds[0, 0]), options={"params": params})
        done = False
        while not done:
            with torch.no_grad():
                a = (net(torch.as_tensor(obs).reshape(1, -1))["action"][0] > 0).numpy().astype(np.int8)
            obs, _, term, trunc, _ = env.step(a)
            done = term or trunc
            steps += 1
    return steps


def main(population: int = 192, naive_sample: int = 6) -> None:
    torch.set_num_threads(1)
    domain = Domain(load_domain("fb"))
    genomes = np.random.default_rng(0).normal(size=(population, count_params("cs", 6, 2))).astype(np.float32)
    tasks = domain.training_tasks(np.random.default_rng(0))
    evaluator = make_evaluator(domain, 0)
    evaluator.evaluate("cs", genomes[:8], tasks)  # start the workers
    start = time.perf_counter()
    table = evaluator.evaluate("cs", genomes, tasks)
    gen_s = time.perf_counter() - start
    evaluator.close()
    fast = table["length"].sum() / gen_s
    start = time.perf_counter()
    steps = naive_rollouts(genomes, domain, tasks, naive_sample)
    slow = steps / (time.perf_counter() - start)
    peak = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
               resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024
    print(f"Flappy Ball generation: {population} individuals x {len(table['f0']) // population} episodes x 500 steps")
    print(f"  batched engine (all cores): {fast:>10,.0f} rollout-steps/s, {gen_s:.2f} s per generation")
    print(f"  naive path (1 env + 1 module per rollout, {naive_sample} rollouts): {slow:>10,.0f} rollout-steps/s")
    print(f"  ratio: {fast / slow:.0f}x (target >= 100x; generation target <= 3 s); peak RSS {peak:.0f} MB")


if __name__ == "__main__":
    main()
