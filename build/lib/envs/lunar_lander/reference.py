"""The LunarLander floor: Gymnasium's own fixed heuristic lander, batched, on given episodes.

:func:`heuristic_actions` is ``gymnasium.envs.box2d.lunar_lander.heuristic`` (discrete
actions) on a batch of observations, the same float32 operations in the same order
(tested action for action). It knows nothing of the episode's physics: it is the
study's floor (``references: {heuristic: ...}`` in conf/domain/ll.yaml), not what is
achievable. A physics-aware planner for LunarLander needs copies of a Box2D world
mid-episode, which pybox2d does not offer (a copy by replay costs O(t) per branch);
see the README for its cost.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode

from envs.lunar_lander.vector import LunarLanderVectorEnv


def heuristic_actions(s: np.ndarray, continuous: bool = False) -> np.ndarray:
    """Gymnasium's heuristic for N observations (N, 8) float32 -> Discrete(4) actions (N,), or with
    ``continuous`` its Box(2) actions (N, 2)."""
    angle_targ = np.clip(s[:, 0] * 0.5 + s[:, 2] * 1.0, -0.4, 0.4)  # = its two ifs
    hover_targ = 0.55 * np.abs(s[:, 0])
    angle_todo = (angle_targ - s[:, 4]) * 0.5 - (s[:, 5]) * 1.0
    hover_todo = (hover_targ - s[:, 1]) * 0.5 - (s[:, 3]) * 0.5
    contact = (s[:, 6] != 0) | (s[:, 7] != 0)
    angle_todo = np.where(contact, 0, angle_todo)
    hover_todo = np.where(contact, -(s[:, 3]) * 0.5, hover_todo)
    if continuous:
        return np.clip(np.stack([hover_todo * 20 - 1, -angle_todo * 20], 1), -1, +1)
    a = np.zeros(len(s), dtype=np.int64)
    a = np.where(angle_todo > +0.05, 1, a)
    a = np.where(angle_todo < -0.05, 3, a)
    return np.where((hover_todo > np.abs(angle_todo)) & (hover_todo > 0.05), 2, a)


def heuristic_episodes(
    params: dict[str, np.ndarray], seeds: np.ndarray, continuous: bool = False
) -> dict[str, np.ndarray]:
    """Every episode (one lander each, all at once) played by the heuristic; per-episode return and length."""
    n = len(seeds)
    env = LunarLanderVectorEnv(n, continuous=continuous, autoreset_mode=AutoresetMode.DISABLED)
    try:
        obs, _ = env.reset(seed=[int(s) for s in seeds], options={"params": params})
        ret, length = np.zeros(n), np.zeros(n, dtype=np.int64)
        live = np.ones(n, dtype=bool)
        while live.any():
            obs, reward, term, trunc, _ = env.step(heuristic_actions(obs, continuous))
            ret += np.where(live, reward, 0.0)
            length += live
            live &= ~(term | trunc)
    finally:
        env.close()
    return {"return": ret, "length": length.astype(np.float64)}


def heuristic_reference(
    names,
    params: np.ndarray,
    seeds: np.ndarray,
    options=None,
    chunk: int = 1024,
    workers: int | None = None,
    continuous: bool = False,
) -> dict[str, np.ndarray]:
    """The study's floor hook: the heuristic on episodes given as a parameter matrix (names order) and seeds,
    in chunks over ``workers`` processes (default one per core; results do not depend on the split)."""
    return in_chunks(heuristic_episodes, names, params, seeds, (continuous,), chunk, workers)


def in_chunks(
    play, names, params: np.ndarray, seeds: np.ndarray, extra: tuple, chunk: int, workers: int | None
) -> dict[str, np.ndarray]:
    """``play(params dict, seeds, *extra)`` on chunks of the episodes over ``workers`` processes, results joined."""
    from envs.chunks import in_chunks as chunks

    cols = {n: np.asarray(params[:, j], dtype=np.float64) for j, n in enumerate(names)}
    return chunks(play, cols, seeds, extra, chunk, workers, ("return", "length"))


def heuristic_reference_continuous(
    names, params: np.ndarray, seeds: np.ndarray, options=None, **kwargs
) -> dict[str, np.ndarray]:
    """:func:`heuristic_reference` with Gymnasium's continuous heuristic (conf/domain/llc.yaml)."""
    return heuristic_reference(names, params, seeds, options, continuous=True, **kwargs)
