"""The rollout engine: a whole population on all tasks through one vector env per process.

Slot ``p * T + t`` of the vector env plays task t's episodes for individual p, so
every individual meets exactly the same episodes. Context memory is zeroed at the
first step of each task (``info["task_start"]``) and carried through its episodes.
The result is the per-episode table: one row per (individual, task, episode).
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Mapping, Protocol

import gymnasium
import multiprocessing as mp
import numpy as np
import torch
from gymnasium.vector import AutoresetMode

import envs  # noqa: F401  (registers the ids)
from cskill.domain import Domain, TaskSet
from cskill.networks import PopulationNet
from envs.wrappers import EpisodeSchedule, GroupEpisodesByTaskVector

Table = dict[str, np.ndarray]


def make_vector_env(domain: Domain, n: int):
    """The domain's batched env (its vector_entry_point) with autoreset DISABLED."""
    spec = gymnasium.spec(domain.env_id)
    if spec.vector_entry_point is None:
        raise ValueError(f"{domain.env_id} has no vector_entry_point; cskill plays populations through a batched "
                         "env taking per-sub-env params and reset_mask (the vector envs in envs/ are examples)")
    kwargs = dict(domain.cfg.get("env_kwargs") or {})
    return gymnasium.make_vec(domain.env_id, num_envs=n, vectorization_mode="vector_entry_point",
                              autoreset_mode=AutoresetMode.DISABLED, **kwargs)


def _objective(info: Mapping[str, Any], source: str, idx: np.ndarray) -> np.ndarray:
    if source == "return":
        return info["episode_return"][idx]
    if source == "length":
        return info["episode_length"][idx].astype(np.float64)
    if source.startswith("info:"):
        return np.asarray(info["final_info"][source[5:]])[idx].astype(np.float64)
    raise ValueError(f"objective source must be 'return', 'length' or 'info:KEY', got {source!r}")


def rollout(genomes: np.ndarray, tasks: TaskSet, domain: Domain, arch: str) -> Table:
    """Play every genome on every task; returns the per-episode table.

    Raises ``FloatingPointError`` if a network outputs NaN.
    """
    P, T, E = len(genomes), tasks.n_tasks, tasks.seeds.shape[1]
    n_obs, n_act = domain.cfg["obs_size"], domain.cfg["n_actions"]
    slots = P * T
    schedule = EpisodeSchedule(tasks.names, np.tile(tasks.params, (P, 1, 1)), np.tile(tasks.seeds, (P, 1)),
                               np.tile(np.arange(T)[:, None], (P, E)))
    env = GroupEpisodesByTaskVector(make_vector_env(domain, slots), schedule)
    net = PopulationNet(torch.as_tensor(genomes), arch, n_obs, n_act)
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("slot", "episode", "length", "f0", "f1")}
    obs, info = env.reset()
    net.reset(None, T)
    limit = E * domain.cfg["max_steps"] + 1
    with torch.no_grad():
        for _ in range(limit):
            net.reset(torch.from_numpy(info["task_start"]).reshape(P, T), T)
            out = net.step(torch.from_numpy(np.asarray(obs, dtype=np.float32)).reshape(P, T, n_obs))
            if torch.isnan(out["action"]).any():
                raise FloatingPointError(f"a network of architecture {arch!r} output NaN; "
                                         "check the genomes and the observations for non-finite values")
            obs, _, _, _, info = env.step(domain.map_actions(out["action"].reshape(slots, n_act)))
            done = np.flatnonzero(info["episode_done"])
            if len(done):
                rows["slot"].append(done)
                rows["episode"].append(env.cursor[done] - 1)
                rows["length"].append(info["episode_length"][done])
                for j, ob in enumerate(domain.objectives):
                    rows[f"f{j}"].append(_objective(info, ob["source"], done))
            if env.all_done:
                break
        else:
            raise RuntimeError(f"episodes did not end within {limit} steps; is max_steps "
                               f"({domain.cfg['max_steps']}) right for {domain.env_id}?")
    env.close()
    return _table(rows, tasks, T)


def _table(rows: dict[str, list[np.ndarray]], tasks: TaskSet, T: int) -> Table:
    cat = {k: np.concatenate(v) for k, v in rows.items()}
    slot = cat.pop("slot")
    table = {"individual": slot // T, "task": slot % T, **cat}
    order = np.lexsort((table["episode"], table["task"], table["individual"]))
    table = {k: v[order] for k, v in table.items()}
    table["seed"] = tasks.seeds[table["task"], table["episode"]]
    for j, name in enumerate(tasks.names):
        table[name] = tasks.params[table["task"], table["episode"], j]
    return table


def fitness(table: Table, n: int) -> np.ndarray:
    """Mean (f0, f1) of each individual 0..n-1 over its episodes: (n, 2), natural sense."""
    count = np.bincount(table["individual"], minlength=n)
    if (count == 0).any():
        raise ValueError(f"individuals {np.flatnonzero(count == 0)[:5].tolist()} have no episodes")
    return np.stack([np.bincount(table["individual"], table[f], minlength=n) / count
                     for f in ("f0", "f1")], axis=1)


class Evaluator(Protocol):
    """What the evolution needs from an evaluation engine (local, processes, or distributed)."""

    def evaluate(self, genomes: np.ndarray, tasks: TaskSet) -> Table: ...

    def close(self, force: bool = False) -> None: ...


class LocalEvaluator:
    """Evaluates in this process."""

    def __init__(self, domain: Domain, arch: str):
        self.domain, self.arch = domain, arch

    def evaluate(self, genomes: np.ndarray, tasks: TaskSet) -> Table:
        return rollout(genomes, tasks, self.domain, self.arch)

    def close(self, force: bool = False) -> None:
        pass


def _init_worker() -> None:
    torch.set_num_threads(1)


def _worker_rollout(genomes: np.ndarray, tasks: TaskSet, domain_cfg: dict, arch: str) -> Table:
    return rollout(genomes, tasks, Domain(domain_cfg), arch)


class ProcessEvaluator:
    """Splits the population across worker processes (one torch thread each)."""

    def __init__(self, domain: Domain, arch: str, workers: int):
        self.domain, self.arch, self.workers = domain, arch, workers
        self.pool = ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"), initializer=_init_worker)

    def evaluate(self, genomes: np.ndarray, tasks: TaskSet) -> Table:
        chunks = np.array_split(np.arange(len(genomes)), self.workers)
        chunks = [c for c in chunks if len(c)]
        futures = [self.pool.submit(_worker_rollout, genomes[c], tasks, self.domain.cfg, self.arch) for c in chunks]
        parts = [f.result() for f in futures]
        for c, part in zip(chunks, parts):
            part["individual"] = part["individual"] + c[0]
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    def close(self, force: bool = False) -> None:
        """Shut the workers down; ``force`` (on an interrupt) stops them mid-rollout."""
        if force:
            for proc in list(self.pool._processes.values()):
                proc.terminate()
        self.pool.shutdown(wait=not force, cancel_futures=True)


def make_evaluator(domain: Domain, arch: str, workers: int) -> Evaluator:
    """``workers`` processes (0 = one per core; 1 = in this process)."""
    n = workers or os.cpu_count() or 1
    return LocalEvaluator(domain, arch) if n == 1 else ProcessEvaluator(domain, arch, n)
