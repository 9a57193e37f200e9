"""NSGA-II through pymoo's ask/tell on one float32 genome matrix.

pymoo never sees a module: it proposes genomes, the evaluator returns the
per-episode table, and the fitness (means, in minimised form) goes back to pymoo
through the algorithm's own evaluator. Two protocols:

- ``paper`` (the paper's and the authors' DEAP loop): only the offspring are
  played; parents keep the scores of the episodes they were evaluated on when born.
  This is pymoo's own loop, exactly (tested against ``algorithm.next()``).
- ``fair``: parents are replayed with the offspring on the same fresh episodes
  and get those scores, so survivors cannot live on older, luckier draws; it
  doubles the cost of a generation.

Either way the stopping rule is checked on the individuals evaluated this
generation, on this generation's episodes.

A checkpoint of an evolution holds no pymoo object: only the scores told each
generation (and a digest of the genomes asked). pymoo is deterministic given its
seed and what it is told, so :meth:`Evolution.restore` replays the asks and tells,
without playing an episode, and arrives at the same state bit for bit (tested,
with resume after SIGKILL); a digest that differs (another pymoo, another code)
is refused.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.core.termination import NoTermination
from pymoo.operators.mutation.pm import PM
from pymoo.problems.static import StaticProblem

from cskill import streams
from cskill.config import EvolutionConfig, Protocol, Sampling
from cskill.domain import Domain
from cskill.evaluation import Evaluator, Genomes, Table
from cskill.operators import SBX

ROLE_PARENT, ROLE_OFFSPRING = 0, 1


@dataclass
class Generation:
    """What one generation produced."""

    index: int
    table: Table  # per-episode table of everything evaluated this generation (with its role column)
    evaluated: np.ndarray  # mean (f0, f1) of each evaluated individual on this generation's episodes, natural
    scores: np.ndarray  # survivors' scores (natural sense) as the protocol defines them
    steps: int  # environment steps played
    genomes: np.ndarray | None = None  # the evaluated genomes, rows as ``evaluated``


class ReplayError(RuntimeError):
    """A checkpoint's record does not replay to the same genomes (another pymoo or another code wrote it)."""


def _digest(X: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(X, dtype=np.float32).tobytes()).hexdigest()[:16]


class Evolution:
    """The pymoo algorithm and the generation counter; ``step(evaluator, ...)`` runs one generation.

    Holds no domain or evaluator. Its record (the scores told and a digest of the genomes asked, per
    generation) is its checkpoint: :meth:`state` and :meth:`restore`.
    """

    def __init__(self, cfg: EvolutionConfig, n_params: int, seed: int):
        self.seed = seed
        self.told: list[np.ndarray] = []  # per generation: the minimised scores told (parents first with fair)
        self.digests: list[str] = []  # per generation: digest of the genomes asked
        self.problem = Problem(n_var=n_params, n_obj=2, xl=-cfg.gene_bound, xu=cfg.gene_bound)
        init = streams.rng(streams.init(seed)).normal(0.0, cfg.init_std, (cfg.population, n_params))
        self.algorithm = NSGA2(
            pop_size=cfg.population,
            sampling=init,  # N(0, std), unclipped, as in the authors' code
            # DEAP's cxSimulatedBinaryBounded: each gene crossed with prob_var, then its two children swapped
            # with probability 0.5, in every mating (pymoo: prob_exch=1 keeps the swap on, prob_bin its chance)
            crossover=SBX(
                prob=cfg.crossover_prob,
                prob_var=cfg.crossover_prob_var,
                eta=cfg.crossover_eta,
                prob_exch=1.0,
                prob_bin=0.5,
            ),
            mutation=PM(prob=1.0, prob_var=1.0 / n_params, eta=cfg.mutation_eta),
            eliminate_duplicates=False,
        )
        self.algorithm.setup(self.problem, termination=NoTermination(), seed=seed, verbose=False)
        self.generation = 0

    def _ask(self, protocol: Protocol):
        """pymoo's offspring, the parents replayed with them (``fair``) or None, and the genomes to play."""
        off = self.algorithm.ask()
        parents = self.algorithm.pop if (protocol is Protocol.fair and self.generation > 0) else None
        X_off = off.get("X").astype(np.float32)
        X = X_off if parents is None else np.vstack([parents.get("X").astype(np.float32), X_off])
        return off, parents, X

    def _tell(self, off, parents, X: np.ndarray, F: np.ndarray) -> None:
        n_par = len(X) - len(off)
        if parents is not None:
            parents.set("F", F[:n_par])
        self.algorithm.evaluator.eval(StaticProblem(self.problem, F=F[n_par:]), off)
        self.algorithm.tell(infills=off)
        self.told.append(np.asarray(F, dtype=np.float64).copy())
        self.digests.append(_digest(X))

    def step(
        self, evaluator: Evaluator, domain: Domain, arch: str, protocol: Protocol, sampling: Sampling
    ) -> Generation:
        """Ask, evaluate (the offspring; with ``fair`` the parents too), tell."""
        off, parents, X = self._ask(protocol)
        tasks = domain.training_tasks(streams.rng(streams.generation(self.seed, self.generation)), sampling)
        table = evaluator.evaluate(Genomes(arch, X), tasks)
        evaluated = domain.scores(table, len(X))
        F = domain.to_min(evaluated)
        n_par = len(X) - len(off)
        self._tell(off, parents, X, F)
        table["role"] = np.where(table["individual"] < n_par, ROLE_PARENT, ROLE_OFFSPRING).astype(np.int8)
        gen = Generation(self.generation, table, evaluated, self.scores(domain), int(table["length"].sum()), X)
        self.generation += 1
        return gen

    def state(self, upto: int | None = None) -> tuple[dict, dict[str, np.ndarray]]:
        """The checkpoint of this evolution after its first ``upto`` generations (default: all it has told):
        plain data and number arrays only."""
        n = len(self.told) if upto is None else upto
        if n > min(len(self.told), len(self.digests)):
            raise ValueError(f"the evolution has told {len(self.told)} generations, not {n}")
        counts = np.array([len(f) for f in self.told[:n]], dtype=np.int64)
        told = np.concatenate(self.told[:n]) if n else np.zeros((0, 2))
        return {"generation": n, "digests": list(self.digests[:n])}, {"told": told, "told_counts": counts}

    @classmethod
    def restore(
        cls,
        cfg: EvolutionConfig,
        n_params: int,
        seed: int,
        protocol: Protocol,
        meta: dict,
        arrays: dict[str, np.ndarray],
    ) -> Evolution:
        """The evolution a checkpoint records, rebuilt by replaying its asks and tells (no episode is played)."""
        told, counts = np.asarray(arrays["told"], dtype=np.float64), np.asarray(arrays["told_counts"])
        digests, n = list(meta["digests"]), int(meta["generation"])
        if not (len(counts) == len(digests) == n) or counts.sum() != len(told) or told.ndim != 2:
            raise ReplayError(
                f"the record holds {len(counts)} generations of scores, {len(digests)} digests and "
                f"{len(told)} rows for {n} generations"
            )
        evo = cls(cfg, n_params, seed)
        for g, (lo, hi) in enumerate(zip(np.r_[0, np.cumsum(counts)[:-1]], np.cumsum(counts))):
            off, parents, X = evo._ask(protocol)
            if len(X) != hi - lo or _digest(X) != digests[g]:
                raise ReplayError(
                    f"generation {g} replays to other genomes than the run asked: the checkpoint was "
                    "written by another version of cskill or pymoo"
                )
            evo._tell(off, parents, X, told[lo:hi])
            evo.generation += 1
        return evo

    def operators(self) -> dict[str, dict[str, Any]]:
        """The variation operators' settings as the pymoo objects hold them (plain numbers, for the summary)."""

        def settings(op, names: tuple[str, ...]) -> dict[str, Any]:
            values = {n: getattr(op, n) for n in names}
            return {"name": op.name, **{n: float(getattr(v, "value", v)) for n, v in values.items()}}

        mating = self.algorithm.mating
        return {
            "crossover": settings(mating.crossover, ("prob", "prob_var", "eta", "prob_exch", "prob_bin")),
            "mutation": settings(mating.mutation, ("prob", "prob_var", "eta")),
        }

    def genomes(self) -> np.ndarray:
        """The current population's genomes (P, n_params), float32."""
        return self.algorithm.pop.get("X").astype(np.float32)

    def scores(self, domain: Domain) -> np.ndarray:
        """The current population's scores in their natural sense (P, 2)."""
        return domain.from_min(self.algorithm.pop.get("F"))

    def pareto_front(self, domain: Domain) -> tuple[np.ndarray, np.ndarray]:
        """Genomes and natural-sense scores of the non-dominated members (pymoo's ``algorithm.opt``)."""
        opt = self.algorithm.opt
        return opt.get("X").astype(np.float32), domain.from_min(opt.get("F"))
