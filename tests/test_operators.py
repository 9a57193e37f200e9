"""The compiled SBX against pymoo's own, bit for bit, and the evolution that uses it against pymoo's operator."""

from __future__ import annotations

import numpy as np
import pytest
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.operators.crossover import sbx as pymoo_sbx

from cskill import operators
from cskill.config import EvolutionConfig, Protocol
from cskill.evolution import Evolution

try:  # numpy's power on AVX-512 is its own vectorized one, not the C library's that both sides call elsewhere
    from numpy._core._multiarray_umath import __cpu_features__ as _CPU
except ImportError:  # pragma: no cover
    _CPU = {}
pytestmark = pytest.mark.skipif(
    bool(_CPU.get("AVX512_SKX")), reason="numpy's power differs from the C library's in the last bit on AVX-512"
)


def _parents(seed: int, n_matings: int, n_var: int, bound: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    X = rng.normal(0.0, bound / 2, (2, n_matings, n_var))  # some genes outside the bounds: NaN spreads
    X[1, : n_matings // 4] = X[0, : n_matings // 4]  # identical parents: SBX leaves those genes alone
    X[:, :, ::7] = np.clip(X[:, :, ::7] * 8, -bound, bound)  # genes on the bounds
    X[0, :, 3] = X[1, :, 3] + 1e-15  # closer than SBX's eps
    return X


@pytest.mark.parametrize("seed", range(40))
def test_cross_sbx_equals_pymoos(seed):
    rng = np.random.default_rng(1000 + seed)
    n_matings, n_var = int(rng.integers(1, 60)), int(rng.integers(8, 400))
    bound = float(rng.choice([1.0, 5.0, 50.0]))
    X = _parents(seed, n_matings, n_var, bound)
    xl, xu = np.full(n_var, -bound), np.full(n_var, bound)
    xl[5] = xu[5] = 0.0  # a fixed gene
    eta = rng.uniform(1.0, 40.0, (n_matings, 1))
    prob_var = np.full((n_matings, 1), rng.uniform(0.05, 1.0))
    prob_bin = np.where(rng.random((n_matings, 1)) < 0.3, 0.0, 0.5)
    ref, gen = np.random.default_rng(seed), np.random.default_rng(seed)
    with np.errstate(all="ignore"):
        want = pymoo_sbx.cross_sbx(X, xl, xu, eta, prob_var, prob_bin, random_state=ref)
    got = operators.cross_sbx(X, xl, xu, eta, prob_var, prob_bin, random_state=gen)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert np.array_equal(got.view(np.int64), want.view(np.int64))  # bit for bit, NaN or not
    assert gen.random() == ref.random()  # the same number of draws consumed
    assert not np.array_equal(want, X)  # something was crossed


@pytest.mark.parametrize("n_offsprings", [1, 2])
def test_operator_equals_pymoos(n_offsprings):
    n_var, bound = 300, 5.0
    problem = Problem(n_var=n_var, n_obj=2, xl=-bound, xu=bound)
    pop = Population.new("X", np.random.default_rng(3).normal(0.0, 1.5, (40, n_var)))
    matings = np.random.default_rng(4).integers(0, 40, (20, 2))
    settings = dict(prob=0.9, prob_var=0.5, eta=20, prob_exch=0.7, prob_bin=0.5, n_offsprings=n_offsprings)
    want = pymoo_sbx.SBX(**settings).do(problem, pop, matings, random_state=np.random.default_rng(5))
    got = operators.SBX(**settings).do(problem, pop, matings, random_state=np.random.default_rng(5))
    assert np.array_equal(got.get("X"), want.get("X"))
    assert operators.SBX(**settings).name == pymoo_sbx.SBX(**settings).name == "SBX"


def test_evolution_asks_what_pymoos_operator_asks(monkeypatch):
    """Thirty generations of the run's NSGA-II (96 x 1207 genes) with the compiled SBX and with pymoo's: the
    same genomes, generation for generation."""

    def asked(crossover_cls) -> np.ndarray:
        monkeypatch.setattr("cskill.evolution.SBX", crossover_cls)
        evo = Evolution(EvolutionConfig(population=96), 1207, seed=11)  # the Flappy Ball CS shapes
        rng, out = np.random.default_rng(0), []
        for _ in range(30):
            off, parents, X = evo._ask(Protocol.paper)
            evo._tell(off, parents, X, rng.normal(size=(len(X), 2)))
            evo.generation += 1
            out.append(X)
        return np.stack(out)

    fast, pymoos = asked(operators.SBX), asked(pymoo_sbx.SBX)
    assert np.array_equal(fast, pymoos)
    assert len(np.unique(fast.reshape(-1, 1207), axis=0)) > 96 * 25  # the genomes moved: crossover happened
