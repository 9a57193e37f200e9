"""NSGA-II through ask/tell: the paper protocol is pymoo's own loop; the fair one replays parents; resume is exact."""

import dataclasses

import numpy as np
import pytest
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.core.termination import NoTermination
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM

from cskill import checkpoint
from cskill.config import EvolutionConfig, Protocol, Sampling, load_domain
from cskill.domain import Domain
from cskill.evaluation import LocalEvaluator
from cskill.evolution import Evolution, ReplayError
from cskill.metrics import hypervolume

N = 12


def objectives(X):
    """A deterministic two-objective problem on float32 genomes (minimised form): a ZDT1-like front."""
    x = (np.asarray(X, dtype=np.float32).astype(np.float64) + 5) / 10
    g = 1 + 9 * x[:, 1:].mean(1)
    return np.stack([x[:, 0], g * (1 - np.sqrt(np.clip(x[:, 0] / g, 0, None)))], 1)


class ToyEvaluator:
    """Scores each genome by :func:`objectives` on every task (FB senses: f0 min, f1 max).

    With ``shift`` every call scores everyone 3 worse than the call before (a world that gets harder).
    """

    def __init__(self, shift=False):
        self.shift, self.calls = shift, 0

    def evaluate(self, players, tasks, progress=None):
        genomes = players.genomes
        F = objectives(genomes) + (3.0 * self.calls if self.shift else 0.0)
        self.calls += 1
        T = tasks.n_tasks
        return {
            "individual": np.repeat(np.arange(len(genomes)), T),
            "task": np.tile(np.arange(T), len(genomes)),
            "episode": np.zeros(len(genomes) * T, dtype=np.int64),
            "f0": np.repeat(F[:, 0], T),
            "f1": np.repeat(-F[:, 1], T),
            "length": np.ones(len(genomes) * T, dtype=np.int64),
        }


class ToyProblem(Problem):
    def __init__(self):
        super().__init__(n_var=N, n_obj=2, xl=-5.0, xu=5.0)

    def _evaluate(self, X, out, *args, **kwargs):
        out["F"] = objectives(X)


def test_paper_protocol_is_pymoos_own_loop(fb_domain):
    cfg = EvolutionConfig(population=16)
    evo = Evolution(cfg, N, seed=3)
    for _ in range(6):
        evo.step(ToyEvaluator(), fb_domain, "s", Protocol.paper, Sampling.per_episode)
    init = np.random.default_rng([3, 0x1A17]).normal(0.0, 1.0, (16, N))
    ref = NSGA2(
        pop_size=16,
        sampling=init,
        eliminate_duplicates=False,
        crossover=SBX(prob=0.9, prob_var=0.5, eta=20.0, prob_exch=1.0, prob_bin=0.5),
        mutation=PM(prob=1.0, prob_var=1 / N, eta=20.0),
    )
    ref.setup(ToyProblem(), termination=NoTermination(), seed=3, verbose=False)
    for _ in range(6):
        ref.next()
    np.testing.assert_array_equal(evo.algorithm.pop.get("X"), ref.pop.get("X"))
    np.testing.assert_array_equal(evo.algorithm.pop.get("F"), ref.pop.get("F"))
    assert evo.algorithm.evaluator.n_eval == ref.evaluator.n_eval == 16 * 6  # offspring only


def test_fair_protocol_gives_survivors_this_generations_scores(fb_domain):
    for protocol, fresh in ((Protocol.fair, True), (Protocol.paper, False)):
        evo, harder = Evolution(EvolutionConfig(population=16), N, seed=1), ToyEvaluator(shift=True)
        for _ in range(4):
            gen = evo.step(harder, fb_domain, "s", protocol, Sampling.per_episode)
        now = fb_domain.to_min(gen.evaluated)  # this generation's scores of everything evaluated
        current = evo.algorithm.pop.get("F")
        matches = [any(np.array_equal(f, e) for e in now) for f in current]
        assert all(matches) if fresh else not any(matches), protocol  # paper: the old, easier scores survive
        assert len(gen.table["f0"]) == (32 if protocol is Protocol.fair else 16) * 4


def test_a_checkpointed_evolution_resumes_exactly(tmp_path):
    cfg = load_domain("fb")
    domain = Domain(dataclasses.replace(cfg, episodes_per_task=1))
    ev, evaluator = EvolutionConfig(population=8), LocalEvaluator(domain)
    whole = Evolution(ev, 287, seed=2)
    for _ in range(3):
        whole.step(evaluator, domain, "s", Protocol.paper, Sampling.per_episode)
    half = Evolution(ev, 287, seed=2)
    half.step(evaluator, domain, "s", Protocol.paper, Sampling.per_episode)
    meta, arrays = half.state()
    checkpoint.write_atomic(tmp_path / "c.npz", checkpoint.dumps(meta, arrays))
    meta, arrays = checkpoint.load(tmp_path / "c.npz")
    resumed = Evolution.restore(ev, 287, 2, Protocol.paper, meta, arrays)  # replayed: no episode is played
    assert resumed.generation == 1 and np.array_equal(resumed.genomes(), half.genomes())
    for _ in range(2):
        resumed.step(evaluator, domain, "s", Protocol.paper, Sampling.per_episode)
    np.testing.assert_array_equal(whole.genomes(), resumed.genomes())
    np.testing.assert_array_equal(whole.scores(domain), resumed.scores(domain))
    other = Evolution(ev, 287, seed=3)
    other.step(evaluator, domain, "s", Protocol.paper, Sampling.per_episode)
    assert not np.array_equal(other.genomes(), half.genomes())  # another seed, another run
    with pytest.raises(ReplayError, match="other genomes"):  # a record that does not replay is refused
        Evolution.restore(ev, 287, 3, Protocol.paper, meta, arrays)


def test_hypervolume_by_hand(fb_domain):
    # minimised form with reference (100 hits, -0 pipes): (0, -20) covers 100 x 20, (50, -30) covers 50 x 30,
    # their overlap 50 x 20: 2000 + 1500 - 1000 = 2500; a point past the reference (150 hits) adds nothing
    scores = np.array([[0.0, 20.0], [50.0, 30.0], [150.0, 40.0]])
    assert hypervolume(fb_domain, scores) == pytest.approx(2500.0)
