"""The seed-level test's power by simulation: its p-values against scipy and a hand enumeration, and the
detectable differences against known facts (the scale, the group sizes, the smallest p a split allows)."""

import itertools

import numpy as np
import pytest
from scipy import stats

from cskill.study.power import detectable_difference, permutation_p, power


@pytest.mark.parametrize("n1,n2", [(6, 3), (5, 3), (6, 6), (4, 2)])
def test_the_doubled_p_is_scipys_exact_two_sided_p(n1, n2):
    rng = np.random.default_rng(n1 * 10 + n2)
    x, y = rng.normal(size=n1), rng.normal(size=n2) + 0.8
    ref = stats.permutation_test(
        (x, y),
        lambda a, b, axis: a.mean(axis) - b.mean(axis),
        vectorized=True,
        permutation_type="independent",
        n_resamples=np.inf,
        alternative="two-sided",
    )
    assert permutation_p(x, y)["doubled"] == pytest.approx(ref.pvalue, abs=1e-12)


def test_the_absolute_p_by_hand():
    x, y = [0.0, 1.0], [2.0, 3.0, 10.0]
    pooled, d = x + y, np.mean(x) - np.mean(y)
    hits = total = 0
    for idx in itertools.combinations(range(5), 2):
        a = [pooled[i] for i in idx]
        b = [pooled[i] for i in range(5) if i not in idx]
        total += 1
        hits += abs(np.mean(a) - np.mean(b)) >= abs(d) - 1e-12
    p = permutation_p(x, y)
    assert p["absolute"] == pytest.approx(hits / total)
    assert p["absolute"] != p["doubled"]  # unequal groups: the two two-sided p-values differ


def test_detectable_differences_follow_the_scale_and_the_seeds():
    one = detectable_difference(6, 6, 1.0)
    assert detectable_difference(6, 6, 54.0) == pytest.approx(54 * one, rel=2e-3)  # the same draws, scaled
    assert 85 < detectable_difference(6, 6, 54.0) < 105  # 6 vs 6 seeds, a per-seed SD of 54: about 95
    assert detectable_difference(7, 7, 1.0) < one < detectable_difference(6, 3, 1.0)  # more seeds: smaller
    assert detectable_difference(3, 3, 1.0) == float("inf")  # its smallest doubled p is 2/20 = 0.1
    assert np.isnan(detectable_difference(1, 5, 1.0))
    assert power(6, 6, 1.0, 0.0) <= 0.05  # no difference: rejections in the right direction stay below alpha
    assert power(6, 6, 1.0, one) >= 0.8
