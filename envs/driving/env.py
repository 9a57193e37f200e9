"""The paper's CARLA driving task on highway-env: the single env (an ``AbstractEnv``) and the batched one.

Episode (as the paper and the authors' driving code define it): the car starts at rest
at the CARLA start pose of the chosen track; each step it acts, advances 1/30 s
and adds the step's cost at its new pose; the episode terminates within
sqrt(10) m of the target and is truncated after 600 steps.

- Observation: ``Box(0, 25, (5,))``, the distances [m] along rays at +70, +35, 0,
  -35, -70 deg from the heading (positive: to the right, the frame's positive
  turn) to the first lane boundary, capped at 25 m.
- Action: ``Box(-1, 1, (2,))`` of tanh outputs: steer = ``np.round(a0, 1)`` (so
  steering moves in tenths of full lock), throttle = (a1 + 1) / 2; no brake.
  Non-finite or out-of-space actions are refused.
- Cost per step: |distance to the lane centre| + 10 when off the lane (more
  than half the 7 m width from the centre; CARLA's version was a region test)
  or slower than 5 km/h, + 5.5 |steer - previous steer|. ``info["f0"]`` is the
  running sum, ``info["f1"]`` 10 x the distance to the target (its value at the
  end is the episode's f1), with the parts ``centre``, ``penalty``,
  ``steer_change``, and ``reached``. The reward is minus the step's cost.
- Parameters (``reset(options={"params": {...}})``): ``alpha`` scales the
  steering curve, ``beta`` the torque curve (:mod:`envs.driving.physics`).
  Track: ``reset(options={"track": "A" | "A_rev" | "B"})`` (default: the
  constructor's ``track``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.vehicle.kinematics import Vehicle

from envs import actions as check_actions
from envs.driving import physics as ph
from envs.driving import track as tk
from envs.parameters import check_num_envs, reset_options, resolve_params, vector_autoreset_mode, vector_reset_args

RAY_ANGLES = np.radians([70.0, 35.0, 0.0, -35.0, -70.0])
RAY_RANGE = 25.0  # m
EPISODE_STEPS = 600
TARGET_RADIUS = math.sqrt(10.0)  # m
SLOW = 5.0 / 3.6  # m/s
OBS_SPACE = spaces.Box(0.0, RAY_RANGE, shape=(5,), dtype=np.float32)
ACTION_SPACE = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
PARTS = ("centre", "penalty", "steer_change")


def _track_of(options: dict[str, Any], default: str) -> str:
    name = options.pop("track", default)
    if not isinstance(name, str):
        raise ValueError(f"track must be one of {', '.join(tk.TRACKS)} for a single env, got {name!r}")
    tk.track_index(name)  # unknown -> ValueError
    return name


def commands(a0, a1):
    """tanh outputs -> (steer in tenths, throttle in [0, 1]) as the original (no brake)."""
    return np.round(np.asarray(a0, dtype=np.float64), 1), (np.asarray(a1, dtype=np.float64) + 1.0) / 2.0


def step_cost(offset, speed, steer, prev_steer, half_width):
    """The step's cost parts at the new pose: (centre, penalty, steer_change)."""
    penalty = np.where((offset > half_width) | (speed < SLOW), 10.0, 0.0)
    return offset, penalty, 5.5 * np.abs(steer - prev_steer)


class Car(Vehicle):
    """highway-env's ``Vehicle`` moved by :func:`envs.driving.physics.kinematic_step` (grip-limited).

    With ``grip=None`` the step is the kinematic bicycle of ``Vehicle.step`` operation for operation
    (a test compares the two).
    """

    def __init__(self, road, position, heading=0.0, speed=0.0, grip=ph.GRIP, slide=ph.SLIDE):
        super().__init__(road, position, heading, speed)
        self.grip, self.slide, self.sliding = grip, slide, False

    def step(self, dt: float) -> None:
        if dt != ph.DT:
            raise ValueError(f"the car is stepped at {ph.DT} s (CARLA's tick), got {dt}")
        self.clip_actions()
        x, y, h, v, sliding = ph.kinematic_step(
            self.position[0],
            self.position[1],
            self.heading,
            self.speed,
            self.action["steering"],
            self.action["acceleration"],
            self.grip,
            self.slide,
        )
        self.position = np.array([float(x), float(y)])
        self.heading, self.speed, self.sliding = float(h), float(v), bool(sliding)
        self.on_state_update()


class DrivingEnv(AbstractEnv):
    """Drive a CARLA track on highway-env: ``gymnasium.make("cskill/Driving-v0", track="A")``.

    Args:
        track: the default track (``reset(options={"track": ...})`` overrides it per episode).
        grip: peak lateral acceleration in g (None: no limit, highway-env's kinematics exactly).
        slide: sliding friction as a fraction of the peak.

    Example:
        >>> import gymnasium, envs
        >>> env = gymnasium.make("cskill/Driving-v0")
        >>> obs, info = env.reset(options={"track": "B", "params": {"alpha": 1.2}})
        >>> obs.shape, info["track"], info["params"]["alpha"]
        ((5,), 'B', 1.2)
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}
    parameter_specs = ph.PARAMETERS

    def __init__(
        self,
        render_mode: str | None = None,
        track: str = "A",
        grip: float | None = ph.GRIP,
        slide: float = ph.SLIDE,
        config: dict | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        _check_grip(grip, slide)
        tk.track_index(track)
        self.default_track, self.grip, self.slide = track, grip, slide
        self._roads: dict[str, Any] = {}
        self._started = False
        super().__init__(config, render_mode)
        self._started = False

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config.update(
            {
                "simulation_frequency": 30,
                "policy_frequency": 30,
                "screen_width": 600,
                "screen_height": 600,
                "scaling": 3.0,
                "centering_position": [0.5, 0.5],
                "show_trajectories": True,
            }
        )
        return config

    def define_spaces(self) -> None:
        self.observation_type = None  # the rangefinder is this env's own (highway-env has none for lane edges)
        self.observation_space, self.action_space = OBS_SPACE, ACTION_SPACE

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        gym.Env.reset(self, seed=seed)
        options = reset_options(options)
        name = _track_of(options, self.default_track)
        params = resolve_params(ph.PARAMETERS, options.pop("params", None), 1)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; known: params, track")
        self.track = tk.load(name)
        self.track_id = tk.track_index(name)
        self.params = {k: float(v[0]) for k, v in params.items()}
        self.road = self._road(name)
        self.vehicle = Car(
            self.road,
            np.array(self.track.start, dtype=np.float64),
            self.track.start_heading,
            0.0,
            self.grip,
            self.slide,
        )
        self.road.vehicles = [self.vehicle]
        self.time = self.steps = 0
        self.prev_steer = 0.0
        self.sums = dict.fromkeys(PARTS, 0.0)
        self.reached = False
        self._started = True
        self._rays = self._observe()
        if self.render_mode == "human":
            self.render()
        return self._rays.astype(np.float32), {**self._info_now(), "track": name}

    def _road(self, name: str):
        from highway_env.road.road import Road

        if name not in self._roads:
            self._roads[name] = Road(
                network=tk.road_network(tk.load(name)),
                np_random=self.np_random,
                record_history=self.config["show_trajectories"],
            )
        return self._roads[name]

    def _reset(self) -> None:  # AbstractEnv's hook; reset() above does the work
        pass

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = check_actions.bounded(action, (2,), -1.0, 1.0)
        steer, throttle = commands(a[0], a[1])
        car = self.vehicle
        wheel, accel = ph.controls(steer, throttle, car.speed, self.params["alpha"], self.params["beta"])
        car.act({"steering": float(wheel), "acceleration": float(accel)})
        self.road.step(ph.DT)
        self.steps += 1
        self.time += ph.DT
        offset = self._offset()
        parts = step_cost(offset, car.speed, steer, self.prev_steer, self.track.width / 2)
        self.prev_steer = float(steer)
        for name, value in zip(PARTS, parts):
            self.sums[name] += float(value)
        cost = float(sum(float(p) for p in parts))
        self.reached = bool(self._target_distance() <= TARGET_RADIUS)
        truncated = not self.reached and self.steps >= EPISODE_STEPS
        self._rays = self._observe()
        if self.render_mode == "human":
            self.render()
        return self._rays.astype(np.float32), -cost, self.reached, truncated, self._info_now()

    # ----------------------------------------------------------------- sensing
    def _observe(self) -> np.ndarray:
        pieces, counts = tk.packed()
        out = np.empty((1, len(RAY_ANGLES)))
        car = self.vehicle
        tk.cast_rays(
            np.array([car.position[0]]),
            np.array([car.position[1]]),
            np.array([car.heading]),
            self.track_id,
            pieces,
            counts,
            RAY_ANGLES,
            RAY_RANGE,
            self.track.width / 2,
            out,
        )
        return out[0]

    def _offset(self) -> float:
        pieces, counts = tk.packed()
        out = np.empty(1)
        tk.centre_offset(
            self.vehicle.position[:1].copy(), self.vehicle.position[1:].copy(), self.track_id, pieces, counts, out
        )
        return float(out[0])

    def _target_distance(self) -> float:
        p = self.vehicle.position
        return float(np.hypot(p[0] - self.track.target[0], p[1] - self.track.target[1]))  # as the batched env

    def _info_now(self) -> dict[str, Any]:
        car = self.vehicle
        return {
            "f0": sum(self.sums.values()),
            "f1": 10.0 * self._target_distance(),
            **self.sums,
            "reached": self.reached,
            "speed": float(car.speed),
            "sliding": bool(car.sliding),
            "params": dict(self.params),
            "position": (float(car.position[0]), float(car.position[1])),
            "heading": float(car.heading),
        }

    # ---------------------------------------------------------------- drawing
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        import pygame
        from highway_env.envs.common.graphics import EnvViewer

        if self.viewer is None:
            self.viewer = EnvViewer(self)
            # highway-env switches all drawing off under SDL's dummy video driver (the usual one on a machine
            # without a screen, and what Flappy Ball's renderer sets); drawing offscreen needs no video driver
            self.viewer.enabled = self.viewer.enabled or self.viewer.offscreen
        self.viewer.display()
        surface, car = self.viewer.sim_surface, self.vehicle
        origin = surface.pos2pix(*car.position)
        for angle, dist in zip(RAY_ANGLES, self._rays):
            end = car.position + dist * np.array([math.cos(car.heading + angle), math.sin(car.heading + angle)])
            pygame.draw.line(
                surface, (255, 120, 0) if dist < RAY_RANGE else (0, 170, 255), origin, surface.pos2pix(*end), 2
            )
        if not self.viewer.offscreen:
            self.viewer.screen.blit(surface, (0, 0))
            pygame.display.flip()
            self.viewer.handle_events()
            return None
        return self.viewer.get_image()


def _check_grip(grip, slide) -> None:
    if grip is not None and not (np.isfinite(grip) and grip > 0):
        raise ValueError(f"grip must be a positive number of g or None (no limit), got {grip!r}")
    if not (np.isfinite(slide) and 0 < slide <= 1):
        raise ValueError(f"slide must be in (0, 1], got {slide!r}")


class DrivingVectorEnv(VectorEnv):
    """N cars in numpy arrays: one kinematic step for all and compiled ray casts (the ``vector_entry_point``).

    Per-car parameters (``options["params"]``, scalars or N values per name) and tracks
    (``options["track"]``: a name or N names), ``options["reset_mask"]`` and the
    ``autoreset_mode`` NEXT_STEP (a finished car restarts on the next ``step`` on the
    default track with nominal physics) or DISABLED, as the other batched envs. Equal to a
    ``SyncVectorEnv`` of :class:`DrivingEnv` step for step (tested).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    parameter_specs = ph.PARAMETERS

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        track: str = "A",
        grip: float | None = ph.GRIP,
        slide: float = ph.SLIDE,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **kwargs: Any,
    ):
        if render_mode is not None:
            raise ValueError("the batched driving env does not render; use gymnasium.make for a rendered env")
        if kwargs.pop("max_episode_steps", None) not in (None, EPISODE_STEPS):
            raise ValueError(f"driving episodes last at most {EPISODE_STEPS} steps")
        if kwargs:
            raise TypeError(f"unexpected arguments {sorted(kwargs)}")
        _check_grip(grip, slide)
        tk.track_index(track)
        self.metadata = {**self.metadata, "autoreset_mode": vector_autoreset_mode(autoreset_mode)}
        self.num_envs = n = check_num_envs(num_envs)
        self.render_mode = None
        self.default_track, self.grip, self.slide = track, grip, slide
        self.single_observation_space, self.single_action_space = OBS_SPACE, ACTION_SPACE
        self.observation_space = batch_space(OBS_SPACE, n)
        self.action_space = batch_space(ACTION_SPACE, n)
        self.pieces, self.counts = tk.packed()
        tracks = [tk.load(t) for t in tk.TRACKS]
        self._start = np.array([t.start + (t.start_heading,) for t in tracks])
        self._target = np.array([t.target for t in tracks])
        self._half = tracks[0].width / 2
        if any(t.width != tracks[0].width for t in tracks):
            raise ValueError("the batched env assumes one lane width for all tracks")
        z = np.zeros(n)
        self.x, self.y, self.heading, self.speed, self.prev_steer = z.copy(), z.copy(), z.copy(), z.copy(), z.copy()
        self.track = np.zeros(n, dtype=np.int64)
        self.t = np.zeros(n, dtype=np.int64)
        self.sums = {p: z.copy() for p in PARTS}
        self.reached = np.zeros(n, dtype=bool)
        self.sliding = np.zeros(n, dtype=bool)
        self.params = resolve_params(ph.PARAMETERS, None, n)
        self.rays = np.zeros((n, len(RAY_ANGLES)))
        self._done = np.zeros(n, dtype=bool)
        self._started = False

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        options = reset_options(options)
        tracks = options.pop("track", self.default_track)
        mask, _, params = vector_reset_args(ph.PARAMETERS, self.num_envs, seed, options)
        idx = tk.track_index(tracks)
        if len(idx) not in (1, self.num_envs):
            raise ValueError(f"track must be one name or {self.num_envs} names, got {len(idx)}")
        idx = np.broadcast_to(idx, (self.num_envs,))
        self._restart(mask, idx, params)
        self._started = True
        return self.rays.astype(np.float32), self._info()

    def _restart(self, mask: np.ndarray, idx: np.ndarray, params: dict[str, np.ndarray]) -> None:
        self.track[mask] = idx[mask]
        start = self._start[self.track[mask]]
        self.x[mask], self.y[mask], self.heading[mask] = start[:, 0], start[:, 1], start[:, 2]
        for arr in (self.speed, self.prev_steer, self.t, *self.sums.values()):
            arr[mask] = 0
        self.reached[mask] = self.sliding[mask] = self._done[mask] = False
        for k, v in params.items():
            self.params[k][mask] = v[mask]
        self._observe(mask)

    def _observe(self, mask: np.ndarray) -> None:
        i = np.flatnonzero(mask)
        if len(i):
            out = np.empty((len(i), len(RAY_ANGLES)))
            tk.cast_rays(
                self.x[i],
                self.y[i],
                self.heading[i],
                self.track[i],
                self.pieces,
                self.counts,
                RAY_ANGLES,
                RAY_RANGE,
                self._half,
                out,
            )
            self.rays[i] = out

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = check_actions.bounded(actions, (self.num_envs, 2), -1.0, 1.0)
        auto = self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        restart = self._done.copy() if auto else np.zeros(self.num_envs, dtype=bool)
        if restart.any():
            self._restart(
                restart,
                np.broadcast_to(tk.track_index(self.default_track), (self.num_envs,)),
                resolve_params(ph.PARAMETERS, None, self.num_envs),
            )
        move = ~self._done & ~restart
        i = np.flatnonzero(move)
        rewards = np.zeros(self.num_envs)
        if len(i):
            steer, throttle = commands(a[i, 0], a[i, 1])
            wheel, accel = ph.controls(steer, throttle, self.speed[i], self.params["alpha"][i], self.params["beta"][i])
            x, y, h, v, sliding = ph.kinematic_step(
                self.x[i], self.y[i], self.heading[i], self.speed[i], wheel, accel, self.grip, self.slide
            )
            self.x[i], self.y[i], self.heading[i], self.speed[i], self.sliding[i] = x, y, h, v, sliding
            self.t[i] += 1
            offset = np.empty(len(i))
            tk.centre_offset(x, y, self.track[i], self.pieces, self.counts, offset)
            parts = step_cost(offset, v, steer, self.prev_steer[i], self._half)
            self.prev_steer[i] = steer
            cost = np.zeros(len(i))
            for name, value in zip(PARTS, parts):
                self.sums[name][i] += value
                cost += value
            rewards[i] = -cost
            self.reached[i] = self._target_distance(i) <= TARGET_RADIUS
            self._observe(move)
        terminated = move & self.reached
        truncated = move & ~self.reached & (self.t >= EPISODE_STEPS)
        self._done = np.where(move | restart, terminated | truncated, self._done)
        return self.rays.astype(np.float32), rewards, terminated, truncated, self._info()

    def _target_distance(self, i=slice(None)) -> np.ndarray:
        tgt = self._target[self.track[i]]
        return np.hypot(self.x[i] - tgt[:, 0], self.y[i] - tgt[:, 1])

    def _info(self) -> dict[str, Any]:
        return {
            "f0": self._f0(),
            "f1": 10.0 * self._target_distance(),
            **{k: v.copy() for k, v in self.sums.items()},
            "reached": self.reached.copy(),
            "speed": self.speed.copy(),
            "sliding": self.sliding.copy(),
            "params": {k: v.copy() for k, v in self.params.items()},
            "track": self.track.copy(),
            "position": np.stack([self.x, self.y], 1),
            "heading": self.heading.copy(),
        }

    def _f0(self) -> np.ndarray:
        out = np.zeros(self.num_envs)
        for name in PARTS:
            out = out + self.sums[name]
        return out
