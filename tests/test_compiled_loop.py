"""Flappy Ball's compiled rollout loop (the network and the physics steps between episode ends in one numba loop)
gives exactly the step-by-step engine's tables."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from cskill.config import load_domain
from cskill.domain import Domain, TaskSet
from cskill.evaluation import Genomes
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
            fast = rollout(domain, Genomes(arch, genomes.astype(np.float32)), ts, compiled=True)
            slow = rollout(domain, Genomes(arch, genomes.astype(np.float32)), ts, compiled=False)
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
        rollout(fb_domain, Genomes("cs", genomes), tasks, compiled=True)


def test_the_compiled_loop_is_the_default_and_a_setting_of_the_evaluator(fb_domain, tmp_path):
    """On by default for every evaluator; ``evaluator.compiled_loop=false`` reaches the worker processes; a real
    training run gives the same per-generation tables both ways."""
    from cskill.config import EvaluatorConfig, TrainConfig
    from cskill.evaluation import make_evaluator
    from cskill.trainer import Trainer

    assert EvaluatorConfig().compiled_loop is True
    assert make_evaluator(fb_domain, 1).compiled is True
    off = make_evaluator(fb_domain, 2, EvaluatorConfig(compiled_loop=False))
    try:
        assert off.compiled is False
    finally:
        off.close()
    tables = {}
    for on in (True, False):
        cfg = TrainConfig(domain=load_domain("fb"), workers=1, validation_episodes=4)
        cfg.evolution.population, cfg.evolution.generations, cfg.log.progress = 8, 2, False
        cfg.evaluator.compiled_loop = on
        Trainer(cfg, tmp_path / str(on)).run()
        tables[on] = [dict(np.load(f)) for f in sorted((tmp_path / str(on) / "tables").glob("gen_*.npz"))]
    assert len(tables[True]) == 2 and [t.keys() for t in tables[True]] == [t.keys() for t in tables[False]]
    for fast, slow in zip(tables[True], tables[False]):
        for k in fast:
            np.testing.assert_array_equal(fast[k], slow[k], err_msg=k)


def test_flappy_balls_named_state_is_its_kernels_arguments_and_ends_in_the_contracts_rewards_and_observations():
    """The envs.compiled contract as Flappy Ball implements it: the state's names are the kernels' arguments
    after (actions, moving), in order, and its last two are what a compiled loop reads."""
    import inspect

    from gymnasium.vector import AutoresetMode

    from envs.compiled import OBS, REWARDS, CompiledEnv, CompiledStep
    from envs.flappy_ball import fused

    kernels = ((fused.AUTHORS_STATE, fused.step_observe_authors), (fused.CORRECTED_STATE, fused.step_observe))
    for names, kernel in kernels:
        assert list(names) == list(inspect.signature(kernel.py_func).parameters)[2:]
        assert (names[REWARDS], names[OBS]) == ("rewards", "obs")
    for rules in ("authors", "corrected"):
        env = gymnasium.make_vec(
            "cskill/FlappyBall-v0", 4, "vector_entry_point", rules=rules, autoreset_mode=AutoresetMode.DISABLED
        )
        assert isinstance(env.unwrapped, CompiledEnv)
        env.reset(seed=0)
        offer = env.unwrapped.compiled()
        assert isinstance(offer, CompiledStep) and offer.moving.all() and offer.steps > 100
        assert len(offer.state) == len(fused.AUTHORS_STATE if rules == "authors" else fused.CORRECTED_STATE)
        assert offer.state[OBS].shape == (4, 6) and offer.state[OBS].dtype == np.float32
        assert offer.state[REWARDS].shape == (4,) and offer.state[REWARDS].dtype == np.float64
        assert offer.state[fused.AUTHORS_STATE.index("vx")] is env.unwrapped.sim.vx
        env.close()
