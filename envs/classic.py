"""CartPole and Pendulum with their physics set per episode (CARL's context features), single and batched.

The single envs are Gymnasium's own ``CartPole-v1`` and ``Pendulum-v1`` under
:class:`~envs.physics.AttributeParameters` (which recomputes CartPole's ``total_mass`` and
``polemass_length``), with the objectives' running values in ``info``. The batched envs are the same
equations written once for N sub-envs in numpy: each sub-env is exactly the single env at its parameters
(the tests step both side by side after parameter changes).

The parameter names, nominal values and bounds are CARL's (Benjamins et al., the CARL benchmark, automl/CARL)
for the physical features, except that CartPole's ``length`` (half the pole) is ``pole_length`` here, since
``length`` is an episode's length in the package's tables. The integration steps (``tau``, ``dt``), speed
limits and initial-state ranges stay at Gymnasium's values.

``info`` (every step; the running value over the episode's steps so far):
    CartPole: ``abs_x``, the mean distance of the cart from the track's centre (|x| after each step).
    Pendulum: ``upright``, the share of steps with the pole within ``UPRIGHT`` rad of the top;
    ``torque_sq``, the mean squared torque applied (after Gymnasium's clipping to +-2).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.classic_control.cartpole import CartPoleEnv
from gymnasium.envs.classic_control.pendulum import DEFAULT_X, DEFAULT_Y, PendulumEnv
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs import actions as check_actions
from envs.parameters import ParameterSpec, check_num_envs, resolve_params, vector_autoreset_mode, vector_reset_args
from envs.physics import AttributeParameters, draw

INF = math.inf
CARTPOLE = {  # CARL's CartPole context features: default, bounds
    "gravity": ParameterSpec(9.8, (0.1, INF), "gravity (m/s^2)"),
    "masscart": ParameterSpec(1.0, (0.1, 10.0), "mass of the cart (kg)"),
    "masspole": ParameterSpec(0.1, (0.01, 1.0), "mass of the pole (kg)"),
    "pole_length": ParameterSpec(0.5, (0.05, 5.0), "half the pole's length (m); CARL's and Gymnasium's length"),
    "force_mag": ParameterSpec(10.0, (1.0, 100.0), "force of a push (N)"),
}
PENDULUM = {  # CARL's Pendulum context features: default, bounds (CARL's open (0, inf) as [0.001, inf))
    "g": ParameterSpec(10.0, (0.0, INF), "gravity (m/s^2)"),
    "m": ParameterSpec(1.0, (0.001, INF), "mass of the pendulum (kg)"),
    "l": ParameterSpec(1.0, (0.001, INF), "length of the pendulum (m)"),
}
CARTPOLE_STEPS, PENDULUM_STEPS = 500, 200  # Gymnasium's max_episode_steps
UPRIGHT = 0.2  # rad from the top: "upright" for the Pendulum's performance objective


def _bounds(specs: dict[str, ParameterSpec]) -> dict[str, tuple[float, float]]:
    return {k: s.bounds for k, s in specs.items()}


def _sq(x: np.ndarray) -> np.ndarray:
    """``x**2`` element by element as a NumPy or Python scalar computes it (pow), not as an array does."""
    return np.power(x, np.full_like(x, 2))


def _angle(th):
    """Gymnasium's ``angle_normalize``: into [-pi, pi)."""
    return ((th + np.pi) % (2 * np.pi)) - np.pi


class _RunningInfo(gym.Wrapper):
    """Adds the running objective values to ``info`` (reset: all 0)."""

    keys: tuple[str, ...] = ()

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._sums, self._steps = dict.fromkeys(self.keys, 0.0), 0
        return obs, {**info, **dict.fromkeys(self.keys, 0.0)}

    def step(self, action):
        out = self.env.step(action)
        self._steps += 1
        for k, v in self._values(action).items():
            self._sums[k] += v
        return (*out[:4], {**out[4], **{k: self._sums[k] / self._steps for k in self.keys}})


class _CartPoleInfo(_RunningInfo):
    keys = ("abs_x",)

    def _values(self, action):
        return {"abs_x": abs(float(self.env.unwrapped.state[0]))}


class _PendulumInfo(_RunningInfo):
    keys = ("upright", "torque_sq")

    def _values(self, action):
        u = self.env.unwrapped
        return {"upright": float(abs(_angle(u.state[0])) <= UPRIGHT), "torque_sq": float(u.last_u) ** 2}


def cartpole(render_mode: str | None = None) -> gym.Env:
    """Gymnasium's CartPole with CARL's physics per episode (the single env of ``cskill/CartPole-v0``)."""
    from envs.checker import ResetSafeEnvChecker

    base = ResetSafeEnvChecker(CartPoleEnv(render_mode=render_mode))
    docs = {k: s.doc for k, s in CARTPOLE.items()}
    return _CartPoleInfo(AttributeParameters(base, _bounds(CARTPOLE), docs, {"pole_length": "length"}))


def pendulum(render_mode: str | None = None) -> gym.Env:
    """Gymnasium's Pendulum with CARL's physics per episode (the single env of ``cskill/Pendulum-v0``)."""
    from envs.checker import ResetSafeEnvChecker

    base = ResetSafeEnvChecker(PendulumEnv(render_mode=render_mode))
    return _PendulumInfo(AttributeParameters(base, _bounds(PENDULUM), {k: s.doc for k, s in PENDULUM.items()}))


class _Batched(VectorEnv):
    """The protocol part of the batched envs: seeds, parameters, masks, autoreset and the time limit."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    specs: dict[str, ParameterSpec] = {}
    max_steps = 0
    n_state = 0
    info_keys: tuple[str, ...] = ()

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **kwargs: Any,
    ):
        if render_mode is not None:
            raise ValueError(f"the batched {type(self).__name__} does not render; use gymnasium.make")
        if kwargs.pop("max_episode_steps", None) not in (None, self.max_steps):
            raise ValueError(f"{type(self).__name__} episodes last at most {self.max_steps} steps")
        if kwargs:
            raise TypeError(f"unexpected arguments {sorted(kwargs)}")
        self.metadata = {**self.metadata, "autoreset_mode": vector_autoreset_mode(autoreset_mode)}
        self.num_envs = n = check_num_envs(num_envs)
        self.render_mode = None
        self.parameter_specs = self.specs
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.state = np.zeros((n, self.n_state))
        self.p = resolve_params(self.specs, None, n)
        self.t = np.zeros(n, dtype=np.int64)
        self._sums = np.zeros((n, len(self.info_keys)))
        self._done = np.zeros(n, dtype=bool)
        self._rngs: list = [None] * n
        self._started = False

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        mask, seeds, params = vector_reset_args(self.specs, self.num_envs, seed, options)
        self._start(mask, seeds, params)
        self._started = True
        return self._obs(), self._info()

    def _start(self, mask: np.ndarray, seeds: Sequence[int | None], params: dict[str, np.ndarray]) -> None:
        for name, v in params.items():
            self.p[name][mask] = v[mask]
        for i in np.flatnonzero(mask).tolist():
            self.state[i] = draw(self._rngs, i, seeds[i], self._draw)
        self.t[mask] = 0
        self._sums[mask] = 0.0
        self._done[mask] = False

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        if self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP and self._done.any():
            restart = self._done.copy()  # they start again (nominal parameters) and do not move this step
            self._start(restart, [None] * n, resolve_params(self.specs, None, n))
        else:
            restart = np.zeros(n, dtype=bool)
        move = ~self._done & ~restart
        rewards, terminated = np.zeros(n), np.zeros(n, dtype=bool)
        if move.any():
            rewards[move], terminated[move], values = self._physics(self._actions(actions)[move], move)
            self.t[move] += 1
            self._sums[move] += values
        truncated = move & (self.t >= self.max_steps)
        self._done |= move & (terminated | truncated)
        return self._obs(), rewards, terminated, truncated, self._info()

    def _info(self) -> dict[str, np.ndarray]:
        mean = self._sums / np.maximum(self.t, 1)[:, None]
        return {k: mean[:, j].copy() for j, k in enumerate(self.info_keys)}


class CartPoleVectorEnv(_Batched):
    """N CartPoles, each with its own physics (``cskill/CartPole-v0``'s ``vector_entry_point``)."""

    specs, max_steps, n_state, info_keys = CARTPOLE, CARTPOLE_STEPS, 4, ("abs_x",)
    _high = np.array([2.4 * 2, np.inf, 12 * 2 * math.pi / 360 * 2, np.inf], dtype=np.float32)
    single_observation_space = spaces.Box(-_high, _high, dtype=np.float32)
    single_action_space = spaces.Discrete(2)
    x_threshold, theta_threshold = 2.4, 12 * 2 * math.pi / 360
    tau = 0.02

    @staticmethod
    def _draw(rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(low=-0.05, high=0.05, size=(4,))

    def _actions(self, actions) -> np.ndarray:
        return check_actions.discrete(actions, (self.num_envs,), 2)

    def _physics(self, a: np.ndarray, move: np.ndarray):
        """Gymnasium's CartPole step (Euler), operation for operation, for the moving sub-envs."""
        p = {k: v[move] for k, v in self.p.items()}
        total_mass = p["masspole"] + p["masscart"]
        polemass_length = p["masspole"] * p["pole_length"]
        x, x_dot, theta, theta_dot = self.state[move].T
        force = np.where(a == 1, p["force_mag"], -p["force_mag"])
        costheta, sintheta = np.cos(theta), np.sin(theta)
        temp = (force + polemass_length * np.square(theta_dot) * sintheta) / total_mass
        thetaacc = (p["gravity"] * sintheta - costheta * temp) / (
            p["pole_length"] * (4.0 / 3.0 - p["masspole"] * np.square(costheta) / total_mass)
        )
        xacc = temp - polemass_length * thetaacc * costheta / total_mass
        x = x + self.tau * x_dot
        x_dot = x_dot + self.tau * xacc
        theta = theta + self.tau * theta_dot
        theta_dot = theta_dot + self.tau * thetaacc
        self.state[move] = np.stack([x, x_dot, theta, theta_dot], axis=1)
        xt, tt = self.x_threshold, self.theta_threshold
        terminated = (x < -xt) | (x > xt) | (theta < -tt) | (theta > tt)
        return np.ones(len(x)), terminated, np.abs(x)[:, None]

    def _obs(self) -> np.ndarray:
        return self.state.astype(np.float32)


class PendulumVectorEnv(_Batched):
    """N Pendulums, each with its own physics (``cskill/Pendulum-v0``'s ``vector_entry_point``)."""

    specs, max_steps, n_state, info_keys = PENDULUM, PENDULUM_STEPS, 2, ("upright", "torque_sq")
    max_speed, max_torque, dt = 8.0, 2.0, 0.05
    _high = np.array([1.0, 1.0, max_speed], dtype=np.float32)
    single_observation_space = spaces.Box(-_high, _high, dtype=np.float32)
    single_action_space = spaces.Box(-max_torque, max_torque, shape=(1,), dtype=np.float32)

    @staticmethod
    def _draw(rng: np.random.Generator) -> np.ndarray:
        high = np.array([DEFAULT_X, DEFAULT_Y])
        return rng.uniform(low=-high, high=high)

    def _actions(self, actions) -> np.ndarray:
        return check_actions.box(actions, (self.num_envs, 1))

    def _physics(self, a: np.ndarray, move: np.ndarray):
        """Gymnasium's Pendulum step, operation for operation, for the moving sub-envs."""
        g, m, l = self.p["g"][move], self.p["m"][move], self.p["l"][move]  # noqa: E741  (Gymnasium's names)
        th, thdot = self.state[move].T
        # Gymnasium squares scalars with ``**``, which is the C library's pow and can differ from an array's
        # ``x**2`` (a multiplication) in the last bit; an array exponent takes the pow path (_sq). Its torque is a
        # float32 scalar, and a Python float times it stays float32 (NumPy's promotion rules): the two torque
        # terms are float32 here as there.
        u = np.clip(a, -self.max_torque, self.max_torque)[:, 0]
        costs = _sq(_angle(th)) + 0.1 * _sq(thdot) + np.float32(0.001) * _sq(u)
        newthdot = thdot + (3 * g / (2 * l) * np.sin(th) + (3.0 / (m * _sq(l))).astype(np.float32) * u) * self.dt
        newthdot = np.clip(newthdot, -self.max_speed, self.max_speed)
        newth = th + newthdot * self.dt
        self.state[move] = np.stack([newth, newthdot], axis=1)
        u64 = u.astype(np.float64)
        values = np.stack([(np.abs(_angle(newth)) <= UPRIGHT).astype(np.float64), u64 * u64], axis=1)
        return -costs, np.zeros(len(th), dtype=bool), values

    def _obs(self) -> np.ndarray:
        th, thdot = self.state.T
        return np.stack([np.cos(th), np.sin(th), thdot], axis=1).astype(np.float32)
