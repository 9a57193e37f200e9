"""What the receding-horizon planners share: their search budget."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlanBudget:
    """A planner's search budget: candidate copies per plan, steps each looks ahead, steps between plans.

    A domain's planner subclasses it as ``Budget`` with its own defaults."""

    candidates: int
    horizon: int
    replan: int

    def __post_init__(self):
        if self.candidates < 2 or self.horizon < 1 or not 1 <= self.replan <= self.horizon:
            raise ValueError(f"need candidates >= 2, horizon >= 1 and 1 <= replan <= horizon, got {self}")
