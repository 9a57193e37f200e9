"""A domain: its typed config (conf/domain/*.yaml) plus what its env says about itself, and task sampling.

The env supplies what it knows (observation size, action space, nominal values and
physical bounds of its parameters, episode limit); the YAML supplies what is a
choice of the experiment (ranges, objectives, rules). Objectives have a natural
sense everywhere outside the optimizer; :meth:`Domain.to_min` and
:meth:`Domain.from_min` are the one conversion each way.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, field
from enum import Enum

import gymnasium
import numpy as np
import torch
from gymnasium import spaces

import envs  # noqa: F401  (registers the ids)
from cskill.checks import domain_errors
from cskill.config import ConfigError, DomainConfig, Op, Sampling, Selection, Sense, domain_source
from envs.wrappers import parse_step_stat

# the episode tables' own columns: a parameter or a metric may not be named so
RESERVED = ("individual", "task", "episode", "f0", "f1", "length", "seed", "role", "network")
_OPS = {Op["<="]: operator.le, Op[">="]: operator.ge, Op["<"]: operator.lt, Op[">"]: operator.gt}


def mean_scores(table: dict[str, np.ndarray], n: int, by: str = "individual", columns=("f0", "f1")) -> np.ndarray:
    """Mean of each column for each ``by`` index 0..n-1 over its episodes: (n, len(columns)), natural sense."""
    count = np.bincount(table[by], minlength=n)
    if (count == 0).any():
        raise ValueError(f"{by} {np.flatnonzero(count == 0)[:5].tolist()} have no episodes")
    return np.stack([np.bincount(table[by], table[c], minlength=n) / count for c in columns], axis=1)


def _declared_specs(env) -> dict:
    """The parameters an env declares (``parameter_specs`` on the env or one of its wrappers), or {}."""
    try:
        return env.get_wrapper_attr("parameter_specs") or {}
    except AttributeError:
        return {}


class ActionMap(Enum):
    """How tanh outputs become env actions, fixed by the env's action space."""

    threshold = "threshold"  # MultiBinary(n): output i > 0 fires
    argmax = "argmax"  # Discrete(n): the largest output
    tanh = "tanh"  # Box(n): the outputs themselves ([-1, 1]), or mapped linearly onto the Box's bounds


@dataclass
class TaskSet:
    """Episodes every individual plays: ``params[t, e]`` (names order) and ``seeds[t, e]``."""

    names: tuple[str, ...]
    params: np.ndarray  # (tasks, episodes, names) float64
    seeds: np.ndarray  # (tasks, episodes) int64
    options: dict[str, np.ndarray] = field(default_factory=dict)  # reset options per episode, (tasks, episodes) str

    @property
    def n_tasks(self) -> int:
        return self.seeds.shape[0]

    @property
    def n_episodes(self) -> int:
        return self.seeds.size

    def select(self, start: int, stop: int) -> TaskSet:
        """Tasks start..stop-1."""
        return TaskSet(
            self.names,
            self.params[start:stop],
            self.seeds[start:stop],
            {k: v[start:stop] for k, v in self.options.items()},
        )

    def take(self, idx: np.ndarray) -> TaskSet:
        """The tasks ``idx``, in that order."""
        return TaskSet(self.names, self.params[idx], self.seeds[idx], {k: v[idx] for k, v in self.options.items()})

    @staticmethod
    def concat(parts: list[TaskSet]) -> TaskSet:
        """Task sets one after the other."""
        return TaskSet(
            parts[0].names,
            np.concatenate([p.params for p in parts]),
            np.concatenate([p.seeds for p in parts]),
            {k: np.concatenate([p.options[k] for p in parts]) for k in parts[0].options},
        )


class Domain:
    """One domain: typed config, the env's facts, tasks, action mapping, objective senses and rules."""

    act_scale: tuple[np.ndarray, np.ndarray] | None = None  # a Box other than [-1, 1]: (low, half its width)

    def __init__(self, cfg: DomainConfig):
        errors = domain_errors(cfg, "")
        if errors:
            raise ConfigError(f"{domain_source(cfg.name)}: domain {cfg.name!r}: " + "; ".join(errors))
        self.cfg, self.name, self.env_id = cfg, cfg.name, cfg.env_id
        taken = sorted(set(cfg.parameters) & (set(RESERVED) | {m.name for m in cfg.metrics}))
        if taken:
            raise ConfigError(
                f"{domain_source(cfg.name)}: domain.parameters.{taken[0]}: {taken[0]!r} names a column of the "
                f"episode tables already (reserved: {', '.join(RESERVED)}, and the metrics); name the parameter "
                "otherwise and set its attribute: NAME"
            )
        try:
            self._read_env()
        except ConfigError as err:  # the file it comes from, then the key
            raise ConfigError(f"{domain_source(cfg.name)}: {err}") from None
        self.names = tuple(self.specs)
        self.objectives = list(cfg.objectives)
        self.obj_names = [o.name for o in self.objectives]
        self.metric_names = [m.name for m in cfg.metrics]
        self.sign = np.array([1.0 if o.sense is Sense.min else -1.0 for o in self.objectives])
        sources = [o.source for o in self.objectives] + [m.source for m in cfg.metrics]
        self.step_stats = tuple(dict.fromkeys(s for s in sources if parse_step_stat(s) is not None))
        self.variants = {k: list(v) for k, v in cfg.episode_variants.items()}
        self.n_variants = len(next(iter(self.variants.values()))) if self.variants else 1
        try:
            self._check_parameters()
        except ConfigError as err:
            raise ConfigError(f"{domain_source(cfg.name)}: {err}") from None

    def _read_env(self) -> None:
        try:
            spec = gymnasium.spec(self.env_id)
        except gymnasium.error.Error as err:
            raise ConfigError(f"domain {self.name!r}: unknown env id {self.env_id!r} ({err})") from err
        if "render_mode" in self.cfg.env_kwargs:
            raise ConfigError(
                f"domain.env_kwargs.render_mode: cskill plays {self.env_id} without rendering; envs.record renders"
            )
        try:
            env = gymnasium.make(self.env_id, **self.cfg.env_kwargs)
        except (TypeError, ValueError) as err:  # an argument the env does not take, or a value it refuses
            first = str(err).splitlines()[0] if str(err) else type(err).__name__
            raise ConfigError(
                f"domain.env_kwargs {dict(self.cfg.env_kwargs)!r}: {self.env_id} refuses them ({first[:160]})"
            ) from None
        try:
            obs, act = env.observation_space, env.action_space
            self.specs = dict(_declared_specs(env))
            self.bounds = self._attribute_bounds(env)
            if self.bounds is not None:
                self.specs = self._attribute_specs(env)
        finally:
            env.close()
        if not isinstance(obs, spaces.Box) or len(obs.shape) != 1:
            raise ConfigError(f"{self.env_id}: cskill needs a flat Box observation space, got {obs}")
        self.n_obs = int(obs.shape[0])
        self.observation_space, self.action_space = obs, act  # the env's own, read once here
        if isinstance(act, spaces.MultiBinary) and np.ndim(act.n) == 0:
            self.action, self.n_act = ActionMap.threshold, int(act.n)
        elif isinstance(act, spaces.Discrete):
            self.action, self.n_act = ActionMap.argmax, int(act.n)
        elif isinstance(act, spaces.Box) and len(act.shape) == 1:
            self.action, self.n_act = ActionMap.tanh, int(act.shape[0])
            low, high = np.asarray(act.low, dtype=np.float64), np.asarray(act.high, dtype=np.float64)
            if not (np.isfinite(low).all() and np.isfinite(high).all()):
                raise ConfigError(f"{self.env_id}: cskill maps tanh outputs onto a bounded Box, not {act}")
            if not ((low == -1.0).all() and (high == 1.0).all()):  # tanh's [-1, 1] onto the Box's bounds
                self.act_scale = (low.astype(np.float32), ((high - low) / 2).astype(np.float32))
        else:
            raise ConfigError(
                f"{self.env_id}: cskill maps tanh outputs to MultiBinary(n), Discrete(n) or a flat Box, not {act}"
            )
        sources = [("objectives", i, o.source) for i, o in enumerate(self.cfg.objectives)]
        for part, i, src in sources + [("metrics", i, m.source) for i, m in enumerate(self.cfg.metrics)]:
            stat = parse_step_stat(src)
            if stat is not None:
                space = obs if stat[1] == "obs" else act
                size = int(np.prod(space.shape)) if space.shape else 1
                if stat[2] >= size:
                    raise ConfigError(
                        f"domain.{part}[{i}].source: step statistic {src!r}: {stat[1]} has {size} entries "
                        f"(0..{size - 1})"
                    )
        if not self.specs:
            raise ConfigError(
                f"{self.env_id} declares no parameter_specs: give each of domain.parameters its physical range as "
                "bounds: [low, high] (the parameter is then the unwrapped env's attribute of that name)"
            )
        if not spec.max_episode_steps:
            raise ConfigError(
                f"{self.env_id} is registered without max_episode_steps; cskill needs the "
                "longest possible episode to bound its rollouts"
            )
        self.max_steps = int(spec.max_episode_steps)

    def _attribute_bounds(self, env) -> dict[str, tuple[float, float]] | None:
        """The parameters' ``bounds`` when the env's attributes are set by the wrapper (None: the env declares its
        own parameters, and no bounds may be given)."""
        given = {k: p.bounds for k, p in self.cfg.parameters.items() if p.bounds is not None}
        renamed = sorted(k for k, p in self.cfg.parameters.items() if p.attribute is not None)
        self.attributes = {k: p.attribute for k, p in self.cfg.parameters.items() if p.attribute is not None}
        if self.specs and renamed:
            raise ConfigError(
                f"domain.parameters.{renamed[0]}.attribute: {self.env_id} declares its parameters itself; remove it"
            )
        if self.specs:
            if given:
                raise ConfigError(
                    f"domain.parameters.{sorted(given)[0]}.bounds: {self.env_id} declares its parameters' physical "
                    "ranges itself; remove bounds"
                )
            return None
        missing = sorted(set(self.cfg.parameters) - set(given))
        if given and missing:
            raise ConfigError(
                f"domain.parameters.{missing[0]}.bounds: missing; {self.env_id} declares no parameters, so each "
                "needs its physical range [low, high]"
            )
        return {k: tuple(v) for k, v in given.items()} if given else None

    def _attribute_specs(self, env) -> dict:
        from envs.physics import attribute_specs

        try:
            return attribute_specs(env.unwrapped, self.bounds, attributes=self.attributes)
        except ValueError as err:
            name = str(err).split("'")[1] if str(err).startswith("parameter '") else ""
            raise ConfigError(
                f"domain.parameters.{name}.bounds: {err}" if name else f"domain.parameters: {err}"
            ) from None

    def make_env(self, render_mode: str | None = None):
        """One env of the domain, taking its physics from ``reset(options={"params": ...})``."""
        from envs.physics import make

        kwargs = dict(self.cfg.env_kwargs)
        if render_mode is not None:
            kwargs["render_mode"] = render_mode
        return make(self.env_id, self.bounds, self.attributes or None, **kwargs)

    def make_vec(self, n: int, autoreset_mode=None):
        """The domain's batched env of n sub-envs (autoreset DISABLED unless said): its own batched env (the id's
        ``vector_entry_point``) when it has one, else N of its single envs stepped in turn."""
        from gymnasium.vector import AutoresetMode

        from envs.physics import make_vec

        mode = AutoresetMode.DISABLED if autoreset_mode is None else autoreset_mode
        return make_vec(self.env_id, n, self.bounds, mode, self.attributes or None, **self.cfg.env_kwargs)

    def check_env(self, seed: int = 0) -> None:
        """Refuse, before any training, an env that cannot play this domain as its file says: an ``info:KEY``
        source the env's info does not hold after a step, or a batched env (the id's ``vector_entry_point``) that
        disagrees with its single env on the first step (same seeds, parameters and actions). One line each,
        naming the domain's file and the key."""
        where = domain_source(self.name)
        env = self.make_env()
        try:
            env.action_space.seed(seed)
            env.reset(seed=seed, options={"params": {}})
            _, _, _, _, info = env.step(env.action_space.sample())
        finally:
            env.close()
        sources = [("objectives", i, o.source) for i, o in enumerate(self.objectives)]
        sources += [("metrics", i, m.source) for i, m in enumerate(self.cfg.metrics)]
        for part, i, src in sources:
            if src.startswith("info:") and src[5:] not in info:
                raise ConfigError(
                    f"{where}: domain.{part}[{i}].source {src!r}: {self.env_id}'s info has no {src[5:]!r} after a "
                    f"step (its keys: {sorted(info)[:12]})"
                )
        if self.bounds is None and gymnasium.spec(self.env_id).vector_entry_point is not None:
            self._check_batched(seed, where)

    def _check_batched(self, seed: int, where: str) -> None:
        high = {n: p.train[1] for n, p in self.cfg.parameters.items()}
        points = [{}, high]
        singles = [self.make_env() for _ in points]
        vec = self.make_vec(len(points))
        try:
            got = vec.reset(
                seed=[seed, seed + 1],
                options={"params": {n: np.array([self.specs[n].nominal, v]) for n, v in high.items()}},
            )[0]
            want = np.stack(
                [e.reset(seed=seed + i, options={"params": p})[0] for i, (e, p) in enumerate(zip(singles, points))]
            )
            space = singles[0].action_space
            space.seed(seed)
            actions = [space.sample() for _ in points]
            step = vec.step(np.stack([np.asarray(a) for a in actions]))
            ones = [e.step(a) for e, a in zip(singles, actions)]
        finally:
            vec.close()
            for e in singles:
                e.close()
        checks = [
            ("reset observation", got, want),
            ("step observation", step[0], np.stack([o[0] for o in ones])),
            ("step reward", step[1], np.array([o[1] for o in ones], dtype=np.float64)),
        ]
        for what, a, b in checks:
            a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
            if a.shape != b.shape or not np.allclose(a, b, rtol=1e-6, atol=1e-6):
                raise ConfigError(
                    f"{where}: domain.env_id {self.env_id!r}: its batched env (vector_entry_point) disagrees with its "
                    f"single env on the first step ({what}: {a.ravel()[:4].tolist()} vs {b.ravel()[:4].tolist()})"
                )

    def _check_parameters(self) -> None:
        given, known = set(self.cfg.parameters), set(self.specs)
        if given != known:
            raise ConfigError(f"domain {self.name!r}: parameters {sorted(given)} must be the env's {sorted(known)}")
        bad = []  # every parameter's problem, at once
        for name, p in self.cfg.parameters.items():
            lo, hi = self.specs[name].bounds
            if not lo <= p.general[0] <= p.train[0] <= self.specs[name].nominal <= p.train[1] <= p.general[1] <= hi:
                bad.append(
                    f"parameter {name!r} needs physical low {lo} <= general low <= train low <= nominal "
                    f"{self.specs[name].nominal} <= train high <= general high <= physical high {hi}; got "
                    f"train {p.train}, general {p.general} (domain.parameters.{name})"
                )
        if bad:
            raise ConfigError(f"domain {self.name!r}: " + "; ".join(bad))

    # ---------------------------------------------------------------- tasks
    def nominal(self) -> np.ndarray:
        """Nominal parameter vector (the env's)."""
        return np.array([self.specs[n].nominal for n in self.names], dtype=np.float64)

    def training_tasks(self, rng: np.random.Generator, sampling: Sampling = Sampling.per_episode) -> TaskSet:
        """``tasks_per_parameter`` tasks per parameter, it alone varied in its training range, the others nominal.

        ``per_episode`` (the paper): a fresh value for each of the task's episodes;
        ``per_task``: one value for all its episodes. Either way the episode seeds are
        shared by all tasks: episode e of every task has seed e of the generation.
        With ``episode_variants`` each drawn episode is played once per variant in a
        row (same value, same seed): episode d * V + v is draw d under variant v.
        """
        n, k, e = len(self.names), self.cfg.tasks_per_parameter, self.cfg.episodes_per_task
        params = np.tile(self.nominal(), (n * k, e, 1))
        for t in range(n * k):
            j = t // k
            lo, hi = self.cfg.parameters[self.names[j]].train
            params[t, :, j] = rng.uniform(lo, hi, size=e if sampling is Sampling.per_episode else None)
        seeds = np.tile(rng.integers(0, 2**31 - 1, size=e), (n * k, 1))
        return self._with_variants(TaskSet(self.names, params, seeds))

    def _with_variants(self, tasks: TaskSet) -> TaskSet:
        if not self.variants:
            return tasks
        v = self.n_variants
        options = {
            name: np.tile(np.array(values, dtype=str), (tasks.n_tasks, tasks.seeds.shape[1]))
            for name, values in self.variants.items()
        }
        return TaskSet(self.names, np.repeat(tasks.params, v, axis=1), np.repeat(tasks.seeds, v, axis=1), options)

    def scores(self, table, n: int) -> np.ndarray:
        """Natural-sense scores (n, 2) of individuals 0..n-1 from a training/validation table: the mean over
        drawn episodes of the sum over their variant plays (without variants: the mean over episodes)."""
        return mean_scores(table, n) * self.n_variants

    def validation_tasks(self, rng: np.random.Generator, episodes: int, sampling: Sampling) -> TaskSet:
        """Fresh training-range task sets, drawn as in training, until at least ``episodes`` episodes."""
        per_set = len(self.names) * self.cfg.tasks_per_parameter * self.cfg.episodes_per_task
        return TaskSet.concat([self.training_tasks(rng, sampling) for _ in range(-(-episodes // per_set))])

    def fixed_tasks(
        self, points: np.ndarray, episodes: int, seed: int, options: dict[str, str] | None = None
    ) -> TaskSet:
        """Tasks at given parameter points (rows), ``episodes`` seeded episodes each, all with ``options``."""
        rng = np.random.default_rng(seed)
        params = np.repeat(np.asarray(points, dtype=np.float64)[:, None, :], episodes, axis=1)
        opts = {k: np.full(params.shape[:2], v, dtype=np.array(v).dtype) for k, v in (options or {}).items()}
        return TaskSet(self.names, params, rng.integers(0, 2**31 - 1, size=params.shape[:2]), opts)

    # ------------------------------------------------------------- actions
    def map_actions(self, out: torch.Tensor | np.ndarray) -> np.ndarray:
        """Controller outputs (tanh) -> env actions, by the env's action space (threshold: a bool array)."""
        out = out.numpy() if isinstance(out, torch.Tensor) else np.asarray(out)
        if self.action is ActionMap.threshold:
            return out > 0
        if self.action is ActionMap.argmax:
            return out.argmax(-1)
        if self.act_scale is not None:
            low, half = self.act_scale
            return low + (out.astype(np.float32) + 1) * half
        return out.astype(np.float32)

    # ----------------------------------------------------------- objectives
    def to_min(self, scores: np.ndarray) -> np.ndarray:
        """Natural-sense scores (.., 2) -> pymoo's all-minimised form."""
        return scores * self.sign

    def from_min(self, F: np.ndarray) -> np.ndarray:
        """pymoo's minimised form -> natural-sense scores."""
        return F * self.sign

    def best(self, scores: np.ndarray, j: int) -> float:
        """The best value of objective j in its own sense."""
        col = scores[:, j]
        return float(col.min() if self.objectives[j].sense is Sense.min else col.max())

    def hv_ref(self) -> np.ndarray:
        """Hypervolume reference point in minimised form."""
        return self.to_min(np.array([o.hv_ref for o in self.objectives], dtype=np.float64))

    def rule_mask(self, scores: np.ndarray, rules) -> np.ndarray:
        """Which rows of natural-sense mean scores (P, 2) satisfy all rules (none: all True)."""
        ok = np.ones(len(scores), dtype=bool)
        for rule in rules:
            ok &= _OPS[rule.op](scores[:, self.obj_names.index(rule.objective)], rule.value)
        return ok

    def safe(self, scores: np.ndarray) -> np.ndarray:
        """Rows meeting the safety rule."""
        return self.rule_mask(scores, self.cfg.safety)

    def meets_stop(self, scores: np.ndarray) -> np.ndarray:
        """Rows meeting every condition of the stopping rule (none when the domain has no rule)."""
        if not self.cfg.stop:
            return np.zeros(len(scores), dtype=bool)
        return self.rule_mask(scores, self.cfg.stop)

    def select_final(self, scores: np.ndarray) -> int:
        """Index of the final network among rows of natural-sense scores (P, 2).

        ``best_performance_among_safe``: the best f1 among rows meeting the safety
        rule; when none does, the best f0 (ties: best f1). ``nearest_origin``: the
        row nearest the ideal point after pymoo's normalization of each objective to
        [0, 1] over the rows (what ``pymoo.mcdm.CompromiseProgramming`` means to do;
        its ``_do`` returns None in pymoo 0.6.2). ``weighted_squares``: the row with the
        smallest sum_j w_j f_j^2 of the raw minimised values (the driving code's
        f0^2 + 2 f1^2 with ``selection_weights: [1, 2]``).
        """
        F = self.to_min(scores)
        if self.cfg.selection is Selection.weighted_squares:
            return int(np.argmin((np.asarray(self.cfg.selection_weights) * F * F).sum(axis=1)))
        if self.cfg.selection is Selection.nearest_origin:
            from pymoo.util.normalization import normalize

            span = np.ptp(F, axis=0)
            N = normalize(F, xl=F.min(0), xu=F.min(0) + np.where(span > 0, span, 1.0))
            return int(np.argmin(np.linalg.norm(N, axis=1)))
        safe = np.flatnonzero(self.safe(scores))
        if len(safe):
            return int(safe[np.argmin(F[safe, 1])])
        return int(np.lexsort((F[:, 1], F[:, 0]))[0])
