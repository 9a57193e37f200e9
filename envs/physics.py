"""Physics set per episode on any Gymnasium env whose physics are attributes of its unwrapped env.

Gymnasium's classic-control envs keep their physics as plain attributes (CartPole's ``gravity``,
``masscart``, ``masspole``, ``length``, ``force_mag``; Pendulum's ``g``, ``m``, ``l``; Acrobot's
``LINK_MASS_1`` ...). :class:`AttributeParameters` makes such an env take its physics from
``reset(options={"params": {...}})`` as the envs of this package do: unknown names and values outside
their physical range are refused, a name missing from ``params`` gets its nominal value (the one the
env had when it was wrapped). :class:`ParameterVectorEnv` plays N of them as one batched env with the
package's batched protocol (per-sub-env ``params`` arrays and ``reset_mask``), for a domain that has
no batched env of its own::

    >>> import gymnasium
    >>> from envs.physics import AttributeParameters
    >>> env = AttributeParameters(gymnasium.make("CartPole-v1"), {"gravity": (0.1, 100.0)})
    >>> _ = env.reset(seed=0, options={"params": {"gravity": 12.0}})
    >>> env.unwrapped.gravity
    12.0

An env that computes quantities from its parameters once, in ``__init__``, must compute them again
after they change. Gymnasium's CartPole does (``total_mass``, ``polemass_length``): the wrapper
recomputes them. An env of your own can define a method ``derive_parameters()``; the wrapper calls it
after setting the attributes and before the env's own ``reset``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleEnv
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from envs.parameters import (
    ParameterSpec,
    check_num_envs,
    resolve_params,
    single_reset_params,
    vector_autoreset_mode,
    vector_reset_args,
)


def _cartpole_derived(env: CartPoleEnv) -> None:
    """CartPole's two quantities that ``__init__`` computes from the masses and the length."""
    env.total_mass = env.masspole + env.masscart
    env.polemass_length = env.masspole * env.length


# envs of Gymnasium that derive quantities from their parameters in __init__ (subclasses included)
DERIVED: dict[type, Callable[[Any], None]] = {CartPoleEnv: _cartpole_derived}


def derive_function(unwrapped: gym.Env) -> Callable[[Any], None] | None:
    """What recomputes ``unwrapped``'s derived quantities after its parameters changed (None: nothing to do)."""
    own = getattr(unwrapped, "derive_parameters", None)
    if callable(own):
        return lambda env: env.derive_parameters()
    for cls, fn in DERIVED.items():
        if isinstance(unwrapped, cls):
            return fn
    return None


def attribute_specs(
    unwrapped: gym.Env,
    bounds: Mapping[str, Sequence[float]],
    docs: Mapping[str, str] | None = None,
    attributes: Mapping[str, str] | None = None,
) -> dict[str, ParameterSpec]:
    """The parameter specs of the attributes ``bounds`` names: nominal = the attribute's current value.
    ``attributes``: parameter name -> the attribute it sets, where the two differ.

    Raises:
        ValueError: an attribute the env does not have, one that is not a real number, bounds that are not
            ``[low, high]`` with low <= high, or a current value outside them (each naming the parameter).
    """
    specs, cls = {}, type(unwrapped).__name__
    for name, b in bounds.items():
        attr = (attributes or {}).get(name, name)
        if not isinstance(attr, str) or not attr.isidentifier() or attr.startswith("_"):
            raise ValueError(f"parameter {str(name)[:60]!r}: {str(attr)[:60]!r} is not a public attribute name")
        if not hasattr(unwrapped, attr):
            public = _numeric_attributes(unwrapped)
            raise ValueError(f"parameter {name!r}: {cls} has no attribute {attr!r}; its numeric attributes: {public}")
        value = getattr(unwrapped, attr)
        if not _is_number(value):
            raise ValueError(f"parameter {name!r}: {cls}.{attr} is {type(value).__name__}, not a real number")
        try:
            lo, hi = (float(v) for v in b)
        except (TypeError, ValueError):
            raise ValueError(f"parameter {name!r}: bounds must be [low, high], got {b!r}") from None
        if math.isnan(lo) or math.isnan(hi) or lo > hi:
            raise ValueError(f"parameter {name!r}: bounds must be [low, high] with low <= high, got {b!r}")
        if not lo <= float(value) <= hi:
            raise ValueError(f"parameter {name!r}: {cls}.{attr} = {value} is outside its bounds [{lo}, {hi}]")
        specs[name] = ParameterSpec(float(value), (lo, hi), (docs or {}).get(name, f"{cls}.{attr}"))
    if not specs:
        raise ValueError("no parameters named: give each attribute with its [low, high] bounds")
    return specs


def _numeric_attributes(obj: Any) -> list[str]:
    """The public attributes of ``obj`` (its own and its class's) that hold real numbers."""
    import inspect

    out = []
    for k in dir(obj):
        if not k.startswith("_"):
            try:
                value = inspect.getattr_static(obj, k)
            except AttributeError:
                continue
            if _is_number(value):
                out.append(k)
    return out


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


class AttributeParameters(gym.Wrapper):
    """Sets the env's physical attributes per episode from ``reset(options={"params": {...}})``.

    Args:
        env: any Gymnasium env whose physics are attributes of ``env.unwrapped``.
        bounds: parameter name -> [low, high], its physically meaningful range (values outside are refused).
        docs: parameter name -> a note (units, meaning) for the error messages.
        attributes: parameter name -> the attribute it sets, where the two differ (default: the same name).
    """

    def __init__(
        self,
        env: gym.Env,
        bounds: Mapping[str, Sequence[float]],
        docs: Mapping[str, str] | None = None,
        attributes: Mapping[str, str] | None = None,
    ):
        super().__init__(env)
        self.parameter_specs = attribute_specs(env.unwrapped, bounds, docs, attributes)
        self.attributes = {k: (attributes or {}).get(k, k) for k in self.parameter_specs}
        self._derive = derive_function(env.unwrapped)
        self.params: dict[str, float] = {k: s.nominal for k, s in self.parameter_specs.items()}

    def set_parameters(self, params: Mapping[str, Any] | None) -> None:
        """Set every parameter: the given ones, the others at their nominal values (checked first, all at once)."""
        values = resolve_params(self.parameter_specs, params, 1)
        u = self.env.unwrapped
        for name, v in values.items():
            setattr(u, self.attributes[name], float(v[0]))
        if self._derive is not None:
            self._derive(u)
        self.params = {k: float(v[0]) for k, v in values.items()}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self.set_parameters(single_reset_params(options))
        return self.env.reset(seed=seed)


class ParameterVectorEnv(VectorEnv):
    """N single envs that take their physics per episode, as one batched env of this package's protocol.

    ``reset(seed=..., options={"params": {name: scalar or (N,) array}, "reset_mask": (N,) bools})`` resets the
    sub-envs of the mask, each with its own parameters and seed. ``autoreset_mode``: NEXT_STEP (a finished
    sub-env starts again on the next step, at nominal parameters) or DISABLED (finished sub-envs stay frozen,
    reward 0, until the caller resets them). ``info`` holds each key the sub-envs' infos hold, stacked over
    sub-envs (0 where a sub-env's info lacks it). This is the general form: it steps the sub-envs one after
    the other. A domain with a batched env of its own (a ``vector_entry_point``) runs that one instead.

    Args:
        make_env: makes one single env whose unwrapped env has the attributes (it is wrapped here).
        num_envs: N.
        bounds: as for :class:`AttributeParameters`; None when the made env already takes ``params`` and
            declares ``parameter_specs`` itself.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        make_env: Callable[[], gym.Env],
        num_envs: int,
        bounds: Mapping[str, Sequence[float]] | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        attributes: Mapping[str, str] | None = None,
    ):
        self.num_envs = n = check_num_envs(num_envs)
        self.metadata = {**self.metadata, "autoreset_mode": vector_autoreset_mode(autoreset_mode)}
        self.envs = []
        for _ in range(n):
            env = make_env()
            self.envs.append(AttributeParameters(env, bounds, attributes=attributes) if bounds is not None else env)
        specs = self.envs[0].get_wrapper_attr("parameter_specs")
        self.parameter_specs = dict(specs)
        self.single_observation_space = self.envs[0].observation_space
        self.single_action_space = self.envs[0].action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.render_mode = None
        self._obs = np.zeros((n, *self.single_observation_space.shape), dtype=self.single_observation_space.dtype)
        self._done = np.zeros(n, dtype=bool)
        self._infos: list[dict] = [{} for _ in range(n)]
        self._started = False

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        mask, seeds, params = vector_reset_args(self.parameter_specs, self.num_envs, seed, options)
        for i in np.flatnonzero(mask).tolist():
            obs, self._infos[i] = self.envs[i].reset(
                seed=seeds[i], options={"params": {k: float(v[i]) for k, v in params.items()}}
            )
            self._obs[i] = obs
        self._done[mask] = False
        self._started = True
        return self._obs.copy(), self._info()

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        rewards = np.zeros(n)
        terminated, truncated = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        restart = self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        for i in range(n):
            if self._done[i]:
                if not restart:
                    continue
                self._obs[i], self._infos[i] = self.envs[i].reset(options={"params": {}})
                self._done[i] = False
                continue
            obs, r, term, trunc, self._infos[i] = self.envs[i].step(actions[i])
            self._obs[i], rewards[i], terminated[i], truncated[i] = obs, r, term, trunc
            self._done[i] = term or trunc
        return self._obs.copy(), rewards, terminated, truncated, self._info()

    def _info(self) -> dict[str, np.ndarray]:
        keys = sorted({k for info in self._infos for k, v in info.items() if np.ndim(v) == 0 and _is_number(v)})
        return {k: np.array([float(info.get(k, 0.0)) for info in self._infos]) for k in keys}

    def close_extras(self, **kwargs):
        for env in self.envs:
            env.close()


def make_vec(
    env_id: str,
    num_envs: int,
    bounds: Mapping[str, Sequence[float]] | None = None,
    autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    attributes: Mapping[str, str] | None = None,
    **kwargs: Any,
) -> VectorEnv:
    """A batched env of ``env_id`` with per-sub-env physics: the id's own batched env (its
    ``vector_entry_point``) when it has one and takes its parameters itself (``bounds`` None), else a
    :class:`ParameterVectorEnv` of its single envs (with ``bounds``: attributes set by the wrapper)."""
    spec = gym.spec(env_id)
    if bounds is None and spec.vector_entry_point is not None:
        return gym.make_vec(
            env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", autoreset_mode=autoreset_mode, **kwargs
        )
    return ParameterVectorEnv(lambda: gym.make(env_id, **kwargs), num_envs, bounds, autoreset_mode, attributes)


def make(
    env_id: str,
    bounds: Mapping[str, Sequence[float]] | None = None,
    attributes: Mapping[str, str] | None = None,
    **kwargs: Any,
) -> gym.Env:
    """One env of ``env_id`` that takes its physics from ``reset(options={"params": ...})``: wrapped in
    :class:`AttributeParameters` when ``bounds`` are given (an env that does not declare its parameters)."""
    env = gym.make(env_id, **kwargs)
    return AttributeParameters(env, bounds, attributes=attributes) if bounds is not None else env


def seeded_generators(n: int) -> list[np.random.Generator | int | None]:
    """Per-sub-env generator slots of a batched env: None (not seeded yet), a seed, or the generator."""
    return [None] * n


def draw(rngs: list, i: int, seed: int | None, fn: Callable[[np.random.Generator], np.ndarray]) -> np.ndarray:
    """Sub-env i's reset draw, as its single env draws it: ``np_random(seed)`` after a seeded reset (its
    generator then continues from there), else the generator where it stands (made from the OS's entropy
    the first time)."""
    if seed is not None:
        rngs[i] = seeding.np_random(seed)[0]
    elif rngs[i] is None:
        rngs[i] = seeding.np_random(None)[0]
    return fn(rngs[i])
