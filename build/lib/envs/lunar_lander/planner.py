"""A physics-aware planner for LunarLander: an estimate of what a controller can reach in each world.

It knows the episode's physics (main, side, mass) and seed and plans in copies of the
episode's own batched Box2D worlds. pybox2d cannot copy a world mid-episode, so a copy
is made by replay: a fresh lander with the episode's seed and parameters, stepped
through every action taken so far (the simulation is deterministic, so the copy is
exact: tested). Every ``replan`` steps each live episode branches into ``candidates``
copies; each plays a closed-loop rule for ``horizon`` steps and the copy with the
largest reward over the horizon gives the rule the lander follows until the next plan.
The rules are Gymnasium's heuristic with its seven gains changed: candidate 0 keeps the
current rule, candidate 1 is Gymnasium's own, the others multiply the current gains by
``exp(0.3 z)`` with z drawn from the episode's seed and the plan's index (so a result
depends on nothing but its episode and the budget). Replay makes a plan at step t cost
``candidates x (t + horizon)`` steps: the study plays it on a sub-grid
(``reference_grid_steps`` in conf/domain/ll.yaml). An upper-bound estimate, not a proof
of optimality.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium.vector import AutoresetMode

from envs.lunar_lander.vector import LunarLanderVectorEnv
from envs.planning import PlanBudget

# Gymnasium's heuristic as gains: angle target from x and vx, hover target from |x|, angle P and D, hover P and D
GAINS = np.array([0.5, 1.0, 0.55, 0.5, 1.0, 0.5, 0.5], dtype=np.float32)
_SPREAD = 0.3


@dataclass(frozen=True)
class Budget(PlanBudget):
    """Copies per plan, steps each copy looks ahead, steps between plans."""

    candidates: int = 32
    horizon: int = 200
    replan: int = 20


def rule_actions(s: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Gymnasium's heuristic with gains ``g`` (N, 7) on observations (N, 8) -> Discrete(4) actions (N,).

    With ``g = GAINS`` it is ``envs.lunar_lander.reference.heuristic_actions`` (tested)."""
    angle_targ = np.clip(s[:, 0] * g[:, 0] + s[:, 2] * g[:, 1], -0.4, 0.4)
    hover_targ = g[:, 2] * np.abs(s[:, 0])
    angle_todo = (angle_targ - s[:, 4]) * g[:, 3] - (s[:, 5]) * g[:, 4]
    hover_todo = (hover_targ - s[:, 1]) * g[:, 5] - (s[:, 3]) * g[:, 6]
    contact = (s[:, 6] != 0) | (s[:, 7] != 0)
    angle_todo = np.where(contact, 0, angle_todo)
    hover_todo = np.where(contact, -(s[:, 3]) * g[:, 6], hover_todo)
    a = np.zeros(len(s), dtype=np.int64)
    a = np.where(angle_todo > +0.05, 1, a)
    a = np.where(angle_todo < -0.05, 3, a)
    return np.where((hover_todo > np.abs(angle_todo)) & (hover_todo > 0.05), 2, a)


def _candidates(current: np.ndarray, seed: int, plan: int, n: int) -> np.ndarray:
    """The ``n`` rules one episode tries at one plan (n, 7): current, Gymnasium's, perturbed currents."""
    z = np.random.default_rng([int(seed) & 0x7FFFFFFF, plan, 0x11A7]).normal(size=(n, len(GAINS)))
    out = (current[None] * np.exp(_SPREAD * z)).astype(np.float32)
    out[0] = current
    if n > 1:
        out[1] = GAINS
    return out


def _landers(params: dict[str, np.ndarray], seeds: np.ndarray, idx: np.ndarray, copies: int):
    """Fresh landers: episode ``idx[k]`` ``copies`` times each, reset with its seed and parameters."""
    rows = np.repeat(idx, copies)
    env = LunarLanderVectorEnv(len(rows), autoreset_mode=AutoresetMode.DISABLED)
    obs, _ = env.reset(seed=[int(s) for s in seeds[rows]], options={"params": {k: v[rows] for k, v in params.items()}})
    return env, obs


def plan_episodes(params: dict[str, np.ndarray], seeds: np.ndarray, budget: Budget = Budget()) -> dict:
    """Play every episode (one lander each, all at once) with the planner; per-episode return and length."""
    seeds = np.asarray(seeds, dtype=np.int64)
    n = len(seeds)
    real, obs = _landers(params, seeds, np.arange(n), 1)
    executed = np.zeros((n, real.max_steps), dtype=np.int64)
    rule = np.tile(GAINS, (n, 1))
    ret, length = np.zeros(n), np.zeros(n, dtype=np.int64)
    live = np.ones(n, dtype=bool)
    t = 0
    try:
        while live.any():
            if t % budget.replan == 0:
                rule[live] = _plan(params, seeds, np.flatnonzero(live), executed, t, rule, budget)
            action = rule_actions(obs, rule)
            obs, reward, term, trunc, _ = real.step(action)
            executed[:, t] = action
            ret += np.where(live, reward, 0.0)
            length += live
            live &= ~(term | trunc)
            t += 1
    finally:
        real.close()
    return {"return": ret, "length": length.astype(np.float64)}


def _plan(params, seeds, idx: np.ndarray, executed: np.ndarray, t: int, rule: np.ndarray, budget: Budget):
    """The best candidate rule of each episode ``idx`` at step ``t`` (replayed copies look ``horizon`` ahead)."""
    C = budget.candidates
    gains = np.concatenate([_candidates(rule[i], seeds[i], t // budget.replan, C) for i in idx])
    sim, obs = _landers(params, seeds, idx, C)
    try:
        for s in range(t):  # replay: the copies reach the real landers' state exactly
            obs, *_ = sim.step(np.repeat(executed[idx, s], C))
        score = np.zeros(len(gains))
        alive = np.ones(len(gains), dtype=bool)
        for _ in range(budget.horizon):
            obs, reward, term, trunc, _ = sim.step(rule_actions(obs, gains))
            score += np.where(alive, reward, 0.0)
            alive &= ~(term | trunc)
            if not alive.any():
                break
    finally:
        sim.close()
    best = score.reshape(len(idx), C).argmax(1)
    return gains.reshape(len(idx), C, -1)[np.arange(len(idx)), best]


def planner_reference(
    names,
    params: np.ndarray,
    seeds: np.ndarray,
    options=None,
    budget: Budget = Budget(),
    workers: int | None = None,
    chunk: int = 32,
) -> dict[str, np.ndarray]:
    """The study's reference hook (``references: {planner: ...}`` in conf/domain/ll.yaml): the planner on
    episodes given as a parameter matrix (names order) and seeds, chunks over ``workers`` processes (default
    one per core; an episode's result does not depend on the split)."""
    from envs.lunar_lander.reference import in_chunks

    return in_chunks(plan_episodes, names, params, seeds, (budget,), chunk, workers)
