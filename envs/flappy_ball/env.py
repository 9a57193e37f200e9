"""Gymnasium faces of the Flappy Ball simulator: the single env and the batched vector env."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs import actions as check_actions
from envs.compiled import CompiledStep
from envs.flappy_ball import sim as fb
from envs.flappy_ball.fused import FusedFlappyBallSim
from envs.parameters import (
    check_num_envs,
    resolve_params,
    single_reset_params,
    vector_autoreset_mode,
    vector_reset_args,
)

ENGINES = {"fused": FusedFlappyBallSim, "pymunk": fb.FlappyBallSim}
OBS_SPACE = spaces.Box(0.0, 1.0, shape=(6,), dtype=np.float32)
ACTION_SPACE = spaces.MultiBinary(2)


class FlappyBallEnv(gym.Env):
    """Flappy Ball with per-episode physics: ``reset(options={"params": {...}})``.

    Actions: ``MultiBinary(2)`` = (flap, forward). Reward per step: pipes passed
    clean minus hits gained. ``info``: ``pipes``, ``hits`` (running counters; hits =
    ``pipe_hits`` + 5 x ``offscreen_steps``, both reported too), ``params`` and ``position``
    (distance along the course, y); the reset info and the last step's have ``obstacles``, the pipe
    rectangles (x0, y0, x1, y1) in the same frame: under ``rules="corrected"`` the whole course at
    both; under the authors' game, where a pipe's place depends on the ball's speed, the pipes
    spawned so far (at the last step, all of them), with NaN rows for the rest (always 64 rows).
    Episodes last exactly 500 steps (truncated, never terminated).

    ``rules``: ``"authors"`` (default), the game of the authors' ``FlappyBird_4D.py``; or
    ``"corrected"``, pipes at fixed track positions (see :mod:`envs.flappy_ball.sim`).

    Examples:
        >>> import gymnasium, envs
        >>> env = gymnasium.make("cskill/FlappyBall-v0")
        >>> obs, info = env.reset(seed=0, options={"params": {"gravity": 0.8}})
        >>> obs.shape, info["params"]["gravity"]
        ((6,), 0.8)
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}
    parameter_specs = fb.PARAMETERS

    def __init__(self, render_mode: str | None = None, rules: str = "authors"):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.rules = fb.check_rules(rules)
        self.observation_space = OBS_SPACE
        self.action_space = ACTION_SPACE
        self.sim = fb.FlappyBallSim(1, rules)
        self._all = np.ones(1, dtype=bool)
        self._renderer = None
        self._started = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        params = resolve_params(fb.PARAMETERS, single_reset_params(options), 1)
        self.sim.reset(self._all, [self.np_random], params)
        self._started = True
        if self.render_mode == "human":
            self.render()
        return self.sim.observe()[0], {**self._info(), "obstacles": self._obstacles()}

    def _obstacles(self) -> np.ndarray:
        """The pipe rectangles (x0, y0, x1, y1) along the track, in the ball's x frame: the whole course under
        the corrected rules, the pipes spawned so far under the authors' (their places depend on the ball)."""
        if self.rules == "corrected":
            x0 = (fb.SCREEN + fb.PIPE_PERIOD * np.arange(fb.MAX_PIPES)).astype(np.float64)
        else:
            x0 = np.full(fb.MAX_PIPES, np.nan)  # NaN where no pipe has spawned yet
            placed = self.sim.course_x(0)
            x0[: len(placed)] = placed
        top = np.where(np.isnan(x0), np.nan, self.sim.gaps[0] - fb.PIPE_GAP / 2)
        upper = np.stack([x0, np.zeros_like(top), x0 + fb.PIPE_WIDTH, top], 1)
        lower = np.stack([x0, top + fb.PIPE_GAP, x0 + fb.PIPE_WIDTH, np.full_like(top, fb.SCREEN)], 1)
        return np.concatenate([upper, lower]).astype(np.float64)

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = check_actions.binary(action, (2,)).reshape(1, 2)
        reward = float(self.sim.step(a, self._all)[0])
        truncated = bool(self.sim.t[0] >= fb.EPISODE_STEPS)
        if self.render_mode == "human":
            self.render()
        info = self._info()
        if truncated:
            info["obstacles"] = self._obstacles()
        return self.sim.observe()[0], reward, False, truncated, info

    def _info(self) -> dict[str, Any]:
        s = self.sim
        return {
            "pipes": int(s.pipes[0]),
            "hits": int(s.hits[0]),
            "pipe_hits": int(s.pipe_hits[0]),
            "offscreen_steps": int(s.offscreen_steps[0]),
            "params": {k: float(v[0]) for k, v in s.params.items()},
            "position": (float(fb.BALL_X + s.track[0]), float(s.y[0])),
        }

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        from envs.flappy_ball.render import FlappyBallRenderer

        if self._renderer is None:
            self._renderer = FlappyBallRenderer(self.render_mode, self.metadata["render_fps"])
        return self._renderer.draw(self.sim, 0)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class FlappyBallVectorEnv(VectorEnv):
    """N Flappy Balls in one batched simulator (the id's ``vector_entry_point``).

    Each ball has its own seed, generator and parameters; ``reset`` takes
    ``seed`` (int: ``seed + i`` per ball, or a list), ``options["params"]`` (scalars
    or arrays of length N per name) and ``options["reset_mask"]`` (reset only some
    balls). ``autoreset_mode`` is NEXT_STEP (Gymnasium's default: a finished ball
    is reset on the next ``step`` with nominal parameters) or DISABLED (the caller
    resets finished balls with ``reset_mask``; finished balls are frozen until then).
    ``engine``: ``"fused"`` (default: one compiled pass per step, closed-form collisions
    bound to pymunk's by the tests) or ``"pymunk"`` (numpy arithmetic, pymunk collisions).
    ``rules``: the game, ``"authors"`` (default) or ``"corrected"``, as for the single env.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    parameter_specs = fb.PARAMETERS

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        engine: str = "fused",
        rules: str = "authors",
        **kwargs: Any,
    ):
        if render_mode is not None:
            raise ValueError("the batched Flappy Ball does not render; use gymnasium.make for a rendered env")
        if kwargs.pop("max_episode_steps", None) not in (None, fb.EPISODE_STEPS):
            raise ValueError(f"Flappy Ball episodes last exactly {fb.EPISODE_STEPS} steps")
        if kwargs:
            raise TypeError(f"unexpected arguments {sorted(kwargs)}")
        self.metadata = {**self.metadata, "autoreset_mode": vector_autoreset_mode(autoreset_mode)}
        self.num_envs = num_envs = check_num_envs(num_envs)
        self.render_mode = None
        self.single_observation_space = OBS_SPACE
        self.single_action_space = ACTION_SPACE
        self.observation_space = batch_space(OBS_SPACE, num_envs)
        self.action_space = batch_space(ACTION_SPACE, num_envs)
        if engine not in ENGINES:
            raise ValueError(f"engine must be one of {sorted(ENGINES)}, got {engine!r}")
        self.rules = fb.check_rules(rules)
        self.sim = ENGINES[engine](num_envs, rules)
        # each ball's generator, made when first drawn from: None (not seeded yet: from the OS's entropy) or the
        # seed of its last seeded reset (np_random(seed) after that episode's course), else the generator
        self._rngs: list[np.random.Generator | int | None] = [None] * num_envs
        self._done = np.zeros(num_envs, dtype=bool)
        self._params: dict[str, np.ndarray] | None = None
        self._started = False

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        mask, seeds, params = vector_reset_args(fb.PARAMETERS, self.num_envs, seed, options)
        self.sim.reset(mask, None, params, self._courses(mask, seeds))
        self._params = None
        self._done[mask] = False
        self._started = True
        return self.sim.observe(), self._info()

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        actions = check_actions.binary(actions, (self.num_envs, 2))
        restart = self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP and self._done.any()
        if restart:  # NEXT_STEP: the finished balls start again (nominal parameters), the rest move
            nominal = resolve_params(fb.PARAMETERS, None, self.num_envs)
            self.sim.reset(self._done, None, nominal, self._courses(self._done, [None] * self.num_envs))
            self._params = None
        move = ~self._done
        rewards = self.sim.step(actions, move)  # a ball that does not move earns 0
        truncated = move & (self.sim.t >= fb.EPISODE_STEPS)
        self._done = truncated if restart else self._done | truncated
        terminated = np.zeros(self.num_envs, dtype=bool)
        return self.sim.observe(), rewards, terminated, truncated, self._info()

    def _courses(self, mask: np.ndarray, seeds: Sequence[int | None]) -> tuple[np.ndarray, np.ndarray]:
        """The courses of the balls in ``mask`` (start heights, gap centres), each drawn as its own generator
        draws it: ``np_random(seed)`` for a seeded ball, else the ball's generator where it stands. Balls given
        the same seed play the same course, so it is drawn once per seed (a population plays shared seeds); a
        seeded ball's generator is made only if it is drawn from again (a reset without a seed)."""
        y0, gaps = np.zeros(self.num_envs), np.zeros((self.num_envs, fb.MAX_PIPES))
        drawn: dict[int, tuple[int, np.ndarray]] = {}
        for i in np.flatnonzero(mask).tolist():
            s = seeds[i]
            if s is None:
                y0[i], gaps[i] = fb.draw_course(self._generator(i))
                continue
            if s not in drawn:
                drawn[s] = fb.draw_course(seeding.np_random(s)[0])
            y0[i], gaps[i] = drawn[s]
            self._rngs[i] = s
        return y0, gaps

    def _generator(self, i: int) -> np.random.Generator:
        """Ball i's generator, made now if it was not yet: as it would stand had it been made at its last seeded
        reset (or at the env's creation, from the OS's entropy)."""
        rng = self._rngs[i]
        if rng is None:
            rng = seeding.np_random(None)[0]
        elif not isinstance(rng, np.random.Generator):
            rng = seeding.np_random(rng)[0]
            fb.draw_course(rng)  # the course of the seeded episode, drawn from it then
        self._rngs[i] = rng
        return rng

    def compiled(self) -> CompiledStep | None:
        """What a compiled rollout loop needs to step this env without Python in between (the
        :class:`envs.compiled.CompiledEnv` contract), or None (no compiled engine, an autoreset mode that restarts
        balls itself, or no ball moving). See :meth:`FusedFlappyBallSim.compiled_step`."""
        if not (self._started and hasattr(self.sim, "compiled_step")):
            return None
        if self.metadata["autoreset_mode"] != AutoresetMode.DISABLED:
            return None
        move = ~self._done
        if not move.any():
            return None
        fn, state = self.sim.compiled_step()
        return CompiledStep(fn, state, move, int(fb.EPISODE_STEPS - self.sim.t[move].max()))

    def _info(self) -> dict[str, Any]:
        s = self.sim
        if self._params is None:  # parameters change only at resets: one read-only copy until the next
            self._params = {k: v.copy() for k, v in s.params.items()}
            for v in self._params.values():
                v.flags.writeable = False
        return {
            "pipes": s.pipes.copy(),
            "hits": s.hits.copy(),
            "pipe_hits": s.pipe_hits.copy(),
            "offscreen_steps": s.offscreen_steps.copy(),
            "params": self._params,
        }
