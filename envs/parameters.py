"""Physical parameters of an environment: nominal values, physical ranges, validation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode


@dataclass(frozen=True)
class ParameterSpec:
    """One physical parameter: its nominal value, the physically meaningful range, a note."""

    nominal: float
    bounds: tuple[float, float]
    doc: str = ""


def resolve_params(specs: Mapping[str, ParameterSpec], params: Mapping[str, Any] | None,
                   n: int) -> dict[str, np.ndarray]:
    """Check names and values and broadcast to arrays of length n (missing -> nominal).

    Raises:
        ValueError: an unknown name, a non-finite value or one outside the range,
            naming the parameter and its range.

    Example:
        >>> from envs.flappy_ball import PARAMETERS
        >>> resolve_params(PARAMETERS, {"gravity": 0.5}, 2)["gravity"]
        array([0.5, 0.5])
    """
    params = dict(params or {})
    unknown = sorted(set(params) - set(specs))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown}; known: {sorted(specs)}")
    out = {}
    for name, spec in specs.items():
        value = np.asarray(params.get(name, spec.nominal), dtype=np.float64)
        try:
            value = np.broadcast_to(value, (n,)).copy()
        except ValueError:
            raise ValueError(f"parameter {name!r}: expected a scalar or {n} values, got shape {value.shape}")
        lo, hi = spec.bounds
        bad = ~np.isfinite(value) | (value < lo) | (value > hi)
        if bad.any():
            raise ValueError(f"parameter {name!r} = {float(value[bad][0])} is outside its physical range "
                             f"[{lo}, {hi}] ({spec.doc})")
        out[name] = value
    return out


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
    options = dict(options or {})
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
        ValueError: an item that is not NAME=NUMBER.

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
    return out
