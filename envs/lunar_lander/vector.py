"""The batched LunarLander: N landers, each exactly a :class:`~envs.lunar_lander.env.LunarLanderEnv`.

Each lander steps in its own Box2D world, built per episode as Gymnasium's reset builds
it, so every lander is exactly the single env. pybox2d has no batch interface, so ``world.Step``
loops over landers. The engine impulses and the hulls' state reads are compiled passes over all
landers through the hulls' memory (:mod:`~envs.lunar_lander.body_memory`, checked against pybox2d
once per process; pybox2d's SWIG calls where it does not know the build). The engine arithmetic,
state, reward, termination and the bookkeeping are two more compiled passes (numba), and the
dispersion draws are taken ahead in blocks. Gymnasium's contact listener mirrors the flags it sets into
one array, read for all landers at once. ``world.Step`` with Gymnasium's 180 velocity and
60 position iterations is most of the cost (``make bench`` prints its share)."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import Any

import Box2D
import numba
import numpy as np
from gymnasium.envs.box2d import lunar_lander as gll
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs import actions as check_actions
from envs.lunar_lander import body_memory
from envs.lunar_lander.env import MAIN_SCALE, MAX_STEPS, PARAMETERS, SIDE_SCALE, WORLD_H, WORLD_W, LunarLanderEnv
from envs.parameters import check_num_envs, vector_autoreset_mode, vector_reset_args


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


_B = Box2D._Box2D  # pybox2d's SWIG functions, called without their Python property layer (the same calls)
_APPLY_IMPULSE = _B.b2Body_ApplyLinearImpulse
_READS = (
    _B.b2Body___GetPosition,
    _B.b2Body___GetLinearVelocity,
    _B.b2Body___GetAngle,
    _B.b2Body___GetAngularVelocity,
    _B.b2Body___IsAwake,
    _B.b2Vec2_x_get,
    _B.b2Vec2_y_get,
)
# Gymnasium's constants, with its groupings: a quotient it computes first is precomputed, no other
_MAIN_Y, _LEG_DOWN = gll.MAIN_ENGINE_Y_LOCATION / gll.SCALE, gll.LEG_DOWN / gll.SCALE
_SIDE_AWAY, _SIDE_H, _SCALE, _FPS = gll.SIDE_ENGINE_AWAY, gll.SIDE_ENGINE_HEIGHT, gll.SCALE, gll.FPS
_HALF_W, _HALF_H = WORLD_W / 2, WORLD_H / 2


@numba.njit(cache=True)
def _impulse_kernel(idx, m_power, s_power, direction, pose, draws, cursor, main, side, out):
    """Gymnasium's engine impulses of the landers ``idx`` (the arithmetic of :meth:`LunarLanderEnv._engines`,
    operation for operation), into ``out[k] = (main ix, iy, px, py, side ix, iy, px, py)``; NaN where an
    engine is off. Takes each lander's next dispersion pair from ``draws`` and advances ``cursor``."""
    for k in range(idx.shape[0]):
        i = idx[k]
        x, y, angle = pose[i, 0], pose[i, 1], pose[i, 2]
        tip0, tip1 = math.sin(angle), math.cos(angle)
        side0, side1 = -tip1, tip0
        c = cursor[i]
        d0, d1 = draws[i, c, 0] / _SCALE, draws[i, c, 1] / _SCALE
        cursor[i] = c + 1
        mp, sp = m_power[k], s_power[k]
        if mp > 0.0:
            ox = tip0 * (_MAIN_Y + 2 * d0) + side0 * d1
            oy = -tip1 * (_MAIN_Y + 2 * d0) - side1 * d1
            power = main[i]
            out[k, 0], out[k, 1], out[k, 2], out[k, 3] = -ox * power * mp, -oy * power * mp, x + ox, y + oy
        else:
            out[k, 0] = np.nan
        if sp > 0.0:
            dr = direction[k]
            ox = tip0 * d0 + side0 * (3 * d1 + dr * _SIDE_AWAY / _SCALE)
            oy = -tip1 * d0 - side1 * (3 * d1 + dr * _SIDE_AWAY / _SCALE)
            power = side[i]
            out[k, 4], out[k, 5] = -ox * power * sp, -oy * power * sp
            out[k, 6], out[k, 7] = x + ox - tip0 * 17 / _SCALE, y + oy + tip1 * _SIDE_H / _SCALE
        else:
            out[k, 4] = np.nan


@numba.njit(cache=True)
def _outputs_kernel(idx, raw, m_power, s_power, helipad, prev, pose, obs, rewards, term, trunc, t, max_steps, done):
    """Gymnasium's state, reward and termination (:meth:`LunarLanderEnv._outputs` is the scalar twin, operation
    for operation, so the results are the same doubles) and the step's bookkeeping, for the landers ``idx``, in
    place. ``raw`` rows: pos.x, pos.y, vel.x, vel.y, angle, angular velocity, leg contacts (2), game over, awake
    (see ``_advance``); ``prev`` NaN means "first step" (no shaping reward), as Gymnasium's None."""
    for k in range(idx.shape[0]):
        i = idx[k]
        s0 = (raw[k, 0] - _HALF_W) / _HALF_W
        s1 = (raw[k, 1] - (helipad[i] + _LEG_DOWN)) / _HALF_H
        s2 = raw[k, 2] * _HALF_W / _FPS
        s3 = raw[k, 3] * _HALF_H / _FPS
        s4 = raw[k, 4]
        s5 = 20.0 * raw[k, 5] / _FPS
        s6, s7 = raw[k, 6], raw[k, 7]
        shaping = (
            -100 * np.sqrt(s0 * s0 + s1 * s1) - 100 * np.sqrt(s2 * s2 + s3 * s3) - 100 * np.abs(s4) + 10 * s6 + 10 * s7
        )
        reward = 0.0 if np.isnan(prev[i]) else shaping - prev[i]
        reward = reward - m_power[k] * 0.30 - s_power[k] * 0.03
        crashed = raw[k, 8] > 0 or np.abs(s0) >= 1.0
        asleep = not raw[k, 9] > 0
        if crashed:
            reward = -100.0
        if asleep:
            reward = 100.0
        obs[i, 0], obs[i, 1], obs[i, 2], obs[i, 3] = s0, s1, s2, s3
        obs[i, 4], obs[i, 5], obs[i, 6], obs[i, 7] = s4, s5, s6, s7
        rewards[i], prev[i] = reward, shaping
        pose[i, 0], pose[i, 1], pose[i, 2] = raw[k, 0], raw[k, 1], raw[k, 4]
        term[i] = crashed or asleep
        t[i] += 1
        trunc[i] = not term[i] and t[i] >= max_steps
        done[i] = done[i] or term[i] or trunc[i]


class _MirroredContacts(gll.ContactDetector):
    """Gymnasium's contact listener, which also copies the flags it sets (each leg's ground contact, game over)
    into its lander's row of the batched env's contact array after every event, so that a step reads them
    for all landers at once. Events are rare (touch-downs); the flags themselves are set as Gymnasium sets them."""

    def __init__(self, env: LunarLanderEnv, row: np.ndarray):
        super().__init__(env)
        self.row = row

    def mirror(self) -> None:
        env = self.env
        self.row[0], self.row[1], self.row[2] = env.legs[0].ground_contact, env.legs[1].ground_contact, env.game_over

    def BeginContact(self, contact):  # noqa: N802 (Box2D's name)
        super().BeginContact(contact)
        self.mirror()  # (events come from world.Step only, after the reset has made the legs)

    def EndContact(self, contact):  # noqa: N802
        super().EndContact(contact)
        self.mirror()


class _Lander(LunarLanderEnv):
    """A :class:`LunarLanderEnv` whose worlds get a :class:`_MirroredContacts` listener writing into ``row``."""

    def __init__(self, row: np.ndarray, **kwargs: Any):
        super().__init__(**kwargs)
        self.contacts_row = row

    def _contact_listener(self):
        return _MirroredContacts(self, self.contacts_row)

    def _reseed(self, seed: int | None) -> None:
        """Gymnasium's seeding, with the lander's own generator set to the state a new one from ``seed`` starts
        in (a few microseconds, against ~50 for a new generator: the same episode seeds recur in a generation)."""
        rng = self._np_random
        if seed is None or rng is None or type(rng.bit_generator) is not np.random.PCG64:
            return super()._reseed(seed)
        rng.bit_generator.state = _initial_state(seed)
        self._np_random_seed = seed


@functools.lru_cache(maxsize=4096)
def _initial_state(seed: int) -> dict:
    """The state of Gymnasium's generator for ``seed`` (``seeding.np_random``), before any draw."""
    return seeding.np_random(seed)[0].bit_generator.state


class LunarLanderVectorEnv(VectorEnv):
    """N landers (the id's ``vector_entry_point``), each exactly a :class:`LunarLanderEnv`.

    ``reset`` takes ``seed`` (int: ``seed + i``, or a list), ``options["params"]``
    (scalars or N values per name) and ``options["reset_mask"]``. ``autoreset_mode``:
    NEXT_STEP (default, as a ``SyncVectorEnv`` of single envs) or DISABLED.
    Episodes are truncated at ``max_episode_steps`` (1000, Gymnasium's limit).

    Each lander keeps its own Box2D world, built per episode as Gymnasium's reset builds it. Per step,
    everything but Box2D is vectorized: the engine impulses of all landers are computed
    at once from the state read after the previous step, and each lander's two
    dispersion draws come from a block of ``draw_block`` steps drawn ahead from its own
    generator; before the generator is used again (the next reset), it is rewound to
    exactly where the single env's would be. What is left per lander is ``world.Step``; the contact
    flags that Gymnasium's contact listener sets during it are mirrored into one array, read for all.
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
        self._contacts = np.zeros((num_envs, 3))  # each lander's leg contacts and game over (_MirroredContacts)
        self.landers = [_Lander(self._contacts[i], continuous=continuous, **kwargs) for i in range(num_envs)]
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
        self._worlds: list = [None] * n  # each lander's current world
        self._hulls: list = [None] * n  # each lander's current hull (the SWIG path pushes and reads it)
        self._address = np.zeros(n, dtype=np.int64)  # each hull's b2Body (body_memory)
        self.body_memory = body_memory.available()  # read and push the hulls in memory, else through SWIG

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
        params = {k: params.get(k, spec.nominal) for k, spec in PARAMETERS.items()}  # checked by reset()
        self._obs[i] = lander._start(seed, params)[0]
        self._prev[i] = lander.prev_shaping
        self._helipad[i] = lander.helipad_y
        for k, v in lander.params.items():
            self._params[k][i] = v
        hull = lander.lander
        p = hull.position
        self._pose[i] = p.x, p.y, hull.angle
        self._worlds[i] = lander.world
        self._hulls[i] = hull
        self._contacts[i] = lander.legs[0].ground_contact, lander.legs[1].ground_contact, lander.game_over
        self._address[i] = body_memory.address(hull)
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
        raw = self._advance(idx, self._engines(idx, m_power, s_power, direction))
        rewards = np.zeros(self.num_envs)
        term, trunc = np.zeros(self.num_envs, dtype=bool), np.zeros(self.num_envs, dtype=bool)
        _outputs_kernel(
            idx, raw, m_power, s_power, self._helipad, self._prev, self._pose, self._obs, rewards, term, trunc,
            self._t, self.max_steps, self._done,
        )  # fmt: skip
        return self._obs.copy(), rewards, term, trunc, self._info()

    def _engines(self, idx: np.ndarray, m_power: np.ndarray, s_power: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Gymnasium's engine impulses for the landers ``idx``, computed at once (``_impulse_kernel``'s rows)."""
        out = np.empty((len(idx), 8))
        main, side = MAIN_SCALE * self._params["main"], SIDE_SCALE * self._params["side"]  # Gymnasium's units
        _impulse_kernel(idx, m_power, s_power, direction, self._pose, self._draws, self._cursor, main, side, out)
        for i in idx[self._cursor[idx] == self.draw_block]:
            self._draw_block(i)
        return out

    def _advance(self, idx: np.ndarray, impulses: np.ndarray) -> np.ndarray:
        """Per lander: its engine impulses, one world step and the raw state (the rows ``_outputs_kernel`` reads).

        The impulses and the hull's state go through the hulls' memory in one compiled pass each
        (:mod:`~envs.lunar_lander.body_memory`); each world steps through pybox2d and the contact flags, set by
        Gymnasium's contact listener during the step, are read from the array its :class:`_MirroredContacts`
        keeps. The landers' worlds are independent, so impulses for all, then the steps, then the reads are each
        lander's own sequence.
        """
        if not self.body_memory:
            return self._advance_swig(idx, impulses)
        dt = 1.0 / gll.FPS
        addresses = self._address[idx]
        body_memory.apply_impulses(addresses, impulses)
        for world in map(self._worlds.__getitem__, idx.tolist()):
            world.Step(dt, 6 * 30, 2 * 30)
        raw = np.empty((len(idx), 10))
        body_memory.read_states(addresses, raw)
        raw[:, 6:9] = self._contacts[idx]
        return raw

    def _advance_swig(self, idx: np.ndarray, impulses: np.ndarray) -> np.ndarray:
        """:meth:`_advance` through pybox2d's SWIG functions, lander by lander (where :mod:`body_memory` does
        not know the Box2D build); the contact flags come from the mirrored array, as there."""
        dt, rows = 1.0 / gll.FPS, []
        append = rows.append
        impulse, (pos, vel, ang, spin, awake, x, y) = _APPLY_IMPULSE, _READS
        ids = idx.tolist()
        for world, hull, (a, b, c, d, e, f, g, h) in zip(
            map(self._worlds.__getitem__, ids), map(self._hulls.__getitem__, ids), impulses.tolist()
        ):
            if a == a:  # the main engine fires (NaN: it does not)
                impulse(hull, (a, b), (c, d), True)
            if e == e:  # a side engine
                impulse(hull, (e, f), (g, h), True)
            world.Step(dt, 6 * 30, 2 * 30)
            p, v = pos(hull), vel(hull)
            append((x(p), y(p), x(v), y(v), ang(hull), spin(hull), 0.0, 0.0, 0.0, awake(hull)))
        raw = np.array(rows, dtype=np.float64).reshape(len(idx), 10)
        raw[:, 6:9] = self._contacts[idx]
        return raw

    def _info(self) -> dict[str, Any]:
        return {"params": {k: v.copy() for k, v in self._params.items()}}

    def close(self, **kwargs):
        for lander in self.landers:
            lander.close()
