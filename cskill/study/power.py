"""How large a difference can a seed-level test detect? Power of the exact permutation test, by simulation.

The study decides the claim with the exact two-sided permutation test of the difference of per-seed means
(:func:`cskill.study.stats.seed_test`). With 5-6 seeds a side it can only detect large differences, so a
verdict of "not reproduced" means little without the size it could have seen. :func:`detectable_difference`
answers that: the smallest true difference of means that the test rejects at ``alpha`` with probability
``power``, for the observed group sizes and per-seed spread, with normal per-seed means (simulated, exact
permutations in every draw, a fixed seed).

Two two-sided p-values exist, and they differ for unequal groups: ``doubled``, twice the smaller one-sided p
(what scipy's ``permutation_test(alternative="two-sided")`` returns, and what the study's verdicts use), and
``absolute``, the share of relabellings with ``|T| >= |t|``.
"""

from __future__ import annotations

import itertools
from math import comb

import numpy as np

MAX_SPLITS = 20_000  # exact permutations up to this many relabellings (6 + 6 seeds: 924)


def _splits(n1: int, n2: int) -> np.ndarray:
    """(C, n1 + n2) 0/1: every way to label n1 of the pooled values as the first group; row 0 the original."""
    n = n1 + n2
    if comb(n, n1) > MAX_SPLITS:
        raise ValueError(f"{comb(n, n1):,} relabellings of {n1} + {n2} seeds: more than the {MAX_SPLITS:,} enumerated")
    rows = np.zeros((comb(n, n1), n))
    for r, idx in enumerate(itertools.combinations(range(n), n1)):
        rows[r, list(idx)] = 1.0
    return rows


def permutation_p(x, y) -> dict[str, float]:
    """Both two-sided p-values of the exact permutation test of mean(x) - mean(y)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    p = _pvalues(_splits(len(x), len(y)), np.concatenate([x, y])[:, None], len(x), len(y))
    return {k: float(v[0]) for k, v in p.items()}


def _pvalues(S: np.ndarray, Z: np.ndarray, n1: int, n2: int) -> dict[str, np.ndarray]:
    """p-values for each column of pooled values Z (n, sims), the first n1 rows the first group."""
    total = Z.sum(0)
    a = S @ Z
    D = a / n1 - (total - a) / n2  # (C, sims): the statistic under every relabelling
    d = Z[:n1].mean(0) - Z[n1:].mean(0)
    eps = 1e-12 * np.maximum(1.0, np.abs(D).max(0))  # ties within rounding count as ties
    ge, le = (D >= d - eps).mean(0), (D <= d + eps).mean(0)
    return {"doubled": np.minimum(1.0, 2 * np.minimum(ge, le)), "absolute": (np.abs(D) >= np.abs(d) - eps).mean(0)}


def power(
    n1: int,
    n2: int,
    sd: float,
    delta: float,
    alpha: float = 0.05,
    sims: int = 2000,
    seed: int = 0,
    which: str = "doubled",
) -> float:
    """The share of simulated experiments (per-seed means N(delta, sd) against N(0, sd)) in which the test
    rejects at ``alpha`` with the first group's mean the larger."""
    rng = np.random.default_rng(seed)
    Z = rng.normal(0.0, sd, (n1 + n2, sims))
    Z[:n1] += delta
    p = _pvalues(_splits(n1, n2), Z, n1, n2)[which]
    right = Z[:n1].mean(0) > Z[n1:].mean(0)
    return float(((p < alpha) & right).mean())


def detectable_difference(
    n1: int,
    n2: int,
    sd: float,
    alpha: float = 0.05,
    target: float = 0.8,
    sims: int = 2000,
    seed: int = 0,
    which: str = "doubled",
) -> float:
    """The smallest difference of means the test detects with probability ``target`` (bisection on
    :func:`power`, the same simulated draws at every step); ``inf`` when no difference can reach it (too few
    relabellings for a p below ``alpha``)."""
    if n1 < 2 or n2 < 2 or not np.isfinite(sd):
        return float("nan")
    smallest_p = (2.0 if which == "doubled" else 1.0) / comb(n1 + n2, n1)  # the most extreme relabelling's p
    if smallest_p >= alpha:
        return float("inf")
    if sd == 0:
        return 0.0
    lo, hi = 0.0, sd
    while power(n1, n2, sd, hi, alpha, sims, seed, which) < target:
        lo, hi = hi, 2 * hi
        if hi > 1e3 * sd:
            return float("inf")
    for _ in range(30):
        mid = (lo + hi) / 2
        if power(n1, n2, sd, mid, alpha, sims, seed, which) >= target:
            hi = mid
        else:
            lo = mid
        if hi - lo < 1e-3 * sd:
            break
    return float(hi)
