"""Wrappers that perturb physical parameters and group episodes into tasks.

Both come in a single-env form (``gymnasium.Wrapper``) and a vector form
(``gymnasium.vector.VectorWrapper``). The vector forms drive the batched envs
with ``autoreset_mode=DISABLED`` and reset finished sub-envs themselves, in the
same step (``AutoresetMode.SAME_STEP``: the returned observation of a finished
sub-env is its next episode's first one; ``info["final_obs"]`` holds the last).

Example:
    >>> import gymnasium, envs
    >>> from envs.wrappers import Episode, GroupEpisodesByTask
    >>> tasks = [[Episode({"gravity": 0.8}, seed=1), Episode({"gravity": 0.8}, seed=2)]]
    >>> env = GroupEpisodesByTask(gymnasium.make("cskill/FlappyBall-v0"), tasks)
    >>> _, info = env.reset()
    >>> bool(info["task_start"]), info["task"], info["episode"]
    (True, 0, 0)
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper

from envs.compiled import OBS, CompiledEnv, CompiledRunner
from envs.parameters import reset_options

Params = Mapping[str, float]
Sampler = Callable[[np.random.Generator], Params]


@dataclass(frozen=True)
class Episode:
    """One episode of a task: its physical parameters and its seed."""

    params: Params
    seed: int | None = None


def uniform_sampler(ranges: Mapping[str, tuple[float, float]], one_at_a_time: bool = False) -> Sampler:
    """A sampler drawing each named parameter uniformly in its range.

    With ``one_at_a_time`` only one parameter (chosen uniformly) is drawn and the
    others are left out, i.e. nominal: the paper's training tasks.
    """
    names = list(ranges)
    for name, (lo, hi) in ranges.items():
        if not lo <= hi:
            raise ValueError(f"range of {name!r} must have low <= high, got ({lo}, {hi})")

    def sample(rng: np.random.Generator) -> dict[str, float]:
        chosen = [names[int(rng.integers(len(names)))]] if one_at_a_time else names
        return {n: float(rng.uniform(*ranges[n])) for n in chosen}

    return sample


def _param_source(schedule: Sequence[Params] | None, sampler: Sampler | None) -> Sampler:
    if (schedule is None) == (sampler is None):
        raise ValueError("give exactly one of schedule (a list of parameter dicts) or sampler (rng -> dict)")
    if sampler is not None:
        return sampler
    if len(schedule) == 0:
        raise ValueError("schedule must hold at least one parameter set")
    cycle: Iterator[int] = iter(range(10**18))
    return lambda rng: dict(schedule[next(cycle) % len(schedule)])


class PerturbParameters(gym.Wrapper):
    """Sets each new episode's physical parameters from a schedule (cycled) or a sampler.

    The parameters used are reported in ``info["params"]`` by the env itself.
    """

    def __init__(
        self,
        env: gym.Env,
        schedule: Sequence[Params] | None = None,
        sampler: Sampler | None = None,
        seed: int | None = None,
    ):
        super().__init__(env)
        self._source = _param_source(schedule, sampler)
        self._rng = np.random.default_rng(seed)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        options = {**reset_options(options), "params": self._source(self._rng)}
        return self.env.reset(seed=seed, options=options)


def task_sampler(ranges: Mapping[str, tuple[float, float]], episodes_per_task: int) -> Sampler:
    """Training tasks as a sampler for :class:`PerturbParameters`: every ``episodes_per_task`` draws one
    parameter is chosen uniformly, and each draw gives it a fresh value in its range (the others nominal)."""
    if episodes_per_task < 1:
        raise ValueError(f"episodes_per_task must be >= 1, got {episodes_per_task}")
    names = list(ranges)
    uniform_sampler(ranges)  # checks the ranges
    state = {"drawn": 0, "name": names[0]}

    def sample(rng: np.random.Generator) -> dict[str, float]:
        if state["drawn"] % episodes_per_task == 0:
            state["name"] = names[int(rng.integers(len(names)))]
        state["drawn"] += 1
        return {state["name"]: float(rng.uniform(*ranges[state["name"]]))}

    return sample


class TaskAsEpisode(gym.Wrapper):
    """Plays ``episodes`` episodes in a row as one: for an agent whose memory must last a whole task.

    The inner episode ends reset the env at once (the next observation is the new
    episode's first); only the last one ends the outer episode, with its own
    ``terminated``/``truncated`` and ``info["inner_episodes"]``: per inner episode a
    dict of its ``return``, ``length`` and ``final_info`` (its last info).
    """

    def __init__(self, env: gym.Env, episodes: int):
        super().__init__(env)
        if episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {episodes}")
        self.episodes = episodes
        self._done: list[dict[str, Any]] = []
        self._return, self._length = 0.0, 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._done, self._return, self._length = [], 0.0, 0
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._return += float(reward)
        self._length += 1
        if not (terminated or truncated):
            return obs, reward, False, False, info
        self._done.append({"return": self._return, "length": self._length, "final_info": info})
        self._return, self._length = 0.0, 0
        if len(self._done) >= self.episodes:
            return obs, reward, terminated, truncated, {**info, "inner_episodes": self._done}
        obs, _ = self.env.reset()
        return obs, reward, False, False, info


class MultiBinaryAsDiscrete(gym.ActionWrapper):
    """A ``MultiBinary(n)`` env seen through ``Discrete(2**n)``: action k sets bit i to ``(k >> i) & 1``."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        space = env.action_space
        if not isinstance(space, gym.spaces.MultiBinary) or np.ndim(space.n) != 0:
            raise ValueError(f"MultiBinaryAsDiscrete needs a flat MultiBinary action space, got {space}")
        self.n_bits = int(space.n)
        self.action_space = gym.spaces.Discrete(2**self.n_bits)

    def action(self, action):
        return bits(np.asarray(action), self.n_bits)


def bits(index: np.ndarray, n_bits: int) -> np.ndarray:
    """Discrete indices (any shape) -> their ``n_bits`` binary digits, lowest first, as int8 (shape + (n_bits,))."""
    index = np.asarray(index, dtype=np.int64)
    if ((index < 0) | (index >= 2**n_bits)).any():
        raise ValueError(f"actions must be in 0..{2**n_bits - 1}, got {index[(index < 0) | (index >= 2**n_bits)]}")
    return ((index[..., None] >> np.arange(n_bits)) & 1).astype(np.int8)


class GroupEpisodesByTask(gym.Wrapper):
    """Plays tasks (lists of :class:`Episode`) episode after episode.

    Each ``reset`` starts the next episode with its own seed and parameters;
    ``info["task_start"]`` is True only on the first observation of a task, where
    a policy zeroes its memory. ``info["task"]`` and ``info["episode"]`` give the
    indices. Resetting after the last episode raises ``RuntimeError``.
    """

    def __init__(self, env: gym.Env, tasks: Sequence[Sequence[Episode]]):
        super().__init__(env)
        if not tasks or any(len(t) == 0 for t in tasks):
            raise ValueError("tasks must be a non-empty list of non-empty episode lists")
        self._order = [(ti, ei) for ti, t in enumerate(tasks) for ei in range(len(t))]
        self._tasks = tasks
        self._next = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if self._next >= len(self._order):
            raise RuntimeError(f"all {len(self._tasks)} tasks have been played")
        ti, ei = self._order[self._next]
        self._next += 1
        ep = self._tasks[ti][ei]
        obs, info = self.env.reset(seed=ep.seed, options={**reset_options(options), "params": dict(ep.params)})
        return obs, {**info, "task_start": ei == 0, "task": ti, "episode": ei}


@dataclass
class EpisodeSchedule:
    """Per sub-env queues of episodes as arrays (the vector form of a task list).

    ``params[s, e]`` and ``seeds[s, e]`` are episode e of slot s, ``task[s, e]`` its
    task id (a slot may play several tasks in turn); slot s plays ``n_episodes[s]``.
    ``given[s, e, j]`` says whether parameter j is set (False: the env's nominal value);
    every given value goes to the env, which refuses non-finite ones. ``options[name][s, e]``
    are further per-episode reset options passed to the env as arrays (e.g. ``track``).
    """

    names: tuple[str, ...]
    params: np.ndarray  # (slots, episodes, len(names)) float64
    seeds: np.ndarray  # (slots, episodes) int64
    task: np.ndarray  # (slots, episodes) int64
    n_episodes: np.ndarray = field(default=None)  # (slots,) int64
    given: np.ndarray = field(default=None)  # (slots, episodes, len(names)) bool; default: all set
    options: dict[str, np.ndarray] = field(default_factory=dict)  # name -> (slots, episodes)

    def __post_init__(self):
        s, e = self.seeds.shape
        if self.params.shape != (s, e, len(self.names)) or self.task.shape != (s, e):
            raise ValueError(
                f"inconsistent schedule shapes: params {self.params.shape}, "
                f"seeds {self.seeds.shape}, task {self.task.shape}, names {self.names}"
            )
        if self.n_episodes is None:
            self.n_episodes = np.full(s, e, dtype=np.int64)
        if self.given is None:
            self.given = np.ones(self.params.shape, dtype=bool)
        elif self.given.shape != self.params.shape:
            raise ValueError(f"given has shape {self.given.shape}, params {self.params.shape}")
        for name, value in self.options.items():
            if np.shape(value) != (s, e):
                raise ValueError(f"option {name!r} has shape {np.shape(value)}, expected {(s, e)}")

    @classmethod
    def from_tasks(cls, slots: Sequence[Sequence[Sequence[Episode]]], names: Sequence[str]) -> EpisodeSchedule:
        """Build from, per slot, a list of tasks (lists of episodes); parameters an episode omits stay nominal."""
        flat = [[(ti, ep) for ti, task in enumerate(tasks) for ep in task] for tasks in slots]
        e = max(len(f) for f in flat)
        params = np.zeros((len(slots), e, len(names)))
        given = np.zeros(params.shape, dtype=bool)
        seeds = np.zeros((len(slots), e), dtype=np.int64)
        task = np.zeros((len(slots), e), dtype=np.int64)
        for s, eps in enumerate(flat):
            for j, (ti, ep) in enumerate(eps):
                unknown = set(ep.params) - set(names)
                if unknown:
                    raise ValueError(f"unknown parameter(s) {sorted(unknown)}; known: {list(names)}")
                params[s, j] = [ep.params.get(n, 0.0) for n in names]
                given[s, j] = [n in ep.params for n in names]
                seeds[s, j] = ep.seed if ep.seed is not None else 0
                task[s, j] = ti
        return cls(tuple(names), params, seeds, task, np.array([len(f) for f in flat], dtype=np.int64), given)


STEP_STAT = re.compile(r"^(mean|mean_abs|mean_sq|max_abs):(obs|action)\[(\d{1,4})\]$")


def parse_step_stat(source: str) -> tuple[str, str, int] | None:
    """``"REDUCE:FIELD[I]"`` (e.g. ``"mean_abs:obs[5]"``: the mean over an episode's steps of |observation 5| after
    each step) as (reduce, field, index), or None for a string of another form. REDUCE: mean, mean_abs, mean_sq,
    max_abs; FIELD: obs (after the step) or action (as the env took it)."""
    m = STEP_STAT.match(source) if isinstance(source, str) else None
    return (m.group(1), m.group(2), int(m.group(3))) if m else None


class _DriveEpisodes(VectorWrapper):
    """Base of the vector wrappers: resets finished sub-envs itself (SAME_STEP).

    ``step_stats``: sources of the form ``"REDUCE:FIELD[I]"`` (:func:`parse_step_stat`), each an episode statistic
    kept by the wrapper, its running value in ``info[source]`` (so in ``final_info`` at an episode's end)."""

    def __init__(self, env: VectorEnv, step_stats: Sequence[str] = ()):
        super().__init__(env)
        if env.metadata.get("autoreset_mode") != AutoresetMode.DISABLED:
            raise ValueError(
                "this wrapper resets sub-envs itself: make the vector env with "
                "autoreset_mode=AutoresetMode.DISABLED (a make_vec keyword)"
            )
        self.metadata = {**env.metadata, "autoreset_mode": AutoresetMode.SAME_STEP}
        n = self.num_envs
        self.active = np.ones(n, dtype=bool)
        self._return = np.zeros(n)
        self._length = np.zeros(n, dtype=np.int64)
        self._stats = [(src, *_checked_stat(src, env)) for src in dict.fromkeys(step_stats)]
        self._stat = np.zeros((n, len(self._stats)))

    def _next_episodes(self, mask: np.ndarray) -> tuple[list[int | None] | None, dict[str, np.ndarray], dict]:
        raise NotImplementedError

    def reset(self, *, seed=None, options: dict[str, Any] | None = None):
        mask = np.ones(self.num_envs, dtype=bool)
        self.active[:] = True
        self._return[:] = 0.0
        self._length[:] = 0
        self._stat[:] = 0.0
        obs, info = self._start(mask, seed, options)
        return obs, {**info, **self._stat_info()}

    def _start(self, mask: np.ndarray, seed=None, options=None):
        seeds, params, extra = self._next_episodes(mask)
        mask = mask & self.active  # a sub-env with nothing left to play stays finished (and costs nothing)
        obs, info = self.env.reset(
            seed=seeds if seeds is not None else seed,
            options={**reset_options(options), **self._episode_options(), "params": params, "reset_mask": mask},
        )
        return obs, {**info, **extra, "episode_start": mask}

    def _episode_options(self) -> dict:
        return {}

    def step(self, actions):
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        rewards = np.where(self.active, rewards, 0.0)
        self._return += rewards
        self._length += self.active
        if self._stats:
            self._add_stats(obs, actions)
        done = (terminated | truncated) & self.active
        info = {
            **info,
            "episode_done": done,
            "episode_return": self._return.copy(),
            "episode_length": self._length.copy(),
            **self._stat_info(),
        }
        self._return[done] = 0.0
        self._length[done] = 0
        self._stat[done] = 0.0
        if done.any():
            info["final_obs"] = obs.copy()
            info["final_info"] = info.copy()
            new_obs, new_info = self._start(done)
            obs = np.where(done[:, None], new_obs, obs)
            info.update(new_info)
        else:
            info.update(self._no_start())
        return obs, rewards, terminated, truncated, info

    def _no_start(self) -> dict:
        return {"episode_start": np.zeros(self.num_envs, dtype=bool)}

    def _add_stats(self, obs: np.ndarray, actions) -> None:
        fields = {"obs": np.asarray(obs, dtype=np.float64), "action": np.asarray(actions, dtype=np.float64)}
        for j, (_, reduce, part, index) in enumerate(self._stats):
            x = fields[part].reshape(self.num_envs, -1)[:, index]
            x = x if reduce == "mean" else x * x if reduce == "mean_sq" else np.abs(x)
            if reduce == "max_abs":
                self._stat[:, j] = np.where(self.active, np.maximum(self._stat[:, j], x), self._stat[:, j])
            else:
                self._stat[:, j] += np.where(self.active, x, 0.0)

    def _stat_info(self) -> dict[str, np.ndarray]:
        steps = np.maximum(self._length, 1)
        return {
            src: self._stat[:, j].copy() if reduce == "max_abs" else self._stat[:, j] / steps
            for j, (src, reduce, _, _) in enumerate(self._stats)
        }

    def run_compiled(self, runner: CompiledRunner, obs: np.ndarray) -> np.ndarray | None:
        """Step the env with a compiled policy for as long as no episode can end (all but the last step before
        the first end), when the env offers a compiled step (its unwrapped env is an
        :class:`envs.compiled.CompiledEnv`); returns the new observations, or None when it offers none (then
        nothing happened).

        ``runner`` (an :class:`envs.compiled.CompiledRunner`) plays k steps from ``obs``, adding each step's
        reward of the active sub-envs to ``returns`` as :meth:`step` does. The next :meth:`step` is an ordinary
        one, which ends the episodes."""
        env = self.env.unwrapped
        offer = env.compiled() if isinstance(env, CompiledEnv) and not self._stats else None  # stats: step by step
        if offer is None or offer.steps < 2:
            return None
        k = runner(offer.steps - 1, offer, np.ascontiguousarray(obs, dtype=np.float32), self._return, self.active)
        self._length += k * self.active
        return offer.state[OBS].copy()


class PerturbParametersVector(_DriveEpisodes):
    """Vector form of :class:`PerturbParameters`: every sub-env's new episode draws its own parameters."""

    def __init__(
        self,
        env: VectorEnv,
        schedule: Sequence[Params] | None = None,
        sampler: Sampler | None = None,
        seed: int | None = None,
    ):
        super().__init__(env)
        self._source = _param_source(schedule, sampler)
        self._rng = np.random.default_rng(seed)

    def _next_episodes(self, mask):
        drawn = [self._source(self._rng) if m else {} for m in mask]
        names = sorted({k for d in drawn for k in d})
        params = {k: np.array([float(d.get(k, 0.0)) for d in drawn]) for k in names}
        given = {k: np.array([k in d for d in drawn]) for k in names}
        return None, _fill_nominal(self.env, params, given), {}


class GroupEpisodesByTaskVector(_DriveEpisodes):
    """Vector form of :class:`GroupEpisodesByTask`: sub-env s plays slot s of an :class:`EpisodeSchedule`.

    ``info["task_start"]`` (bool per sub-env) marks the first observation of each
    task, ``info["episode_start"]`` that of each episode; a sub-env that has played all its episodes becomes inactive
    (``self.active`` False, rewards 0) until the next ``reset``; ``all_done`` says
    when every sub-env is finished. Episode ends carry ``episode_done``,
    ``episode_return``, ``episode_length`` and ``final_info``; ``info["task"]`` and
    ``info["episode"]`` index the episode each sub-env is now playing.
    """

    def __init__(self, env: VectorEnv, schedule: EpisodeSchedule, step_stats: Sequence[str] = ()):
        super().__init__(env, step_stats)
        if schedule.seeds.shape[0] != self.num_envs:
            raise ValueError(f"schedule has {schedule.seeds.shape[0]} slots for {self.num_envs} sub-envs")
        self.schedule = schedule
        self.cursor = np.full(self.num_envs, -1, dtype=np.int64)
        self._none = np.zeros(self.num_envs, dtype=bool)  # "no start this step", shared read-only
        self._none.flags.writeable = False

    @property
    def all_done(self) -> bool:
        """True once every sub-env has played all its episodes."""
        return not self.active.any()

    def reset(self, *, seed=None, options=None):
        self.cursor[:] = -1
        return super().reset(seed=seed, options=options)

    def _next_episodes(self, mask):
        sch = self.schedule
        self.cursor[mask] += 1
        finished = mask & (self.cursor >= sch.n_episodes)
        self.active &= ~finished
        rows = np.arange(self.num_envs)
        e = np.minimum(self.cursor, sch.seeds.shape[1] - 1)
        task = sch.task[rows, e]
        prev = sch.task[rows, np.maximum(e - 1, 0)]
        start = mask & self.active & ((self.cursor == 0) | (task != prev))
        values, given_ = sch.params[rows, e], sch.given[rows, e]  # (sub-env, parameter)
        params = {n: values[:, j] for j, n in enumerate(sch.names)}
        given = {n: given_[:, j] for j, n in enumerate(sch.names)}
        seeds = sch.seeds[rows, e].astype(np.int64, copy=False).tolist()  # Python ints
        return (
            seeds,
            _fill_nominal(self.env, params, given),
            {"task_start": start, "task": task, "episode": e.copy(), "active": self.active.copy()},
        )

    def _episode_options(self) -> dict:
        if not self.schedule.options:
            return {}
        rows, e = np.arange(self.num_envs), np.clip(self.cursor, 0, self.schedule.seeds.shape[1] - 1)
        return {k: v[rows, e] for k, v in self.schedule.options.items()}

    def _no_start(self):
        return {"task_start": self._none, "active": self.active.copy(), "episode_start": self._none}


def _checked_stat(source: str, env: VectorEnv) -> tuple[str, str, int]:
    """A step statistic's (reduce, field, index), checked against the env's spaces."""
    parsed = parse_step_stat(source)
    if parsed is None:
        raise ValueError(f"step statistic {source!r}: expected REDUCE:FIELD[I] (e.g. mean_abs:obs[0])")
    reduce, field, index = parsed
    space = env.single_observation_space if field == "obs" else env.single_action_space
    size = int(np.prod(space.shape)) if space.shape else 1
    if index >= size:
        raise ValueError(f"step statistic {source!r}: {field} has {size} entries (0..{size - 1})")
    return parsed


def _fill_nominal(env: VectorEnv, params: dict[str, np.ndarray], given: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Parameters not given take the env's nominal value; given ones pass unchanged (the env refuses a NaN)."""
    specs = getattr(env.unwrapped, "parameter_specs", None)
    if specs is None:
        raise TypeError(f"{env.unwrapped} declares no parameter_specs; it cannot be perturbed")
    unknown = sorted(set(params) - set(specs))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown}; known: {sorted(specs)}")
    return {k: np.where(given[k], v, specs[k].nominal) for k, v in params.items()}
