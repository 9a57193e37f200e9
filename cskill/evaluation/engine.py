"""The rollout engine: a whole population on all tasks through one vector env.

Slot ``p * T + t`` of the vector env plays task t's episodes for individual p, so
every individual meets exactly the same episodes. Context memory is zeroed at the
first step of each task (``info["task_start"]``) and carried through its episodes, or
zeroed at every episode's start when the domain says ``memory_reset: episode``.
The result is the per-episode table: one row per (individual, task, episode).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np
import torch
from gymnasium.vector import AutoresetMode

from cskill.config import MemoryReset
from cskill.domain import RESERVED, ActionMap, Domain, TaskSet, mean_scores  # noqa: F401  (re-exported)
from cskill.fused import FusedPopulationNet
from cskill.networks import PopulationNet
from envs.compiled import CompiledRunner
from envs.wrappers import EpisodeSchedule, GroupEpisodesByTaskVector

Table = dict[str, np.ndarray]


def make_vector_env(domain: Domain, n: int):
    """The domain's batched env with autoreset DISABLED: its own (the id's vector_entry_point) when it has one,
    else :class:`envs.physics.ParameterVectorEnv` over its single envs."""
    return domain.make_vec(n, AutoresetMode.DISABLED)


def episode_values(info: Mapping[str, Any], source: str, idx: np.ndarray) -> np.ndarray:
    """The per-episode value of an objective or metric source for the sub-envs ``idx`` that just finished."""
    if source == "return":
        return info["episode_return"][idx]
    if source == "length":
        return info["episode_length"][idx].astype(np.float64)
    if not source.startswith("info:"):  # a step statistic the wrapper keeps (envs.wrappers.parse_step_stat)
        return np.asarray(info["final_info"][source])[idx].astype(np.float64)
    return np.asarray(info["final_info"][source[5:]])[idx].astype(np.float64)


class Player(Protocol):
    """What plays the slots of one rollout: ``reset`` zeroes the memory of the slots where mask (slots,) is
    True (all when None); ``act`` maps observations (slots, n_obs) float32 to env actions (slots, ...)."""

    def reset(self, mask: np.ndarray | None) -> None: ...

    def act(self, obs: np.ndarray) -> np.ndarray: ...


class PlayerSpec(Protocol):
    """What the engine plays: ``len(spec)`` individuals, each on every task, as one picklable recipe that
    travels to worker processes and Ray actors. :class:`Genomes` is evolution's (an architecture and its
    parameter vectors); a trained agent is another (``cskill.baseline.agent_file.AgentSpec``, one individual).
    ``part`` gives individuals ``pop`` (the evaluators cut a population into jobs); ``player`` builds the
    :class:`Player` of those individuals for ``n_tasks`` tasks each."""

    label: str

    def __len__(self) -> int: ...

    def part(self, pop: slice) -> PlayerSpec: ...

    def player(self, domain: Domain, n_tasks: int, backend: str = "fused") -> Player: ...


class Genomes:
    """Evolved networks of one architecture as a :class:`PlayerSpec`: one individual per row of ``genomes``
    (float32, (individuals, parameters))."""

    def __init__(self, arch: str, genomes: np.ndarray):
        self.arch, self.genomes = arch, np.asarray(genomes, dtype=np.float32)
        if self.genomes.ndim != 2:
            raise ValueError(f"genomes of shape {self.genomes.shape}: one row per individual is expected")
        self.label = arch

    def __len__(self) -> int:
        return len(self.genomes)

    def part(self, pop: slice) -> Genomes:
        return Genomes(self.arch, self.genomes[pop])

    def player(self, domain: Domain, n_tasks: int, backend: str = "fused") -> GenomePlayer:
        return GenomePlayer(domain, self.arch, self.genomes, n_tasks, backend)


class TorchPopulationNet:
    """The torch reference (``PopulationNet``, one batched step of about 20 torch calls) behind the slot
    interface of :class:`~cskill.fused.FusedPopulationNet`: ``reset(mask (S,))``, ``act(obs (S, n_obs))``."""

    def __init__(self, genomes: np.ndarray, arch: str, n_obs: int, n_act: int, n_tasks: int):
        self.net = PopulationNet(torch.as_tensor(genomes), arch, n_obs, n_act)
        self.P, self.T, self.n_act = len(genomes), n_tasks, n_act

    def reset(self, mask: np.ndarray | None) -> None:
        self.net.reset(None if mask is None else torch.from_numpy(mask).reshape(self.P, self.T), self.T)

    def act(self, obs: np.ndarray) -> np.ndarray:
        out = self.net.step(torch.from_numpy(obs).reshape(self.P, self.T, -1))
        return out["action"].numpy().reshape(self.P * self.T, self.n_act)


BACKENDS = {"fused": FusedPopulationNet, "torch": TorchPopulationNet}


class GenomePlayer:
    """Evolved genomes of one architecture as a :class:`Player`: one compiled step of the whole population
    (``backend="fused"``, the default) or the torch reference (``"torch"``)."""

    def __init__(self, domain: Domain, arch: str, genomes: np.ndarray, n_tasks: int, backend: str = "fused"):
        if backend not in BACKENDS:
            raise ValueError(f"unknown network backend {backend!r}; choose one of {tuple(BACKENDS)}")
        self.domain, self.arch = domain, arch
        self.net = BACKENDS[backend](genomes, arch, domain.n_obs, domain.n_act, n_tasks)

    def reset(self, mask: np.ndarray | None) -> None:
        self.net.reset(mask)

    def compiled_runner(self) -> CompiledRunner | None:
        """The network and the env's steps in one compiled loop (``run_compiled`` of the episode wrappers, the
        :mod:`envs.compiled` contract), when the backend is compiled and the action space is ``MultiBinary``
        (threshold); else None."""
        if not isinstance(self.net, FusedPopulationNet) or self.domain.action is not ActionMap.threshold:
            return None
        run = self.net.threshold_runner()

        def checked(k: int, *args) -> int:
            done = run(k, *args)
            if done < k:
                raise FloatingPointError(
                    f"a network of architecture {self.arch!r} output NaN; "
                    "check the genomes and the observations for non-finite values"
                )
            return done

        return checked

    def act(self, obs: np.ndarray) -> np.ndarray:
        action = self.net.act(obs)
        if np.isnan(action).any():
            raise FloatingPointError(
                f"a network of architecture {self.arch!r} output NaN; "
                "check the genomes and the observations for non-finite values"
            )
        return self.domain.map_actions(action)


def rollout(
    domain: Domain,
    players: PlayerSpec,
    tasks: TaskSet,
    backend: str = "fused",
    compiled: bool = True,
) -> Table:
    """Play every individual of ``players`` on every task; returns the per-episode table.

    ``players``: a :class:`PlayerSpec`, e.g. :class:`Genomes` (an architecture and its parameter vectors) or a
    trained agent's spec. ``backend``: how genomes are played (:class:`GenomePlayer`). ``compiled``: where the
    player and the env both offer it (the fused backend on an env with a compiled ``MultiBinary`` step), the
    steps between episode ends run in one compiled loop with no Python per step: the same numbers (tested),
    several times faster, after numba compiles the loop once per process (a few seconds; it cannot be cached, as it
    is compiled for the env's step function). The evaluators take it from ``EvaluatorConfig.compiled_loop``
    (default on); off plays step by step, the reference the compiled loop is tested against.
    Raises ``FloatingPointError`` if a network outputs NaN.
    """
    P, T, E = len(players), tasks.n_tasks, tasks.seeds.shape[1]
    slots = P * T
    schedule = EpisodeSchedule(
        tasks.names,
        np.tile(tasks.params, (P, 1, 1)),
        np.tile(tasks.seeds, (P, 1)),
        np.tile(np.arange(T)[:, None], (P, E)),
        options={k: np.tile(v, (P, 1)) for k, v in tasks.options.items()},
    )
    start_key = "episode_start" if domain.cfg.memory_reset is MemoryReset.episode else "task_start"
    env = GroupEpisodesByTaskVector(make_vector_env(domain, slots), schedule, domain.step_stats)
    player = players.player(domain, T, backend)
    sources = [o.source for o in domain.objectives] + [m.source for m in domain.cfg.metrics]
    columns = ["f0", "f1", *domain.metric_names]
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("slot", "episode", "length", *columns)}
    fast = player.compiled_runner() if compiled and isinstance(player, GenomePlayer) else None
    try:
        obs, info = env.reset()
        player.reset(None)
        limit = E * domain.max_steps + 1
        with torch.no_grad():
            for _ in range(limit):
                if info[start_key].any():
                    player.reset(info[start_key])
                if fast is not None:  # the steps before the next episode end, compiled
                    ran = env.run_compiled(fast, obs)
                    obs = obs if ran is None else ran
                obs, _, _, _, info = env.step(player.act(np.asarray(obs, dtype=np.float32)))
                done = np.flatnonzero(info["episode_done"])
                if len(done):
                    rows["slot"].append(done)
                    rows["episode"].append(env.cursor[done] - 1)
                    rows["length"].append(info["episode_length"][done])
                    for col, src in zip(columns, sources):
                        rows[col].append(episode_values(info, src, done))
                if env.all_done:
                    break
            else:
                raise RuntimeError(
                    f"episodes did not end within {limit} steps; is max_episode_steps "
                    f"({domain.max_steps}) right for {domain.env_id}?"
                )
    finally:
        env.close()
    return _table(rows, tasks, T)


def _table(rows: dict[str, list[np.ndarray]], tasks: TaskSet, T: int) -> Table:
    cat = {k: np.concatenate(v) for k, v in rows.items()}
    slot = cat.pop("slot")
    table = {"individual": slot // T, "task": slot % T, **cat}
    table = sort_table(table, "individual")
    table["seed"] = tasks.seeds[table["task"], table["episode"]]
    for j, name in enumerate(tasks.names):
        table[name] = tasks.params[table["task"], table["episode"], j]
    for name, value in tasks.options.items():
        table[name] = value[table["task"], table["episode"]]
    return table


def sort_table(table: Table, by: str) -> Table:
    """Rows ordered by (``by``, task, episode)."""
    order = np.lexsort((table["episode"], table["task"], table[by]))
    return {k: v[order] for k, v in table.items()}


def concat_tables(parts: list[Table]) -> Table:
    """Tables with the same columns, one after the other."""
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
