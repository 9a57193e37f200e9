"""Per-generation numbers: best and median of each objective, hypervolume, counts of safe individuals."""

from __future__ import annotations

import numpy as np
from pymoo.indicators.hv import HV

from cskill.domain import Domain


def hypervolume(domain: Domain, scores: np.ndarray) -> float:
    """Hypervolume of natural-sense scores (P, 2) in minimised form, w.r.t. the domain's ``hv_ref``."""
    return float(HV(ref_point=domain.hv_ref())(domain.to_min(scores)))


def generation_stats(domain: Domain, population: np.ndarray, evaluated: np.ndarray) -> dict[str, float]:
    """``train/``: the population's scores as the protocol keeps them; ``eval/``: this generation's episodes."""
    stats: dict[str, float] = {}
    for prefix, scores in (("train", population), ("eval", evaluated)):
        for j, name in enumerate(domain.obj_names):
            stats[f"{prefix}/{name}_best"] = domain.best(scores, j)
            stats[f"{prefix}/{name}_median"] = float(np.median(scores[:, j]))
    stats["train/hypervolume"] = hypervolume(domain, population)
    stats["train/n_safe"] = int(domain.safe(population).sum())
    stats["eval/n_meet_stop"] = int(domain.meets_stop(evaluated).sum())
    return stats
