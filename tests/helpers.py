"""Test helpers built on public APIs only."""

from __future__ import annotations

import gymnasium
import numpy as np
import torch
from gymnasium.vector import SyncVectorEnv

import envs  # noqa: F401
from cskill.networks import genome_to_module
from envs.wrappers import PerturbParameters


def sync_vector(env_id: str, n: int, params: dict[str, np.ndarray] | None = None) -> SyncVectorEnv:
    """A SyncVectorEnv of single envs whose first episode has sub-env i's ``params`` and later ones nominal.

    That is what the batched envs do with per-sub-env params at ``reset`` and NEXT_STEP autoreset.
    """

    def make(i: int):
        def thunk():
            env = gymnasium.make(env_id)
            if params:
                first = {k: float(v[i]) for k, v in params.items()}
                env = PerturbParameters(env, schedule=[first] + [{}] * 1000)
            return env

        return thunk

    return SyncVectorEnv([make(i) for i in range(n)])


def plain_episodes(domain, genome, arch: str, tasks, per_episode_memory: bool = False) -> list[dict]:
    """One module, one single env, Python loops: the reference the batched engine must equal.

    Plays each task's episodes in order with their params, seed and other reset options;
    the memory is zeroed at each task's start (and each episode's with ``per_episode_memory``).
    Returns each episode's last info with its ``task`` and ``episode`` indices.
    """
    net = genome_to_module(genome, arch, domain.n_obs, domain.n_act)
    env = gymnasium.make(domain.env_id)
    out = []
    for t in range(tasks.n_tasks):
        net.reset_memory()
        for e in range(tasks.seeds.shape[1]):
            if per_episode_memory:
                net.reset_memory()
            options = {
                "params": dict(zip(tasks.names, tasks.params[t, e])),
                **{k: str(v[t, e]) for k, v in tasks.options.items()},
            }
            obs, _ = env.reset(seed=int(tasks.seeds[t, e]), options=options)
            done = False
            while not done:
                with torch.no_grad():
                    action = domain.map_actions(net.act(obs)[None])[0]
                obs, _, term, trunc, info = env.step(action)
                done = term or trunc
            out.append({"task": t, "episode": e, **info})
    return out


def run_summary(arch: str = "cs", seed: int = 0, met: bool = True, validation=None, **fields):
    """A run's summary as a trainer writes it (an evolved run's unless ``kind="baseline"``): met at generation 3
    or not, with these validation means."""
    from cskill.summary import RunSummary

    return RunSummary(
        **{
            "kind": "evolution",
            "domain": "fb",
            "arch": arch,
            "seed": seed,
            "protocol": "paper",
            "rule_met": met,
            "rule_met_at": 3 if met else None,
            "stopped_by_rule": met,
            "final": {},
            "final_scores_are": "",
            "validation": None
            if validation is None
            else {"scores": {k: {"mean": v} for k, v in validation.items()}, "env_steps": 0},
            "wall_time_s": 0.0,
            "env_steps": 0,
            **fields,
        }
    )
