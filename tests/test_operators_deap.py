"""NSGA-II's variation against DEAP itself, the library the authors' code calls (cxSimulatedBinaryBounded,
mutPolynomialBounded, selTournamentDCD with eta 20 and bounds [-5, 5]): this package's operators, taken from
the algorithm that :class:`cskill.evolution.Evolution` builds, give children and winners distributed as
DEAP's. Two-sample tests on many draws from fixed parents; the old SBX setting is the control that fails."""

import random

import numpy as np
import pytest
from deap import base, creator, tools
from pymoo.core.population import Population
from pymoo.operators.crossover.sbx import SBX
from scipy import stats

from cskill.config import EvolutionConfig
from cskill.evolution import Evolution

N = 30
DRAWS = 3000
ALPHA = 1e-4  # per test; with ~60 tests per check, a false alarm about once in 170 runs


@pytest.fixture(scope="module")
def evo():
    return Evolution(EvolutionConfig(population=24), N, seed=0)


@pytest.fixture(scope="module")
def parents():
    rng = np.random.default_rng(7)
    p1 = rng.uniform(-4.5, 4.5, N)
    p2 = np.clip(p1 + rng.choice([-1, 1], N) * rng.uniform(0.05, 2.0, N), -5, 5)
    p1[:3], p2[:3] = [-4.99, 4.9, 0.0], [-4.2, 4.995, 0.3]  # near the bounds, and a close pair
    return p1, p2


def deap_sbx(p1, p2, draws=DRAWS):
    random.seed(1)
    out1, out2 = np.empty((draws, N)), np.empty((draws, N))
    for r in range(draws):
        a, b = tools.cxSimulatedBinaryBounded(list(p1), list(p2), eta=20.0, low=-5.0, up=5.0)
        out1[r], out2[r] = a, b
    return out1, out2


def pymoo_sbx(crossover, problem, p1, p2, draws=DRAWS):
    X = np.stack([np.tile(p1, (draws, 1)), np.tile(p2, (draws, 1))])  # (parents, matings, genes)
    Q = crossover._do(problem, X, random_state=np.random.default_rng(1))  # one mating each; prob is the outer loop
    return Q[0], Q[1]


def low_share(c1, c2, p1):
    """Per mating: of the genes that were crossed, the share where child 1 took the lower value."""
    crossed = c1 != p1[None, :]
    low = (c1 < c2) & crossed
    n = crossed.sum(1)
    return low.sum(1)[n > 0] / n[n > 0]


def test_sbx_children_are_deaps_gene_for_gene(evo, parents):
    p1, p2 = parents
    d1, d2 = deap_sbx(p1, p2)
    o1, o2 = pymoo_sbx(evo.algorithm.mating.crossover, evo.problem, p1, p2)
    for i in range(N):
        for ours, theirs, who in ((o1, d1, "child 1"), (o2, d2, "child 2")):
            p = stats.ks_2samp(ours[:, i], theirs[:, i]).pvalue
            assert p > ALPHA, f"gene {i}, {who}: distributions differ from DEAP's (KS p = {p:.2g})"
        # each gene is crossed with probability 0.5 (DEAP's fixed rate), unless its parents are equal
        assert abs((o1[:, i] != p1[i]).mean() - (d1[:, i] != p1[i]).mean()) < 0.05


def test_sbx_low_side_share_is_deaps_and_the_old_setting_is_not(evo, parents):
    """DEAP swaps each crossed gene's children with probability 0.5 in every mating, so child 1 is on the low
    side for about half of its genes. The old setting (prob_exch=0.5) left half the matings unswapped: child 1
    took the lower value on every crossed gene."""
    p1, p2 = parents
    theirs = low_share(*deap_sbx(p1, p2), p1)
    ours = low_share(*pymoo_sbx(evo.algorithm.mating.crossover, evo.problem, p1, p2), p1)
    old = SBX(prob=0.9, prob_var=0.5, eta=20.0, prob_exch=0.5)
    before = low_share(*pymoo_sbx(old, evo.problem, p1, p2), p1)
    assert (theirs > 0.9).mean() < 0.01 and (ours > 0.9).mean() < 0.01
    assert stats.ks_2samp(ours, theirs).pvalue > ALPHA
    assert (before > 0.97).mean() > 0.3  # the control: the test sees the old defect
    assert stats.ks_2samp(before, theirs).pvalue < 1e-12


def test_polynomial_mutation_is_deaps(evo):
    rng = np.random.default_rng(3)
    x = rng.uniform(-4.9, 4.9, N)
    x[:2] = [-4.999, 4.98]
    draws = 20_000
    random.seed(2)
    theirs = np.array(
        [tools.mutPolynomialBounded(list(x), eta=20.0, low=-5.0, up=5.0, indpb=1.0 / N)[0] for _ in range(draws)]
    )
    pop = Population.new(X=np.tile(x, (draws, 1)))
    ours = evo.algorithm.mating.mutation.do(evo.problem, pop, random_state=np.random.default_rng(2)).get("X")
    for i in range(N):
        m_ours, m_theirs = ours[:, i] != x[i], theirs[:, i] != x[i]
        # the mutation rate 1/N per gene: two-proportion z-test
        pooled = (m_ours.sum() + m_theirs.sum()) / (2 * draws)
        z = (m_ours.mean() - m_theirs.mean()) / np.sqrt(2 * pooled * (1 - pooled) / draws)
        assert abs(z) < 4, f"gene {i}: mutation rate {m_ours.mean():.4f} vs DEAP's {m_theirs.mean():.4f}"
        p = stats.ks_2samp(ours[m_ours, i], theirs[m_theirs, i]).pvalue
        assert p > ALPHA, f"gene {i}: mutated values differ from DEAP's (KS p = {p:.2g})"
    assert ((ours >= -5) & (ours <= 5)).all()


def _deap_population(F):
    if not hasattr(creator, "CskillFitness"):
        creator.create("CskillFitness", base.Fitness, weights=(-1.0, -1.0))
        creator.create("CskillInd", list, fitness=creator.CskillFitness)
    pop = []
    for i, f in enumerate(F):
        ind = creator.CskillInd([float(i)])
        ind.fitness.values = tuple(f)
        pop.append(ind)
    for front in tools.sortNondominated(pop, len(pop)):
        tools.emo.assignCrowdingDist(front)
    return pop


def test_tournament_selection_picks_the_winners_deap_picks(evo):
    rng = np.random.default_rng(11)
    F = np.round(rng.uniform(0, 10, (24, 2)), 3)  # several fronts, distinct points
    repeats = 1500
    pop = _deap_population(F)
    random.seed(3)
    theirs = np.zeros(len(F), dtype=np.int64)
    for _ in range(repeats):
        for ind in tools.selTournamentDCD(pop, len(pop)):
            theirs[int(ind[0])] += 1
    pymoo_pop = Population.new(X=np.column_stack([np.arange(len(F)), np.zeros((len(F), N - 1))]), F=F)
    alg = evo.algorithm
    pymoo_pop = alg.survival.do(
        evo.problem, pymoo_pop, n_survive=len(F), algorithm=alg, random_state=np.random.default_rng(0)
    )
    index = pymoo_pop.get("X")[:, 0].astype(int)
    ours = np.zeros(len(F), dtype=np.int64)
    sel_rng = np.random.default_rng(5)
    for _ in range(repeats):
        picked = alg.mating.selection.do(
            evo.problem, pymoo_pop, len(F) // 2, 2, to_pop=False, algorithm=alg, random_state=sel_rng
        )
        np.add.at(ours, index[np.asarray(picked).reshape(-1)], 1)
    assert ours.sum() == theirs.sum() == repeats * len(F)
    assert theirs.max() > 4 * theirs.min()  # far from uniform: dominance and crowding decide
    p = stats.chi2_contingency(np.stack([ours, theirs])).pvalue
    assert p > ALPHA, f"winners differ from DEAP's selTournamentDCD (chi-square p = {p:.2g})"
