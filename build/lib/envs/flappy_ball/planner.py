"""How good could a controller be? A physics-aware planner and a fixed heuristic on Flappy Ball episodes.

The planner knows each episode's true physics and course: it copies the batched
simulator's state (:class:`~envs.flappy_ball.fused.FusedFlappyBallSim`) into
``candidates`` clones per episode and plays ``horizon`` steps ahead in each, then acts
for ``replan`` steps as the best clone did and plans again (receding-horizon shooting).
A candidate is a closed-loop rule with its own parameters (flap when below the next
gap's centre + an offset and falling faster than a threshold; forward when slower
than a target speed) whose first ``replan`` actions are flipped at random with a
candidate's own probability; candidate 0 is the previous winner's rule, unflipped. A
candidate's cost is the discounted (0.97 per step) sum of 100 x its hits (pipe
contacts and 5 per off-screen step) minus the pipes it passes, plus the distance from
the next gap's centre at its end, in screens. (Open-loop random action sequences were
tried first: they get worse with a longer horizon, since almost every random
sequence hits something far ahead.)

Its score is an estimate of the achievable, an upper bound on what a controller can
be expected to reach (it sees the future course and the physics), not a proof of
optimality; ``tools/planner_budget.py`` shows how much a larger budget still buys. The
random draws come from a counter-based hash of (planner seed, episode seed, step,
candidate), so an episode's result does not depend on the other episodes of the batch.

The floor is :func:`heuristic_actions`, a three-line reactive controller (flap when
below the next gap's centre and falling; forward when slow), on the same episodes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from gymnasium.utils import seeding

from envs.flappy_ball import sim as fb
from envs.flappy_ball.fused import FusedFlappyBallSim
from envs.planning import PlanBudget

STATE = (
    "y",
    "vy",
    "vx",
    "last_dy",
    "track",
    "px",
    "gaps",
    "hit",
    "n_spawned",
    "n_passed",
    "n_removed",
    "hits",
    "pipe_hits",
    "offscreen_steps",
    "pipes",
    "t",
)
COLUMNS = ("hits", "pipes", "pipe_hits", "offscreen_steps")
_ROWS = 1 << 16
_DISCOUNT = 0.97


@dataclass(frozen=True)
class Budget(PlanBudget):
    """The planner's search budget: candidate sequences per plan, their length, steps between plans."""

    candidates: int = 32
    horizon: int = 50
    replan: int = 5

    @property
    def ball_steps_per_step(self) -> float:
        """Simulated ball-steps per real step of one episode."""
        return self.candidates * self.horizon / self.replan


def _start(params: Mapping[str, np.ndarray], seeds: np.ndarray, rules: str = "authors") -> FusedFlappyBallSim:
    n = len(seeds)
    sim = FusedFlappyBallSim(n, rules)
    sim.reset(
        np.ones(n, dtype=bool),
        [seeding.np_random(int(s))[0] for s in seeds],
        {k: np.asarray(params[k], dtype=np.float64) for k in fb.PARAM_NAMES},
    )
    return sim


def _uniform(*keys: np.ndarray) -> np.ndarray:
    """Uniform [0, 1) floats from a splitmix64 hash of broadcast integer keys (counter-based, order-free)."""
    z = np.zeros(np.broadcast_shapes(*(np.shape(k) for k in keys)), dtype=np.uint64)
    with np.errstate(over="ignore"):
        for k in keys:
            z = z * np.uint64(0x9E3779B97F4A7C15) + np.asarray(k).astype(np.uint64)
            z ^= z >> np.uint64(30)
            z *= np.uint64(0xBF58476D1CE4E5B9)
            z ^= z >> np.uint64(27)
            z *= np.uint64(0x94D049BB133111EB)
            z ^= z >> np.uint64(31)
    return (z >> np.uint64(11)).astype(np.float64) / float(2**53)


def _next_gap_offset(sim: FusedFlappyBallSim) -> np.ndarray:
    """|y - centre of the next gap not yet passed| in screens."""
    k = np.minimum(sim.n_passed, fb.MAX_PIPES - 1)
    return np.abs(sim.y - sim.gaps[np.arange(sim.n), k]) / fb.SCREEN


def plan_episodes(
    params: Mapping[str, np.ndarray],
    seeds: np.ndarray,
    budget: Budget = Budget(),
    seed: int = 0,
    chunk: int = 512,
    progress=None,
    actions: bool = False,
    rules: str = "authors",
) -> dict[str, np.ndarray]:
    """Play every episode (``params[name][i]``, ``seeds[i]``) of the game ``rules`` with the planner;
    per-episode hits, pipes, parts (and with ``actions`` the (M, 500, 2) actions it took)."""
    seeds = np.asarray(seeds, dtype=np.int64)
    out = {c: np.zeros(len(seeds), dtype=np.int64) for c in COLUMNS}
    if actions:
        out["actions"] = np.zeros((len(seeds), fb.EPISODE_STEPS, 2), dtype=np.int8)
    for lo in range(0, len(seeds), chunk):
        sl = slice(lo, min(lo + chunk, len(seeds)))
        res = _plan_chunk(
            {k: np.asarray(v, dtype=np.float64)[sl] for k, v in params.items()}, seeds[sl], budget, seed, rules
        )
        for c in out:
            out[c][sl] = res[c]
        if progress is not None:
            progress(sl.stop - sl.start)
    return out


def _plan_chunk(params, seeds, budget: Budget, seed: int, rules: str = "authors") -> dict[str, np.ndarray]:
    m, k, h, r = len(seeds), budget.candidates, budget.horizon, budget.replan
    real = _start(params, seeds, rules)
    shadow = FusedFlappyBallSim(m * k, rules)
    for name in fb.PARAM_NAMES:
        shadow.params[name] = np.repeat(real.params[name], k)
    table = np.random.default_rng([seed, r]).random((_ROWS, r, 2))  # per-step flip draws, rows picked by hash
    cand = np.arange(k)[None, :]
    ep = seeds[:, None]
    keep = np.array([0.0, 0.5, 8.0])  # the previous best candidate's policy (offset, vy threshold, speed)
    best_policy = np.tile(keep, (m, 1))
    discount = _DISCOUNT ** np.arange(h)
    all_real = np.ones(m, dtype=bool)
    rows = np.arange(m)
    taken = np.zeros((m, fb.EPISODE_STEPS, 2), dtype=np.int8)
    for t0 in range(0, fb.EPISODE_STEPS, r):
        u = [_uniform(seed, ep, t0, cand, j) for j in range(5)]
        policy = np.stack([0.3 * u[0] - 0.15, 0.3 + 0.4 * u[1], 4.0 + 7.0 * u[2]], axis=-1)  # (m, k, 3)
        policy[:, 0] = best_policy
        flip_p = 0.3 * u[3]
        flip_p[:, 0] = 0.0
        flips = table[(u[4] * _ROWS).astype(np.int64)] < flip_p[:, :, None, None]  # (m, k, r, 2)
        for name in STATE:
            setattr(shadow, name, np.repeat(getattr(real, name), k, axis=0))
        shadow._fresh = False
        pol = policy.reshape(m * k, 3)
        flips = flips.reshape(m * k, r, 2)
        first = np.zeros((m * k, r, 2), dtype=np.int8)
        cost = np.zeros(m * k)
        obs = shadow.observe()
        for s in range(h):
            act = _policy_actions(obs, pol)
            if s < r:
                act ^= flips[:, s]
                first[:, s] = act
            hits0, pipes0 = shadow.hits.copy(), shadow.pipes.copy()
            shadow.step(act, shadow.t < fb.EPISODE_STEPS)
            obs = shadow.observe()
            cost += discount[s] * (100.0 * (shadow.hits - hits0) - (shadow.pipes - pipes0))
        cost += discount[-1] * _next_gap_offset(shadow)
        choice = np.argmin(cost.reshape(m, k), axis=1)
        best_policy = policy[rows, choice]
        chosen = first.reshape(m, k, r, 2)[rows, choice]
        for s in range(min(r, fb.EPISODE_STEPS - t0)):
            real.step(chosen[:, s], all_real)
            taken[:, t0 + s] = chosen[:, s]
    return {**{c: getattr(real, c).copy() for c in COLUMNS}, "actions": taken}


def _policy_actions(obs: np.ndarray, policy: np.ndarray) -> np.ndarray:
    """A candidate's closed-loop rule: flap when below the gap centre + offset and falling faster than a
    threshold; forward when slower than a target speed (policy columns: offset, vy threshold, speed)."""
    y, vy, vx, top, bottom = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 4], obs[:, 5]
    centre = top + (1 - top - bottom) / 2
    flap = (y > centre + policy[:, 0]) & (vy > policy[:, 1])
    return np.stack([flap, vx * 9 + 3 < policy[:, 2]], axis=1).astype(np.int8)


def heuristic_actions(obs: np.ndarray) -> np.ndarray:
    """The floor: flap when below the next gap's centre and falling; forward when slower than 8 px/step."""
    y, vy, vx, top, bottom = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 4], obs[:, 5]
    centre = top + (1 - top - bottom) / 2
    return np.stack([(y > centre + 0.02) & (vy > 0.45), vx * 9 + 3 < 8], axis=1).astype(np.int8)


def heuristic_episodes(
    params: Mapping[str, np.ndarray], seeds: np.ndarray, rules: str = "authors"
) -> dict[str, np.ndarray]:
    """Play every episode of the game ``rules`` with :func:`heuristic_actions` (batched); per-episode hits,
    pipes, parts."""
    seeds = np.asarray(seeds, dtype=np.int64)
    sim = _start(params, seeds, rules)
    move = np.ones(len(seeds), dtype=bool)
    obs = sim.observe()
    for _ in range(fb.EPISODE_STEPS):
        sim.step(heuristic_actions(obs), move)
        obs = sim.observe()
    return {c: getattr(sim, c).copy() for c in COLUMNS}


def _columns(names, params: np.ndarray) -> dict[str, np.ndarray]:
    return {n: np.asarray(params[:, j], dtype=np.float64) for j, n in enumerate(names)}


def planner_reference(
    names,
    params: np.ndarray,
    seeds: np.ndarray,
    options=None,
    budget: Budget = Budget(),
    workers: int | None = None,
    chunk: int = 512,
    rules: str = "authors",
) -> dict[str, np.ndarray]:
    """The study's reference hook (``references: {planner: ...}`` in conf/domain/fb.yaml): the planner on
    episodes given as a parameter matrix (names order) and seeds, chunks spread over ``workers`` processes
    (default one per core; results do not depend on the split); ``rules`` is the env's (the domain's
    ``env_kwargs``)."""
    import os

    from envs.procs import pool

    cols = _columns(names, params)
    seeds = np.asarray(seeds, dtype=np.int64)
    starts = list(range(0, len(seeds), chunk))
    workers = min(workers or os.cpu_count() or 1, len(starts))
    if workers <= 1:
        return plan_episodes(cols, seeds, budget, chunk=chunk, rules=rules)
    parts = [
        ({k: v[s : s + chunk] for k, v in cols.items()}, seeds[s : s + chunk], budget, 0, chunk, None, False, rules)
        for s in starts
    ]
    with pool(workers) as workers_pool:
        done = list(workers_pool.map(_plan_part, parts))
    return {c: np.concatenate([d[c] for d in done]) for c in COLUMNS}


def _plan_part(args) -> dict[str, np.ndarray]:
    return plan_episodes(*args)


def heuristic_reference(
    names, params: np.ndarray, seeds: np.ndarray, options=None, rules: str = "authors"
) -> dict[str, np.ndarray]:
    """The study's floor hook: :func:`heuristic_episodes` on a parameter matrix and seeds, in the game ``rules``."""
    return heuristic_episodes(_columns(names, params), seeds, rules)
