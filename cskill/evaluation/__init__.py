"""Evaluation: the batched rollout engine and the evaluators that run it (one interface for training and study)."""

from cskill.evaluation.engine import Table, mean_scores, rollout
from cskill.evaluation.evaluators import (
    Evaluator,
    EvaluatorError,
    LocalEvaluator,
    ProcessEvaluator,
    make_evaluator,
    plan,
)

__all__ = [
    "Evaluator",
    "EvaluatorError",
    "LocalEvaluator",
    "ProcessEvaluator",
    "Table",
    "make_evaluator",
    "mean_scores",
    "plan",
    "rollout",
]
