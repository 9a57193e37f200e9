"""LunarLander with per-instance main-engine power, side-engine power and lander mass.

Built on Gymnasium's own ``LunarLander`` (v3) and Box2D. Gymnasium reads the engine
powers from module constants and the hull density from a literal, so changing them
leaks into every instance; here each instance holds its own values and applies them
in its own step. The paper's numbers map onto Gymnasium's physics as multipliers
of Gymnasium's defaults:

============  =======  ================================  =======================
paper name    nominal  Gymnasium quantity                 value used
============  =======  ================================  =======================
``main``      20.0     ``MAIN_ENGINE_POWER`` = 13.0       ``13.0 * main / 20``
``side``      1.0      ``SIDE_ENGINE_POWER`` = 0.6        ``0.6 * side / 1``
``mass``      8.0      hull density 5.0 (mass ~4.82)      density ``5.0 * mass / 8``
============  =======  ================================  =======================

At the nominal values every step equals Gymnasium's ``LunarLander-v3`` (tested).
The batched form steps N landers, each in its own Box2D world, so every lander
is exactly the single env; pybox2d has no batch interface, so the Box2D calls
(engines, ``world.Step``, state reads) loop over landers, and the rest (state,
reward, termination) is vectorized.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from gymnasium.envs.box2d import lunar_lander as gll
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs.parameters import ParameterSpec, resolve_params, vector_reset_args

PARAMETERS: dict[str, ParameterSpec] = {
    "main": ParameterSpec(20.0, (0.0, 100.0), "main engine power, paper units (20 = Gymnasium's 13.0)"),
    "side": ParameterSpec(1.0, (0.0, 5.0), "side engine power, paper units (1 = Gymnasium's 0.6)"),
    "mass": ParameterSpec(8.0, (0.5, 40.0), "lander hull mass, paper units (8 = Gymnasium's density 5.0)"),
}
MAIN_SCALE = gll.MAIN_ENGINE_POWER / PARAMETERS["main"].nominal
SIDE_SCALE = gll.SIDE_ENGINE_POWER / PARAMETERS["side"].nominal
DENSITY_SCALE = 5.0 / PARAMETERS["mass"].nominal
MAX_STEPS = 1000
_W, _H = gll.VIEWPORT_W / gll.SCALE, gll.VIEWPORT_H / gll.SCALE


def outputs(raw: np.ndarray, prev_shaping: np.ndarray, helipad_y: np.ndarray):
    """Gymnasium's state, reward and termination for N landers at once.

    ``raw`` rows: pos.x, pos.y, vel.x, vel.y, angle, angular velocity, leg contacts (2),
    main power, side power, game over, awake (see ``LunarLanderEnv._advance``).
    ``prev_shaping`` NaN means "first step" (no shaping reward), as Gymnasium's None.
    """
    m_power, s_power = raw[:, 8], raw[:, 9]
    game_over, awake = raw[:, 10] > 0, raw[:, 11] > 0
    state = np.empty((len(raw), 8))
    state[:, 0] = (raw[:, 0] - _W / 2) / (_W / 2)
    state[:, 1] = (raw[:, 1] - (helipad_y + gll.LEG_DOWN / gll.SCALE)) / (_H / 2)
    state[:, 2] = raw[:, 2] * (_W / 2) / gll.FPS
    state[:, 3] = raw[:, 3] * (_H / 2) / gll.FPS
    state[:, 4] = raw[:, 4]
    state[:, 5] = 20.0 * raw[:, 5] / gll.FPS
    state[:, 6:8] = raw[:, 6:8]
    shaping = (-100 * np.sqrt(state[:, 0] * state[:, 0] + state[:, 1] * state[:, 1])
               - 100 * np.sqrt(state[:, 2] * state[:, 2] + state[:, 3] * state[:, 3])
               - 100 * np.abs(state[:, 4]) + 10 * state[:, 6] + 10 * state[:, 7])
    reward = np.where(np.isnan(prev_shaping), 0.0, shaping - prev_shaping)
    reward = reward - m_power * 0.30 - s_power * 0.03
    crashed = game_over | (np.abs(state[:, 0]) >= 1.0)
    reward = np.where(crashed, -100.0, reward)
    reward = np.where(~awake, 100.0, reward)
    return state.astype(np.float32), reward, crashed | ~awake, shaping


class LunarLanderEnv(gll.LunarLander):
    """Gymnasium's LunarLander with ``reset(options={"params": {"main", "side", "mass"}})``.

    Discrete (4 actions: noop, left engine, main engine, right engine) by default;
    ``continuous=True`` gives Gymnasium's 2-D Box. ``info["params"]`` reports the
    episode's parameters.

    Example:
        >>> import gymnasium, envs
        >>> env = gymnasium.make("cskill/LunarLander-v0")
        >>> obs, info = env.reset(seed=0, options={"params": {"mass": 12.0}})
        >>> info["params"]["mass"]
        12.0
    """

    parameter_specs = PARAMETERS

    def __init__(self, render_mode: str | None = None, continuous: bool = False, **kwargs: Any):
        super().__init__(render_mode=render_mode, continuous=continuous, **kwargs)
        self.params = {k: p.nominal for k, p in PARAMETERS.items()}
        self._mass_pending = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        params = resolve_params(PARAMETERS, (options or {}).get("params"), 1)
        self.params = {k: float(v[0]) for k, v in params.items()}
        self._mass_pending = True  # applied before the first world step, inside Gymnasium's reset
        obs, _ = super().reset(seed=seed)
        return obs, {"params": dict(self.params)}

    # -- the per-lander physics, shared with the batched form
    def _set_mass(self) -> None:
        if self._mass_pending:
            self.lander.fixtures[0].density = DENSITY_SCALE * self.params["mass"]
            self.lander.ResetMassData()
            self._mass_pending = False

    def _throttle(self, action) -> tuple[float, float, float]:
        """(main power, side power, side direction) of an action, read as Gymnasium does."""
        if not self.continuous:
            a = int(action)
            return (1.0 if a == 2 else 0.0), (1.0 if a in (1, 3) else 0.0), float(a - 2)
        a = np.clip(action, -1, +1).astype(np.float64)
        m_power = float((np.clip(a[0], 0.0, 1.0) + 1.0) * 0.5) if a[0] > 0.0 else 0.0
        s_power = float(np.clip(np.abs(a[1]), 0.5, 1.0)) if np.abs(a[1]) > 0.5 else 0.0
        return m_power, s_power, float(np.sign(a[1]))

    def _engines(self, action) -> tuple[float, float]:
        """Gymnasium's engine impulses with this instance's powers; returns (m_power, s_power)."""
        if self._mass_pending:
            self._set_mass()
        m_power, s_power, direction = self._throttle(action)
        lander = self.lander
        angle = lander.angle
        tip0, tip1 = math.sin(angle), math.cos(angle)
        side0, side1 = -tip1, tip0
        u0, u1 = self._np_random.uniform(-1.0, +1.0, size=2).tolist()  # = Gymnasium's two scalar draws
        d0, d1 = u0 / gll.SCALE, u1 / gll.SCALE
        if m_power > 0.0:
            ox = tip0 * (gll.MAIN_ENGINE_Y_LOCATION / gll.SCALE + 2 * d0) + side0 * d1
            oy = -tip1 * (gll.MAIN_ENGINE_Y_LOCATION / gll.SCALE + 2 * d0) - side1 * d1
            p = lander.position
            pos = (p[0] + ox, p[1] + oy)
            power = MAIN_SCALE * self.params["main"]
            self._particle(3.5, pos, (ox * power * m_power, oy * power * m_power), m_power)
            lander.ApplyLinearImpulse((-ox * power * m_power, -oy * power * m_power), pos, True)
        if s_power > 0.0:
            ox = tip0 * d0 + side0 * (3 * d1 + direction * gll.SIDE_ENGINE_AWAY / gll.SCALE)
            oy = -tip1 * d0 - side1 * (3 * d1 + direction * gll.SIDE_ENGINE_AWAY / gll.SCALE)
            p = lander.position
            pos = (p[0] + ox - tip0 * 17 / gll.SCALE, p[1] + oy + tip1 * gll.SIDE_ENGINE_HEIGHT / gll.SCALE)
            power = SIDE_SCALE * self.params["side"]
            self._particle(0.7, pos, (ox * power * s_power, oy * power * s_power), s_power)
            lander.ApplyLinearImpulse((-ox * power * s_power, -oy * power * s_power), pos, True)
        return m_power, s_power

    def _particle(self, mass: float, pos, impulse, power: float) -> None:
        if self.render_mode is not None:  # decoration only, as in Gymnasium
            p = self._create_particle(mass, pos[0], pos[1], power)
            p.ApplyLinearImpulse(impulse, pos, True)

    def _advance(self, action) -> list[float]:
        """Engines, one world step, the raw state: the Box2D part of a step.

        Returns pos.x, pos.y, vel.x, vel.y, angle, angular velocity, the two leg
        contacts, main and side power, game over, awake (12 numbers).
        """
        m, s = self._engines(action)
        self.world.Step(1.0 / gll.FPS, 6 * 30, 2 * 30)
        lander, legs = self.lander, self.legs
        p, v = lander.position, lander.linearVelocity
        return [p.x, p.y, v.x, v.y, lander.angle, lander.angularVelocity,
                1.0 if legs[0].ground_contact else 0.0, 1.0 if legs[1].ground_contact else 0.0,
                m, s, float(self.game_over), float(lander.awake)]

    def step(self, action):
        assert self.lander is not None, "call reset() before step()"
        if not self.continuous and not self.action_space.contains(action):
            raise ValueError(f"{action!r} ({type(action)}) is not a valid action of {self.action_space}")
        raw = np.array([self._advance(action)])
        prev = np.array([np.nan if self.prev_shaping is None else self.prev_shaping])
        state, reward, terminated, shaping = outputs(raw, prev, np.array([self.helipad_y]))
        self.prev_shaping = float(shaping[0])
        if self.render_mode == "human":
            self.render()
        return state[0], float(reward[0]), bool(terminated[0]), False, {"params": dict(self.params)}


class LunarLanderVectorEnv(VectorEnv):
    """N landers (the id's ``vector_entry_point``), each exactly a :class:`LunarLanderEnv`.

    ``reset`` takes ``seed`` (int: ``seed + i``, or a list), ``options["params"]``
    (scalars or N values per name) and ``options["reset_mask"]``. ``autoreset_mode``:
    NEXT_STEP (default, as a ``SyncVectorEnv`` of single envs) or DISABLED.
    Episodes are truncated at ``max_episode_steps`` (1000, Gymnasium's limit).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    parameter_specs = PARAMETERS

    def __init__(self, num_envs: int = 1, continuous: bool = False, max_episode_steps: int | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, render_mode: str | None = None,
                 **kwargs: Any):
        if render_mode is not None:
            raise ValueError("the batched LunarLander does not render; use gymnasium.make for a rendered env")
        mode = AutoresetMode(autoreset_mode)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED):
            raise ValueError(f"autoreset_mode must be NEXT_STEP or DISABLED, got {mode}")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.num_envs = num_envs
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
        self._done = np.zeros(n, dtype=bool)
        self._prev = np.full(n, np.nan)
        self._helipad = np.zeros(n)
        self._params = {k: np.full(n, p.nominal) for k, p in PARAMETERS.items()}

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        mask, seeds, params = vector_reset_args(PARAMETERS, self.num_envs, seed, options)
        for i in np.flatnonzero(mask):  # episode starts only
            self._reset_one(i, seeds[i], {k: float(v[i]) for k, v in params.items()})
        return self._obs.copy(), self._info()

    def _reset_one(self, i: int, seed: int | None, params: dict[str, float]) -> None:
        lander = self.landers[i]
        self._obs[i] = lander.reset(seed=seed, options={"params": params})[0]
        self._prev[i] = lander.prev_shaping
        self._helipad[i] = lander.helipad_y
        for k, v in lander.params.items():
            self._params[k][i] = v
        self._t[i] = 0
        self._done[i] = False

    def step(self, actions):
        actions = np.asarray(actions)
        auto = self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        restart = self._done & auto
        for i in np.flatnonzero(restart):
            self._reset_one(i, None, {})
        move = ~self._done & ~restart
        idx = np.flatnonzero(move)
        acts = actions.tolist() if actions.ndim == 1 else actions  # plain ints are cheaper to read
        landers = self.landers
        raw = np.array([landers[i]._advance(acts[i]) for i in idx.tolist()]).reshape(len(idx), 12)
        state, reward, terminated, shaping = outputs(raw, self._prev[idx], self._helipad[idx])
        rewards = np.zeros(self.num_envs)
        term, trunc = np.zeros(self.num_envs, dtype=bool), np.zeros(self.num_envs, dtype=bool)
        self._obs[idx], rewards[idx], term[idx], self._prev[idx] = state, reward, terminated, shaping
        self._t[idx] += 1
        trunc[idx] = ~term[idx] & (self._t[idx] >= self.max_steps)
        self._done |= term | trunc
        return self._obs.copy(), rewards, term, trunc, self._info()

    def _info(self) -> dict[str, Any]:
        return {"params": {k: v.copy() for k, v in self._params.items()}}

    def close(self, **kwargs):
        for lander in self.landers:
            lander.close()
