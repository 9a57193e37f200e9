"""A physics-aware planner for the driving domain: an estimate of what a controller can reach in each world.

It knows the episode's physics (alpha, beta) and track and plans in copies of the
batched env's own state (:class:`~envs.driving.env.DrivingVectorEnv` keeps each car in
numpy arrays, so a copy is exact). Every ``replan`` steps each live episode branches
into ``candidates`` copies; each copy drives a closed-loop rule for ``horizon`` steps
and the copy with the lowest cost gives the rule the car follows until the next plan
(receding-horizon shooting). The rules are the fixed rangefinder controller
(:func:`envs.driving.reference.reference_action`) with its five numbers changed
(steering gains on the +-35 and +-70 degree rays, throttle when the road ahead is clear,
the clear distance, throttle otherwise): candidate 0 keeps the current rule, candidate 1
is the fixed controller's own, the others perturb the current one with draws seeded by
the episode's seed, track and the plan's index (so a result depends on nothing but its
episode and the budget).

A candidate's cost over its horizon is the episode's own path cost accrued (f0: centre
offset, the off-lane and slow penalties, steering changes) minus 10 per metre of progress
along the centre line towards the target (f1 is 10 per metre of distance left): the
planner minimizes f0 + f1 of the episode, so its path cost is the price of reaching the
target. It knows the physics and looks ahead; its score estimates what a controller can
reach (an upper-bound estimate, not a proof of optimality); ``tools/planner_budget.py
--domain drive`` shows what a larger budget still buys.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from gymnasium.vector import AutoresetMode

from envs.driving.env import EPISODE_STEPS, PARTS, DrivingVectorEnv
from envs.planning import PlanBudget

# the fixed controller as numbers: gain on (r+35 - r-35), gain on (r+70 - r-70), throttle output when the
# road ahead is clear, the clear distance [m], throttle output otherwise
GAINS = np.array([0.04, 0.02, 0.5, 20.0, -1.0])
STATE = ("x", "y", "heading", "speed", "prev_steer", "track", "t", "reached", "sliding", "rays", "_done")
KEYS = ("f0", "f1", *PARTS, "reached")
PER_METRE = 10.0  # f1's price of a metre left to the target
VERSION = 2  # part of the study's cache key (cskill/study/references.py): bump when results change


@dataclass(frozen=True)
class Budget(PlanBudget):
    """Copies per plan, steps each copy looks ahead, steps between plans."""

    candidates: int = 32
    horizon: int = 150  # 5 s: with no brake, slowing from 15 to 7 m/s for track B's hairpin takes about that long
    replan: int = 15


def rule_actions(obs: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The rangefinder rule with numbers ``g`` (N, 5) on rays (N, 5) -> tanh-style actions (N, 2), float32.

    With ``g = GAINS`` it is ``envs.driving.reference.reference_action`` (tested)."""
    g = np.asarray(g, dtype=obs.dtype)  # the fixed controller's arithmetic is in the rays' dtype
    steer = np.clip(g[:, 0] * (obs[:, 1] - obs[:, 3]) + g[:, 1] * (obs[:, 0] - obs[:, 4]), -1.0, 1.0)
    throttle = np.where(obs[:, 2] >= g[:, 3], g[:, 2], g[:, 4])
    return np.stack([steer, throttle], -1).astype(np.float32)


def _candidates(current: np.ndarray, keys: np.ndarray, plan: int, n: int) -> np.ndarray:
    """The ``n`` rules each episode tries at one plan (E, n, 5): current, the fixed controller's, perturbed."""
    out = np.empty((len(current), n, len(GAINS)))
    for e, (rule, key) in enumerate(zip(current, keys)):
        z = np.random.default_rng([int(key) & 0x7FFFFFFF, plan, 0xD21E]).normal(size=(n, len(GAINS)))
        c = np.empty((n, len(GAINS)))
        c[:, :2] = rule[:2] * np.exp(0.3 * z[:, :2])  # the steering gains, multiplicative
        c[:, 3] = np.clip(rule[3] * np.exp(0.3 * z[:, 3]), 2.0, 25.0)  # the clear distance within the rays' range
        c[:, (2, 4)] = np.clip(rule[[2, 4]] + 0.3 * z[:, (2, 4)], -1.0, 1.0)  # the two throttle outputs
        c[0] = rule
        if n > 1:
            c[1] = GAINS
        out[e] = c
    return out


@numba.njit(cache=True)
def progress(x, y, track, pieces, counts, cum, out):
    """Arc length [m] of the centre-line point nearest each car (the nearest piece, ends clamped); out: (N,)."""
    for i in range(x.shape[0]):
        tr = track[i]
        best, at = np.inf, 0.0
        for p in range(counts[tr]):
            x0, y0, h0, length, k = (
                pieces[tr, p, 0],
                pieces[tr, p, 1],
                pieces[tr, p, 2],
                pieces[tr, p, 3],
                pieces[tr, p, 4],
            )
            if length <= 0.0:
                continue
            if k == 0.0:
                dx, dy = math.cos(h0), math.sin(h0)
                s = min(max((x[i] - x0) * dx + (y[i] - y0) * dy, 0.0), length)
                d = math.hypot(x[i] - x0 - s * dx, y[i] - y0 - s * dy)
            else:
                cx, cy = x0 - math.sin(h0) / k, y0 + math.cos(h0) / k
                r, sign = 1.0 / abs(k), 1.0 if k > 0 else -1.0
                phase0 = math.atan2(y0 - cy, x0 - cx)
                rel = ((math.atan2(y[i] - cy, x[i] - cx) - phase0) * sign) % (2.0 * math.pi)
                if rel <= abs(k) * length + 1e-12:
                    s = rel * r
                    d = abs(math.hypot(x[i] - cx, y[i] - cy) - r)
                else:
                    ex = x0 + (math.sin(h0 + k * length) - math.sin(h0)) / k
                    ey = y0 + (math.cos(h0) - math.cos(h0 + k * length)) / k
                    d0, d1 = math.hypot(x[i] - x0, y[i] - y0), math.hypot(x[i] - ex, y[i] - ey)
                    s, d = (0.0, d0) if d0 <= d1 else (length, d1)
            if d < best:
                best, at = d, cum[tr, p] + s
        out[i] = at
    return out


class _Geometry:
    """The packed tracks, each piece's start along its track, and each track's target as an arc length."""

    def __init__(self, env: DrivingVectorEnv):
        self.pieces, self.counts = env.pieces, env.counts
        self.cum = np.zeros(self.pieces.shape[:2])
        for tr in range(len(self.counts)):
            self.cum[tr, 1:] = np.cumsum(self.pieces[tr, :, 3])[:-1]
        tgt = env._target
        self.target = self.along(tgt[:, 0], tgt[:, 1], np.arange(len(tgt)))

    def along(self, x, y, track) -> np.ndarray:
        out = np.empty(len(x))
        return progress(
            np.ascontiguousarray(x, dtype=np.float64),
            np.ascontiguousarray(y, dtype=np.float64),
            np.ascontiguousarray(track, dtype=np.int64),
            self.pieces,
            self.counts,
            self.cum,
            out,
        )

    def left(self, env: DrivingVectorEnv) -> np.ndarray:
        """Metres along the centre line from each car to its target (0 once reached)."""
        s = self.along(env.x, env.y, env.track)
        return np.where(env.reached, 0.0, np.maximum(self.target[env.track] - s, 0.0))


def _copy_state(src: DrivingVectorEnv, dst: DrivingVectorEnv, k: int) -> None:
    """dst's car e * k + c becomes an exact copy of src's car e (every array of the batched env's state)."""
    for name in STATE:
        setattr(dst, name, np.repeat(getattr(src, name), k, axis=0))
    for store in ("sums", "params"):
        setattr(dst, store, {key: np.repeat(v, k) for key, v in getattr(src, store).items()})


def plan_episodes(
    params: dict[str, np.ndarray],
    tracks: Sequence[str],
    seeds: np.ndarray,
    budget: Budget = Budget(),
    actions: bool = False,
) -> dict[str, np.ndarray]:
    """Drive every episode (``params[name][i]``, ``tracks[i]``, ``seeds[i]``) with the planner, all at once;
    per-episode f0, f1, the parts of f0 and whether the target was reached (with ``actions`` the (N, 600, 2)
    actions it took, zeros after an episode's end)."""
    seeds = np.asarray(seeds, dtype=np.int64)
    n, k = len(seeds), budget.candidates
    real = DrivingVectorEnv(n, autoreset_mode=AutoresetMode.DISABLED)
    shadow = DrivingVectorEnv(n * k, autoreset_mode=AutoresetMode.DISABLED)
    obs, info = real.reset(options={"track": list(tracks), "params": params})
    shadow.reset(
        options={"track": list(np.repeat(list(tracks), k)), "params": {p: np.repeat(v, k) for p, v in params.items()}}
    )
    geo = _Geometry(real)
    keys = seeds * 7919 + real.track  # an episode's own draws: its seed and track
    rule = np.tile(GAINS, (n, 1))
    rows = np.arange(n)
    taken = np.zeros((n, EPISODE_STEPS, 2), dtype=np.float32)
    for t0 in range(0, EPISODE_STEPS, budget.replan):
        if real._done.all():
            break
        cands = _candidates(rule, keys, t0 // budget.replan, k)
        _copy_state(real, shadow, k)
        flat = cands.reshape(n * k, -1)
        f0_start, left_start = shadow._f0(), geo.left(shadow)
        sobs = shadow.rays.astype(np.float32)
        for _ in range(budget.horizon):
            if shadow._done.all():
                break
            sobs, *_ = shadow.step(rule_actions(sobs, flat))
        cost = (shadow._f0() - f0_start) - PER_METRE * (left_start - geo.left(shadow))
        rule = cands[rows, np.argmin(cost.reshape(n, k), axis=1)]
        for t in range(t0, min(t0 + budget.replan, EPISODE_STEPS)):
            if real._done.all():
                break
            act = rule_actions(obs, rule)
            taken[~real._done, t] = act[~real._done]
            obs, _, _, _, info = real.step(act)
    out = {key: np.asarray(info[key], dtype=np.float64) for key in KEYS}
    return {**out, "actions": taken} if actions else out


def planner_reference(
    names,
    params: np.ndarray,
    seeds: np.ndarray,
    options=None,
    budget: Budget = Budget(),
    workers: int | None = None,
    chunk: int = 128,
) -> dict[str, np.ndarray]:
    """The study's reference hook (``references: {planner: ...}`` in conf/domain/drive.yaml): the planner on
    episodes given as a parameter matrix (names order), seeds and reset options (``track``), chunks over
    ``workers`` processes (default one per core; an episode's result does not depend on the split)."""
    from envs.chunks import in_chunks

    cols = {nm: np.asarray(params[:, j], dtype=np.float64) for j, nm in enumerate(names)}
    tracks = np.broadcast_to(np.asarray((options or {}).get("track", "A")).astype(str), np.shape(seeds))
    return in_chunks(_play, {**cols, "track": tracks}, seeds, (budget,), chunk, workers, KEYS)


def _play(columns: dict[str, np.ndarray], seeds: np.ndarray, budget: Budget) -> dict[str, np.ndarray]:
    """One chunk: the parameters and the track of each episode from its columns."""
    tracks = columns.pop("track")
    return plan_episodes(columns, list(tracks), seeds, budget)
