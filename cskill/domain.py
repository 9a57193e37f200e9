"""A domain as data: its parameters, objectives, rules and task sampling (conf/domain/*.yaml)."""

from __future__ import annotations

import operator
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import torch

_OPS = {"<=": operator.le, ">=": operator.ge, "<": operator.lt, ">": operator.gt}
_ACTIONS = ("threshold", "argmax", "tanh")


@dataclass
class TaskSet:
    """Episodes every individual plays: ``params[t, e]`` (names order) and ``seeds[t, e]``."""

    names: tuple[str, ...]
    params: np.ndarray  # (tasks, episodes, names) float64
    seeds: np.ndarray  # (tasks, episodes) int64

    @property
    def n_tasks(self) -> int:
        return self.seeds.shape[0]


class Domain:
    """Helpers over one domain config (a plain dict, so it travels to worker processes)."""

    def __init__(self, cfg: Mapping[str, Any]):
        self.cfg = dict(cfg)
        self.name = cfg["name"]
        self.env_id = cfg["env_id"]
        self.names = tuple(cfg["parameters"])
        self.objectives = list(cfg["objectives"])
        if len(self.objectives) != 2:
            raise ValueError(f"domain {self.name!r} needs exactly 2 objectives (safety, performance), "
                             f"got {len(self.objectives)}")
        for ob in self.objectives:
            if ob["sense"] not in ("min", "max"):
                raise ValueError(f"objective {ob['name']!r}: sense must be 'min' or 'max', got {ob['sense']!r}")
        if cfg["action"] not in _ACTIONS:
            raise ValueError(f"domain {self.name!r}: action must be one of {_ACTIONS}, got {cfg['action']!r}")
        self.obj_names = [ob["name"] for ob in self.objectives]
        self.sign = np.array([1.0 if ob["sense"] == "min" else -1.0 for ob in self.objectives])
        for rule in list(cfg.get("stop", [])) + list(cfg.get("safety", [])):
            if rule["objective"] not in self.obj_names or rule["op"] not in _OPS:
                raise ValueError(f"bad rule {dict(rule)}: objective must be one of {self.obj_names}, "
                                 f"op one of {list(_OPS)}")

    # ---------------------------------------------------------------- tasks
    def nominal(self) -> np.ndarray:
        """Nominal parameter vector."""
        return np.array([self.cfg["parameters"][n]["nominal"] for n in self.names], dtype=np.float64)

    def training_tasks(self, rng: np.random.Generator) -> TaskSet:
        """One task per parameter: it drawn uniformly in its training range, the others nominal."""
        n, e = len(self.names), self.cfg["episodes_per_task"]
        params = np.tile(self.nominal(), (n, e, 1))
        for t, name in enumerate(self.names):
            params[t, :, t] = rng.uniform(*self.cfg["parameters"][name]["train"])
        seeds = rng.integers(0, 2**31 - 1, size=(n, e))
        return TaskSet(self.names, params, seeds)

    def fixed_tasks(self, points: np.ndarray, episodes: int, seed: int) -> TaskSet:
        """Tasks at given parameter points (rows), ``episodes`` seeded episodes each."""
        rng = np.random.default_rng(seed)
        params = np.repeat(np.asarray(points, dtype=np.float64)[:, None, :], episodes, axis=1)
        return TaskSet(self.names, params, rng.integers(0, 2**31 - 1, size=params.shape[:2]))

    # ------------------------------------------------------------- actions
    def map_actions(self, out: torch.Tensor) -> np.ndarray:
        """Controller outputs (tanh) -> env actions, by the domain's ``action`` rule."""
        kind = self.cfg["action"]
        if kind == "threshold":
            return (out > 0).to(torch.int8).numpy()
        if kind == "argmax":
            return out.argmax(-1).numpy()
        return out.numpy().astype(np.float32)

    # ----------------------------------------------------------- objectives
    def to_min(self, scores: np.ndarray) -> np.ndarray:
        """Natural-sense scores (.., 2) -> pymoo's all-minimised form (the only sign flip)."""
        return scores * self.sign

    def hv_ref(self) -> np.ndarray:
        """Hypervolume reference point in minimised form."""
        return self.to_min(np.array([ob["hv_ref"] for ob in self.objectives], dtype=np.float64))

    def rule_mask(self, scores: np.ndarray, rules) -> np.ndarray:
        """Which rows of natural-sense mean scores (P, 2) satisfy all rules (none: all True)."""
        ok = np.ones(len(scores), dtype=bool)
        for rule in rules:
            col = self.obj_names.index(rule["objective"])
            ok &= _OPS[rule["op"]](scores[:, col], rule["value"])
        return ok

    def safe(self, scores: np.ndarray) -> np.ndarray:
        """Rows meeting the safety rule."""
        return self.rule_mask(scores, self.cfg.get("safety", []))

    def should_stop(self, scores: np.ndarray) -> bool:
        """The stopping rule: some individual meets all its conditions."""
        rules = self.cfg.get("stop", [])
        return bool(rules) and bool(self.rule_mask(scores, rules).any())

    def select_final(self, scores: np.ndarray) -> int:
        """Index of the final network among rows of natural-sense scores (P, 2).

        ``best_performance_among_safe``: the best f1 among rows meeting the safety
        rule; when none does, the best f0 (ties: best f1). ``nearest_origin``: the
        row nearest the origin in minimised form, each objective scaled by its range.
        """
        F = self.to_min(scores)
        if self.cfg["selection"] == "nearest_origin":
            span = np.ptp(F, axis=0)
            span[span == 0] = 1.0
            return int(np.argmin(np.linalg.norm((F - F.min(0)) / span, axis=1)))
        if self.cfg["selection"] != "best_performance_among_safe":
            raise ValueError(f"unknown selection rule {self.cfg['selection']!r}")
        safe = np.flatnonzero(self.safe(scores))
        if len(safe):
            return int(safe[np.argmin(F[safe, 1])])
        return int(np.lexsort((F[:, 1], F[:, 0]))[0])
