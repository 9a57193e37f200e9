"""cskill: Context+Skill networks (a Context LSTM, a Skill MLP and a Controller) evolved with two-objective
NSGA-II on environments whose physics change from episode to episode, and the generalization study.

From Python (:mod:`cskill.api`)::

    import cskill

    cskill.train("fb", "evolution.generations=30", out="runs/quickstart-fb")
    net = cskill.load_network("runs/quickstart-fb")
    cskill.score(["runs/quickstart-fb"], episodes=20, params={"gravity": 0.6})
    cskill.generalize(["runs/quickstart-fb"], "grid_steps=3", "episodes=1", "include_unfinished=true")

From the command line: ``cskill-train`` (``train.py``), ``cskill-study`` (``generalize.py``), ``cskill-baseline``
(``baseline.py``). Importing ``cskill`` loads nothing heavy: each function imports what it needs.
"""

from __future__ import annotations

__all__ = ["generalize", "load_network", "score", "train"]


def __getattr__(name: str):
    if name in __all__:  # loaded on first use, so that ``import cskill`` stays light and imports no module of its own
        import importlib

        return getattr(importlib.import_module("cskill.api"), name)
    raise AttributeError(f"module 'cskill' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
