"""NSGA-II through pymoo's ask/tell on one float32 genome matrix.

pymoo never sees a module: it proposes genomes, the evaluator returns the
per-episode table, and the fitness (means, in minimised form) goes back to pymoo.
With ``reevaluate_parents`` (the default) parents and offspring are played on the
same fresh episodes each generation, so survivors cannot live on older, luckier
draws; it doubles the cost of a generation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.evaluator import Evaluator as PymooEvaluator
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.problems.static import StaticProblem

from cskill.domain import Domain
from cskill.rollout import Evaluator, Table, fitness


@dataclass
class Generation:
    """What one generation produced."""

    index: int
    table: Table  # per-episode table of everything evaluated this generation
    X: np.ndarray  # survivors' genomes (P, n)
    scores: np.ndarray  # survivors' mean (f0, f1), natural sense, on this generation's episodes
    steps: int  # environment steps played


class Evolution:
    """Holds the pymoo algorithm; ``step(evaluator)`` runs one generation."""

    def __init__(self, evo_cfg, domain: Domain, n_params: int, seed: int):
        self.domain, self.seed, self.n = domain, seed, n_params
        self.reevaluate = evo_cfg["reevaluate_parents"]
        b = evo_cfg["gene_bound"]
        self.problem = Problem(n_var=n_params, n_obj=2, xl=-b, xu=b)
        init = np.random.default_rng([seed, 0x1A17]).normal(0.0, evo_cfg["init_std"],
                                                            (evo_cfg["population"], n_params))
        self.algorithm = NSGA2(
            pop_size=evo_cfg["population"],
            sampling=init,  # N(0, std), unclipped, as in the authors' code
            crossover=SBX(prob=evo_cfg["crossover_prob"], prob_var=evo_cfg["crossover_prob_var"],
                          eta=evo_cfg["crossover_eta"], prob_exch=0.5),
            mutation=PM(prob=1.0, prob_var=1.0 / n_params, eta=evo_cfg["mutation_eta"]),
            eliminate_duplicates=False,
        )
        self.algorithm.setup(self.problem, termination=("n_gen", 10**9), seed=seed, verbose=False)
        self.generation = 0

    def step(self, evaluator: Evaluator) -> Generation:
        """Ask, evaluate (parents too, by default), tell."""
        alg = self.algorithm
        off = alg.ask()
        parents = alg.pop if (self.reevaluate and alg.pop is not None and self.generation > 0) else None
        X_off = off.get("X").astype(np.float32)
        X = X_off if parents is None else np.vstack([parents.get("X").astype(np.float32), X_off])
        tasks = self.domain.training_tasks(np.random.default_rng([self.seed, self.generation]))
        table = evaluator.evaluate(X, tasks)
        F = self.domain.to_min(fitness(table, len(X)))
        if parents is not None:
            parents.set("F", F[:len(parents)])
        PymooEvaluator().eval(StaticProblem(self.problem, F=F[len(X) - len(off):]), off)
        alg.tell(infills=off)
        table["role"] = np.where(table["individual"] < len(X) - len(off), 0, 1).astype(np.int8)
        gen = Generation(self.generation, table, alg.pop.get("X").astype(np.float32),
                         self.domain.to_min(alg.pop.get("F")), int(table["length"].sum()))
        self.generation += 1
        return gen

    def pareto_front(self) -> tuple[np.ndarray, np.ndarray]:
        """Genomes and natural-sense scores of the current non-dominated front."""
        pop = self.algorithm.pop
        rank = pop.get("rank")
        front = rank == 0
        return pop.get("X")[front].astype(np.float32), self.domain.to_min(pop.get("F")[front])
