"""Flappy Ball's compiled rollout loop (the network and the physics steps between episode ends in one numba loop)
gives exactly the step-by-step engine's tables."""

from __future__ import annotations

import numpy as np
import pytest

from cskill.config import load_domain
from cskill.domain import Domain, TaskSet
from cskill.evaluation.engine import GenomePlayer, rollout
from cskill.networks import count_params


@pytest.mark.parametrize("rules", ["authors", "corrected"])
def test_the_compiled_loop_gives_the_step_by_step_tables(rules):
    """Every column of every episode's row, for cs, c and s, with memory carried across a task's episodes (a
    generation's 4 tasks of 5 episodes, and 2 tasks of 3), on both games."""
    cfg = load_domain("fb")
    cfg.env_kwargs = {"rules": rules}
    domain = Domain(cfg)
    tasks = domain.training_tasks(np.random.default_rng(3))
    uneven = TaskSet(tasks.names, tasks.params[:2, :3], tasks.seeds[:2, :3])
    for arch in ("cs", "c", "s"):
        genomes = np.random.default_rng(1).normal(0, 0.5, (6, count_params(arch, domain.n_obs, domain.n_act)))
        for ts in (tasks, uneven):
            fast = rollout(domain, arch, genomes.astype(np.float32), ts, compiled=True)
            slow = rollout(domain, arch, genomes.astype(np.float32), ts, compiled=False)
            assert fast.keys() == slow.keys()
            for k in fast:
                np.testing.assert_array_equal(fast[k], slow[k], err_msg=f"{arch} {rules}: column {k}")
            assert len(set(slow["f0"].tolist())) > 3  # the genomes do not all play alike


def test_the_compiled_loop_is_offered_only_where_it_applies(fb_domain, ll_domain):
    genomes = np.zeros((1, count_params("s", fb_domain.n_obs, fb_domain.n_act)), np.float32)
    assert GenomePlayer(fb_domain, "s", genomes, 1).compiled_runner() is not None
    assert GenomePlayer(fb_domain, "s", genomes, 1, backend="torch").compiled_runner() is None  # the reference
    genomes = np.zeros((1, count_params("s", ll_domain.n_obs, ll_domain.n_act)), np.float32)
    assert GenomePlayer(ll_domain, "s", genomes, 1).compiled_runner() is None  # Discrete actions, Box2D physics


def test_a_nan_network_in_the_compiled_loop_is_the_engines_clear_error(fb_domain):
    genomes = np.full((2, count_params("cs", fb_domain.n_obs, fb_domain.n_act)), np.nan, np.float32)
    tasks = fb_domain.training_tasks(np.random.default_rng(0))
    with pytest.raises(FloatingPointError, match="output NaN"):
        rollout(fb_domain, "cs", genomes, tasks, compiled=True)
