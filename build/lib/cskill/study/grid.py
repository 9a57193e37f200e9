"""The study's test grid: every combination of equally spaced values over the generalization ranges."""

from __future__ import annotations

import itertools

import numpy as np

from cskill.domain import Domain, TaskSet


def grid_points(domain: Domain, steps: int | None = None) -> np.ndarray:
    """All combinations of ``steps`` equally spaced values per parameter over its ``general`` range."""
    axes = []
    for name in domain.names:
        p = domain.cfg.parameters[name]
        axes.append(np.linspace(p.general[0], p.general[1], steps or p.grid_steps))
    return np.array(list(itertools.product(*axes)), dtype=np.float64)


def study_tasks(
    domain: Domain,
    seed: int,
    steps: int | None = None,
    episodes: int | None = None,
    options: dict[str, str] | None = None,
) -> TaskSet:
    """The study's paired test episodes: one task (fresh memory) per grid point, all with reset ``options``."""
    return domain.fixed_tasks(grid_points(domain, steps), episodes or domain.cfg.general_episodes, seed, options)


def study_variants(domain: Domain) -> dict[str, dict[str, str]]:
    """The domain's study variants (name -> reset options); one unnamed variant when it has none."""
    return {k: dict(v) for k, v in domain.cfg.study_variants.items()} or {"": {}}
