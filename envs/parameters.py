"""Physical parameters of an environment: nominal values, physical ranges, validation."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode


@dataclass(frozen=True)
class ParameterSpec:
    """One physical parameter: its nominal value, the physically meaningful range, a note."""

    nominal: float
    bounds: tuple[float, float]
    doc: str = ""


def resolve_params(
    specs: Mapping[str, ParameterSpec], params: Mapping[str, Any] | None, n: int
) -> dict[str, np.ndarray]:
    """Check names and values and broadcast to arrays of length n (missing -> nominal).

    Raises:
        ValueError: an unknown name, a non-finite value or one outside the range,
            naming the parameter and its range.

    Example:
        >>> from envs.flappy_ball.sim import PARAMETERS
        >>> resolve_params(PARAMETERS, {"gravity": 0.5}, 2)["gravity"]
        array([0.5, 0.5])
    """
    params = dict(params or {})
    unknown = sorted(set(params) - set(specs))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown}; known: {sorted(specs)}")
    out = {}
    for name, spec in specs.items():
        value = np.array(params.get(name, spec.nominal), dtype=np.float64)  # a copy
        if value.shape != (n,):
            try:
                value = np.broadcast_to(value, (n,)).copy()
            except ValueError:
                raise ValueError(
                    f"parameter {name!r}: expected a scalar or {n} values, got shape {value.shape}"
                ) from None
        lo, hi = spec.bounds
        ok = (value >= lo) & (value <= hi)  # False for NaN
        if not (math.isfinite(lo) and math.isfinite(hi)):
            ok &= np.isfinite(value)
        if not ok.all():
            bad = ~ok
            raise ValueError(
                f"parameter {name!r} = {float(value[bad][0])} is outside its physical range [{lo}, {hi}] ({spec.doc})"
            )
        out[name] = value
    return out


def check_num_envs(num_envs: Any) -> int:
    """A batched env's ``num_envs``: a positive integer."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    return int(num_envs)


def reset_options(options: Any) -> dict[str, Any]:
    """``reset``'s options as a new dict: None or a mapping, else a ValueError that says so."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"reset options must be a dict (such as {{'params': {{...}}}}), got {type(options).__name__}")
    return dict(options)


def single_reset_params(options: Mapping[str, Any] | None) -> Mapping[str, Any] | None:
    """The ``params`` of a single env's ``reset`` options; any other key is refused (as the vector envs do)."""
    options = reset_options(options)
    params = options.pop("params", None)
    if options:
        raise ValueError(f"unknown reset options {sorted(options)}; known: params")
    return params


def vector_autoreset_mode(mode: AutoresetMode | str) -> AutoresetMode:
    """The batched envs' autoreset mode: NEXT_STEP (as a ``SyncVectorEnv``) or DISABLED."""
    mode = AutoresetMode(mode)
    if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED):
        raise ValueError(f"autoreset_mode must be NEXT_STEP or DISABLED, got {mode}")
    return mode


def vector_reset_args(specs: Mapping[str, ParameterSpec], n: int, seed, options: Mapping[str, Any] | None):
    """Parse a batched env's ``reset`` arguments: (reset mask, per-env seeds or None, params arrays).

    ``seed``: None, an int (``seed + i`` for env i) or a sequence of n ints/None;
    ``options``: ``params`` (see :func:`resolve_params`) and ``reset_mask`` (n bools).
    """
    options = reset_options(options)
    mask = np.asarray(options.pop("reset_mask", np.ones(n, dtype=bool)), dtype=bool)
    if mask.shape != (n,):
        raise ValueError(f"reset_mask must have shape ({n},), got {mask.shape}")
    params = resolve_params(specs, options.pop("params", None), n)
    if options:
        raise ValueError(f"unknown reset options {sorted(options)}; known: params, reset_mask")
    if seed is None:
        seeds = [None] * n
    else:
        seeds = [seed + i for i in range(n)] if isinstance(seed, (int, np.integer)) else list(seed)
        if len(seeds) != n:
            raise ValueError(f"expected {n} seeds, got {len(seeds)}")
    return mask, [None if s is None else int(s) for s in seeds], params


def parse_assignments(items: Sequence[str]) -> dict[str, float]:
    """Turn ["gravity=0.6", ...] (command-line options) into {"gravity": 0.6, ...}.

    Raises:
        ValueError: an item that is not NAME=NUMBER with a finite number.

    Example:
        >>> parse_assignments(["gravity=0.6", "flap=-8"])
        {'gravity': 0.6, 'flap': -8.0}
    """
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise ValueError(f"expected NAME=NUMBER, got {item!r}")
        if not np.isfinite(out[name.strip()]):
            raise ValueError(f"{name.strip()} = {value.strip()} is not a finite number")
    return out


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1, with a message naming the bad value."""
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value
