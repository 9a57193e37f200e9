"""Baseline training benchmark: the batched training env against SB3's DummyVecEnv over the single wrapped envs.

Both give the same transitions and the same trained weights (tests/test_baseline.py); this measures what the
batched env saves, in the env alone and in a whole PPO update cycle of ``algo=ppo_arch arch=cs`` (RecurrentPPO).
"""

from __future__ import annotations

import time

import gymnasium
import numpy as np
import torch

from cskill.baseline import agents
from cskill.config import load_algo, load_domain
from cskill.domain import Domain


def _env_rate(domain: Domain, batched: bool, n_envs: int, steps: int) -> float:
    venv = agents.make_vec_env(domain, load_algo("ppo_arch"), n_envs, 0, batched=batched)
    venv.seed(1)
    venv.reset()
    rng = np.random.default_rng(0)
    if isinstance(venv.action_space, gymnasium.spaces.Discrete):
        acts = rng.integers(0, venv.action_space.n, size=(steps, n_envs))
    else:
        acts = rng.uniform(-1, 1, size=(steps, n_envs, *venv.action_space.shape)).astype(np.float32)
    for a in acts[:50]:  # warm-up: the compiled kernels are built on first use
        venv.step(a)
    start = time.perf_counter()
    for a in acts[50:]:
        venv.step(a)
    rate = (steps - 50) * n_envs / (time.perf_counter() - start)
    venv.close()
    return rate


def _train_rate(domain: Domain, batched: bool, n_envs: int, timesteps: int) -> float:
    algo = load_algo("ppo_arch", arch="cs")
    model = agents.new_model(domain, algo, agents.make_vec_env(domain, algo, n_envs, 0, batched=batched), 0)
    start = time.perf_counter()
    model.learn(timesteps)
    rate = timesteps / (time.perf_counter() - start)
    model.get_env().close()
    return rate


def main(n_envs: int = 8) -> None:
    torch.set_num_threads(1)
    print(f"Baseline training envs, {n_envs} envs, one core (batched env vs DummyVecEnv of the single envs):")
    for name, steps in (("fb", 1500), ("ll", 1500), ("drive", 600)):
        domain = Domain(load_domain(name))
        fast, slow = _env_rate(domain, True, n_envs, steps), _env_rate(domain, False, n_envs, steps)
        print(f"  {name:5s} env alone:  {fast:>9,.0f} vs {slow:>9,.0f} env-steps/s  ratio {fast / slow:.1f}x")
    domain = Domain(load_domain("fb"))
    fast, slow = _train_rate(domain, True, n_envs, 4 * 4096), _train_rate(domain, False, n_envs, 4 * 4096)
    print(
        f"  fb    ppo_arch cs training (4 RecurrentPPO rounds): {fast:>7,.0f} vs {slow:>7,.0f} env-steps/s"
        f"  ratio {fast / slow:.2f}x"
    )


if __name__ == "__main__":
    main()
