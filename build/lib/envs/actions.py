"""Cheap whole-batch checks of actions: one shape/dtype test and one vectorized value test per call."""

from __future__ import annotations

from typing import Any

import numpy as np


def _shaped(actions: Any, shape: tuple[int, ...], space: str) -> np.ndarray:
    a = np.asarray(actions)
    if a.shape != shape:
        raise ValueError(f"actions for {space} must have shape {shape}, got {a.shape}")
    if a.dtype.kind not in "biuf":
        raise ValueError(f"actions for {space} must be numbers, got dtype {a.dtype}")
    return a


def binary(actions: Any, shape: tuple[int, ...]) -> np.ndarray:
    """MultiBinary actions: each entry 0 or 1 (NaN, 2 or -3 are refused)."""
    a = _shaped(actions, shape, "MultiBinary")
    if a.dtype == np.bool_:
        return a
    bad = (a != 0) & (a != 1)
    if bad.any():
        raise ValueError(f"MultiBinary actions must be 0 or 1, got {a[bad].ravel()[0].item()!r}")
    return a


def discrete(actions: Any, shape: tuple[int, ...], n: int) -> np.ndarray:
    """Discrete(n) actions: integers in 0..n-1."""
    a = _shaped(actions, shape, f"Discrete({n})")
    if a.dtype.kind not in "iu":
        raise ValueError(f"Discrete({n}) actions must be integers, got dtype {a.dtype}")
    bad = (a < 0) | (a >= n)
    if bad.any():
        raise ValueError(f"Discrete({n}) actions must be in 0..{n - 1}, got {a[bad].ravel()[0].item()!r}")
    return a


def box(actions: Any, shape: tuple[int, ...]) -> np.ndarray:
    """Box actions: finite floats (values outside the bounds are clipped by the env, as Gymnasium's)."""
    a = _shaped(actions, shape, "Box")
    if not np.isfinite(a).all():
        raise ValueError(f"Box actions must be finite, got {a[~np.isfinite(a)].ravel()[0].item()!r}")
    return a


def bounded(actions: Any, shape: tuple[int, ...], low: float, high: float) -> np.ndarray:
    """Box actions that must lie in [low, high] and be finite (out-of-space values are refused, not clipped)."""
    a = _shaped(actions, shape, "Box")
    bad = ~((a >= low) & (a <= high))  # NaN fails both comparisons
    if bad.any():
        raise ValueError(f"actions must be finite and in [{low}, {high}], got {a[bad].ravel()[0].item()!r}")
    return a
