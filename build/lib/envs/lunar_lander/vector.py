"""The batched LunarLander: N landers, each exactly a :class:`~envs.lunar_lander.env.LunarLanderEnv`.

Each lander steps in its own Box2D world reset by Gymnasium's code, so every lander
is exactly the single env. pybox2d has no batch interface: the impulses,
``world.Step`` and the state reads loop over landers; the engine arithmetic, the
dispersion draws (taken ahead in blocks), state, reward and termination are
vectorized. ``world.Step`` with Gymnasium's 180 velocity and 60 position iterations
is most of the cost (``make bench`` prints its share).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.envs.box2d import lunar_lander as gll
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs import actions as check_actions
from envs.lunar_lander.env import MAIN_SCALE, MAX_STEPS, PARAMETERS, SIDE_SCALE, WORLD_H, WORLD_W, LunarLanderEnv
from envs.parameters import check_num_envs, vector_autoreset_mode, vector_reset_args


def outputs(raw: np.ndarray, m_power: np.ndarray, s_power: np.ndarray, prev_shaping: np.ndarray, helipad_y: np.ndarray):
    """Gymnasium's state, reward and termination for N landers at once (the batched form).

    ``raw`` rows: pos.x, pos.y, vel.x, vel.y, angle, angular velocity, leg contacts (2),
    game over, awake (see ``LunarLanderVectorEnv._advance``). ``prev_shaping`` NaN means
    "first step" (no shaping reward), as Gymnasium's None. Every operation is the one
    Gymnasium's scalar code does, in the same order, so the results are the same doubles
    (:meth:`LunarLanderEnv._outputs` is the scalar twin; the equality is tested).
    """
    game_over, awake = raw[:, 8] > 0, raw[:, 9] > 0
    state = np.empty((len(raw), 8))
    state[:, 0] = (raw[:, 0] - WORLD_W / 2) / (WORLD_W / 2)
    state[:, 1] = (raw[:, 1] - (helipad_y + gll.LEG_DOWN / gll.SCALE)) / (WORLD_H / 2)
    state[:, 2] = raw[:, 2] * (WORLD_W / 2) / gll.FPS
    state[:, 3] = raw[:, 3] * (WORLD_H / 2) / gll.FPS
    state[:, 4] = raw[:, 4]
    state[:, 5] = 20.0 * raw[:, 5] / gll.FPS
    state[:, 6:8] = raw[:, 6:8]
    shaping = (
        -100 * np.sqrt(state[:, 0] * state[:, 0] + state[:, 1] * state[:, 1])
        - 100 * np.sqrt(state[:, 2] * state[:, 2] + state[:, 3] * state[:, 3])
        - 100 * np.abs(state[:, 4])
        + 10 * state[:, 6]
        + 10 * state[:, 7]
    )
    reward = np.where(np.isnan(prev_shaping), 0.0, shaping - prev_shaping)
    reward = reward - m_power * 0.30 - s_power * 0.03
    crashed = game_over | (np.abs(state[:, 0]) >= 1.0)
    reward = np.where(crashed, -100.0, reward)
    reward = np.where(~awake, 100.0, reward)
    return state.astype(np.float32), reward, crashed | ~awake, shaping


def _throttles(actions: np.ndarray, continuous: bool):
    """(main power, side power, side direction) per lander, read as Gymnasium reads one action."""
    if not continuous:
        a = actions
        return (a == 2).astype(np.float64), ((a == 1) | (a == 3)).astype(np.float64), (a - 2).astype(np.float64)
    a = np.clip(actions, -1, +1).astype(np.float64)
    m_power = np.where(a[:, 0] > 0.0, (np.clip(a[:, 0], 0.0, 1.0) + 1.0) * 0.5, 0.0)
    s_abs = np.abs(a[:, 1])
    s_power = np.where(s_abs > 0.5, np.clip(s_abs, 0.5, 1.0), 0.0)
    return m_power, s_power, np.sign(a[:, 1])


class LunarLanderVectorEnv(VectorEnv):
    """N landers (the id's ``vector_entry_point``), each exactly a :class:`LunarLanderEnv`.

    ``reset`` takes ``seed`` (int: ``seed + i``, or a list), ``options["params"]``
    (scalars or N values per name) and ``options["reset_mask"]``. ``autoreset_mode``:
    NEXT_STEP (default, as a ``SyncVectorEnv`` of single envs) or DISABLED.
    Episodes are truncated at ``max_episode_steps`` (1000, Gymnasium's limit).

    Each lander keeps its own Box2D world, reset by Gymnasium's own code. Per step,
    everything but Box2D is vectorized: the engine impulses of all landers are computed
    at once from the state read after the previous step, and each lander's two
    dispersion draws come from a block of ``draw_block`` steps drawn ahead from its own
    generator; before the generator is used again (the next reset), it is rewound to
    exactly where the single env's would be. What is left per lander is a loop over
    Box2D calls: the impulses, ``world.Step`` and the state reads.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    parameter_specs = PARAMETERS

    def __init__(
        self,
        num_envs: int = 1,
        continuous: bool = False,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        draw_block: int = 128,
        **kwargs: Any,
    ):
        if render_mode is not None:
            raise ValueError("the batched LunarLander does not render; use gymnasium.make for a rendered env")
        self.metadata = {**self.metadata, "autoreset_mode": vector_autoreset_mode(autoreset_mode)}
        if draw_block < 1:
            raise ValueError(f"draw_block must be >= 1, got {draw_block}")
        self.num_envs = num_envs = check_num_envs(num_envs)
        self.continuous = continuous
        self.draw_block = draw_block  # steps of dispersion draws taken ahead per lander
        self.landers = [LunarLanderEnv(continuous=continuous, **kwargs) for _ in range(num_envs)]
        self.max_steps = max_episode_steps or MAX_STEPS
        first = self.landers[0]
        self.single_observation_space, self.single_action_space = first.observation_space, first.action_space
        self.observation_space = batch_space(first.observation_space, num_envs)
        self.action_space = batch_space(first.action_space, num_envs)
        self.render_mode = None
        n = num_envs
        self._obs = np.zeros((n, 8), dtype=np.float32)
        self._t = np.zeros(n, dtype=np.int64)
        self._done = np.ones(n, dtype=bool)
        self._started = False
        self._prev = np.full(n, np.nan)
        self._helipad = np.zeros(n)
        self._pose = np.zeros((n, 3))  # x, y, angle after the last world step: the next step's engine inputs
        self._params = {k: np.full(n, p.nominal) for k, p in PARAMETERS.items()}
        self._draws = np.zeros((n, self.draw_block, 2))
        self._cursor = np.zeros(n, dtype=np.int64)
        self._rewind: list[dict | None] = [None] * n  # generator state at the start of the current block
        self._box2d: list[tuple] = [()] * n  # (world, hull, leg, leg, env) of each lander's current episode

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        mask, seeds, params = vector_reset_args(PARAMETERS, self.num_envs, seed, options)
        for i in np.flatnonzero(mask):  # episode starts only
            self._reset_one(i, seeds[i], {k: float(v[i]) for k, v in params.items()})
        self._started = True
        return self._obs.copy(), self._info()

    def _reset_one(self, i: int, seed: int | None, params: dict[str, float]) -> None:
        lander = self.landers[i]
        if seed is None:
            self._sync_generator(i)
        self._obs[i] = lander.reset(seed=seed, options={"params": params})[0]
        self._prev[i] = lander.prev_shaping
        self._helipad[i] = lander.helipad_y
        for k, v in lander.params.items():
            self._params[k][i] = v
        hull = lander.lander
        p = hull.position
        self._pose[i] = p.x, p.y, hull.angle
        self._box2d[i] = (lander.world, hull, lander.legs[0], lander.legs[1], lander)
        self._draw_block(i)
        self._t[i] = 0
        self._done[i] = False

    def _draw_block(self, i: int) -> None:
        rng = self.landers[i].np_random
        self._rewind[i] = rng.bit_generator.state
        self._draws[i] = rng.uniform(-1.0, +1.0, size=(self.draw_block, 2))  # = step-by-step pairs of draws
        self._cursor[i] = 0

    def _sync_generator(self, i: int) -> None:
        """Leave lander i's generator where the single env's would be: the used draws only."""
        if self._rewind[i] is not None:
            rng = self.landers[i].np_random
            rng.bit_generator.state = self._rewind[i]
            rng.uniform(-1.0, +1.0, size=(int(self._cursor[i]), 2))
            self._rewind[i] = None

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self.continuous:
            actions = check_actions.box(actions, (self.num_envs, 2))
        else:
            actions = check_actions.discrete(actions, (self.num_envs,), 4)
        auto = self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        restart = self._done & auto
        for i in np.flatnonzero(restart):
            self._reset_one(i, None, {})
        idx = np.flatnonzero(~self._done & ~restart)
        m_power, s_power, direction = _throttles(actions[idx], self.continuous)
        self._engines(idx, m_power, s_power, direction)
        raw = self._advance(idx)
        state, reward, terminated, shaping = outputs(raw, m_power, s_power, self._prev[idx], self._helipad[idx])
        self._pose[idx] = raw[:, (0, 1, 4)]
        rewards = np.zeros(self.num_envs)
        term, trunc = np.zeros(self.num_envs, dtype=bool), np.zeros(self.num_envs, dtype=bool)
        self._obs[idx], rewards[idx], term[idx], self._prev[idx] = state, reward, terminated, shaping
        self._t[idx] += 1
        trunc[idx] = ~term[idx] & (self._t[idx] >= self.max_steps)
        self._done |= term | trunc
        return self._obs.copy(), rewards, term, trunc, self._info()

    def _engines(self, idx: np.ndarray, m_power: np.ndarray, s_power: np.ndarray, direction: np.ndarray) -> None:
        """Gymnasium's engine impulses for the landers ``idx``, computed at once, applied per lander."""
        x, y, angle = self._pose[idx].T
        tip0 = np.fromiter(map(math.sin, angle.tolist()), float, len(idx))  # math's, as Gymnasium's
        tip1 = np.fromiter(map(math.cos, angle.tolist()), float, len(idx))
        side0, side1 = -tip1, tip0
        u = self._draws[idx, self._cursor[idx]]
        self._cursor[idx] += 1
        for i in idx[self._cursor[idx] == self.draw_block]:
            self._draw_block(i)
        d0, d1 = u[:, 0] / gll.SCALE, u[:, 1] / gll.SCALE
        main, side = MAIN_SCALE * self._params["main"][idx], SIDE_SCALE * self._params["side"][idx]
        on = np.flatnonzero(m_power > 0.0)
        if len(on):
            t0, t1, s0, s1, e0, e1 = tip0[on], tip1[on], side0[on], side1[on], d0[on], d1[on]
            ox = t0 * (gll.MAIN_ENGINE_Y_LOCATION / gll.SCALE + 2 * e0) + s0 * e1
            oy = -t1 * (gll.MAIN_ENGINE_Y_LOCATION / gll.SCALE + 2 * e0) - s1 * e1
            power, mp = main[on], m_power[on]
            self._impulses(idx[on], -ox * power * mp, -oy * power * mp, x[on] + ox, y[on] + oy)
        on = np.flatnonzero(s_power > 0.0)
        if len(on):
            t0, t1, s0, s1, e0, e1, dr = tip0[on], tip1[on], side0[on], side1[on], d0[on], d1[on], direction[on]
            ox = t0 * e0 + s0 * (3 * e1 + dr * gll.SIDE_ENGINE_AWAY / gll.SCALE)
            oy = -t1 * e0 - s1 * (3 * e1 + dr * gll.SIDE_ENGINE_AWAY / gll.SCALE)
            power, sp = side[on], s_power[on]
            px = x[on] + ox - t0 * 17 / gll.SCALE
            py = y[on] + oy + t1 * gll.SIDE_ENGINE_HEIGHT / gll.SCALE
            self._impulses(idx[on], -ox * power * sp, -oy * power * sp, px, py)

    def _impulses(self, landers: np.ndarray, ix, iy, px, py) -> None:
        """Apply impulse (ix, iy) at world point (px, py) to each lander's hull, waking it (as Gymnasium)."""
        bodies = self._box2d
        for j, (a, b, c, d) in zip(landers.tolist(), np.stack([ix, iy, px, py], 1).tolist()):
            bodies[j][1].ApplyLinearImpulse((a, b), (c, d), True)

    def _advance(self, idx: np.ndarray) -> np.ndarray:
        """One world step per lander and the raw state (the rows :func:`outputs` reads)."""
        dt, rows = 1.0 / gll.FPS, []
        append = rows.append
        for world, hull, leg0, leg1, env in map(self._box2d.__getitem__, idx.tolist()):
            world.Step(dt, 6 * 30, 2 * 30)
            p, v = hull.position, hull.linearVelocity
            append(
                (
                    p.x,
                    p.y,
                    v.x,
                    v.y,
                    hull.angle,
                    hull.angularVelocity,
                    leg0.ground_contact,
                    leg1.ground_contact,
                    env.game_over,
                    hull.awake,
                )
            )
        return np.array(rows, dtype=np.float64).reshape(len(idx), 10)

    def _info(self) -> dict[str, Any]:
        return {"params": {k: v.copy() for k, v in self._params.items()}}

    def close(self, **kwargs):
        for lander in self.landers:
            lander.close()
