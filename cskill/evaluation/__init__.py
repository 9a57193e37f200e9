"""Evaluation: the batched rollout engine and the evaluators that run it (one interface for training and study)."""

import os

from cskill.domain import Domain
from cskill.evaluation.engine import Genomes, PlayerSpec, Table, mean_scores, rollout
from cskill.evaluation.evaluators import (
    RECYCLE_AFTER,
    Evaluator,
    EvaluatorError,
    LocalEvaluator,
    ProcessEvaluator,
    plan,
)

__all__ = [
    "Evaluator",
    "EvaluatorError",
    "Genomes",
    "LocalEvaluator",
    "PlayerSpec",
    "ProcessEvaluator",
    "Table",
    "make_evaluator",
    "mean_scores",
    "plan",
    "rollout",
]


def make_evaluator(domain: Domain, workers: int, cfg=None) -> Evaluator:
    """The evaluator an ``EvaluatorConfig`` names; ``auto`` (the default): ``workers`` processes
    (0 = one per core; 1 = in this process)."""
    from cskill.config import EvaluatorKind

    kind = cfg.kind if cfg is not None else EvaluatorKind.auto
    if kind is EvaluatorKind.ray:
        from cskill.evaluation.ray_evaluator import RayEvaluator

        return RayEvaluator(
            domain, cfg.address, cfg.num_actors, cfg.cpus_per_actor, cfg.recycle_after, cfg.compiled_loop
        )
    n = workers or os.cpu_count() or 1
    compiled = cfg.compiled_loop if cfg is not None else True
    if kind is EvaluatorKind.local or (kind is EvaluatorKind.auto and n == 1):
        return LocalEvaluator(domain, compiled)
    return ProcessEvaluator(domain, n, cfg.recycle_after if cfg is not None else RECYCLE_AFTER, compiled)
