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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.core.termination import NoTermination
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.problems.static import StaticProblem

from cskill.config import EvolutionConfig, Protocol, Sampling
from cskill.domain import Domain
from cskill.evaluation import Evaluator, Table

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


class Evolution:
    """The pymoo algorithm and the generation counter; ``step(evaluator, ...)`` runs one generation.

    Holds no domain or evaluator, so a checkpoint of it is only pymoo's state.
    """

    def __init__(self, cfg: EvolutionConfig, n_params: int, seed: int):
        self.seed = seed
        self.problem = Problem(n_var=n_params, n_obj=2, xl=-cfg.gene_bound, xu=cfg.gene_bound)
        init = np.random.default_rng([seed, 0x1A17]).normal(0.0, cfg.init_std, (cfg.population, n_params))
        self.algorithm = NSGA2(
            pop_size=cfg.population,
            sampling=init,  # N(0, std), unclipped, as in the authors' code
            # DEAP's cxSimulatedBinaryBounded: each gene crossed with prob_var, then its two children swapped
            # with probability 0.5, in every mating (pymoo: prob_exch=1 keeps the swap on, prob_bin its chance)
            crossover=SBX(prob=cfg.crossover_prob, prob_var=cfg.crossover_prob_var, eta=cfg.crossover_eta,
                          prob_exch=1.0, prob_bin=0.5),
            mutation=PM(prob=1.0, prob_var=1.0 / n_params, eta=cfg.mutation_eta),
            eliminate_duplicates=False,
        )
        self.algorithm.setup(self.problem, termination=NoTermination(), seed=seed, verbose=False)
        self.generation = 0

    def step(self, evaluator: Evaluator, domain: Domain, arch: str, protocol: Protocol,
             sampling: Sampling) -> Generation:
        """Ask, evaluate (the offspring; with ``fair`` the parents too), tell."""
        alg = self.algorithm
        off = alg.ask()
        parents = alg.pop if (protocol is Protocol.fair and self.generation > 0) else None
        X_off = off.get("X").astype(np.float32)
        X = X_off if parents is None else np.vstack([parents.get("X").astype(np.float32), X_off])
        tasks = domain.training_tasks(np.random.default_rng([self.seed, self.generation]), sampling)
        table = evaluator.evaluate(arch, X, tasks)
        evaluated = domain.scores(table, len(X))
        F = domain.to_min(evaluated)
        n_par = len(X) - len(off)
        if parents is not None:
            parents.set("F", F[:n_par])
        alg.evaluator.eval(StaticProblem(self.problem, F=F[n_par:]), off)
        alg.tell(infills=off)
        table["role"] = np.where(table["individual"] < n_par, ROLE_PARENT, ROLE_OFFSPRING).astype(np.int8)
        gen = Generation(self.generation, table, evaluated, self.scores(domain), int(table["length"].sum()), X)
        self.generation += 1
        return gen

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
