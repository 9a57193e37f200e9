"""One shared test every registered domain (env id + conf/domain/*.yaml) must pass; task sampling; rules."""

import dataclasses

import gymnasium
import numpy as np
import pytest

import envs  # noqa: F401
from cskill.config import ConfigError, Sampling, available, load_domain
from cskill.domain import ActionMap, Domain
from cskill.evaluation.engine import RESERVED

DOMAINS = available("domain")


@pytest.mark.parametrize("name", DOMAINS)
def test_domain_config_fits_its_environment(name):
    cfg = load_domain(name)
    domain = Domain(cfg)  # checks names and ranges against the env's parameter_specs
    domain.check_env()  # its info holds the objectives' keys; its batched env plays as its single env
    env = domain.make_env()
    assert domain.n_obs == env.observation_space.shape[0]
    assert domain.max_steps == gymnasium.spec(cfg.env_id).max_episode_steps
    assert set(domain.names) == set(env.get_wrapper_attr("parameter_specs"))
    assert len(cfg.action_labels) in (0, domain.n_act)
    assert not set(domain.metric_names) & (set(RESERVED) | set(domain.names))
    for task in domain.training_tasks(np.random.default_rng(0)).params:
        for params in task:  # every training episode is accepted by the env
            env.reset(seed=0, options={"params": dict(zip(domain.names, params))})


def test_actions_are_derived_from_the_action_space():
    assert Domain(load_domain("fb")).action is ActionMap.threshold
    ll, llc = Domain(load_domain("ll")), Domain(load_domain("llc"))
    assert (ll.action, ll.n_act, llc.action, llc.n_act) == (ActionMap.argmax, 4, ActionMap.tanh, 2)


def test_llc_extends_ll():
    ll, llc = load_domain("ll"), load_domain("llc")
    assert llc.name == "llc" and llc.env_id != ll.env_id and llc.action_labels == ["main", "lateral"]
    assert llc.parameters == ll.parameters and llc.objectives == ll.objectives and llc.stop == ll.stop


def test_unknown_domain_is_named():
    with pytest.raises(ValueError, match="unknown domain 'nope'; available"):
        load_domain("nope")


def test_ranges_outside_the_physics_or_inconsistent_are_refused():
    cfg = load_domain("fb")
    bad = dataclasses.replace(
        cfg,
        parameters={**cfg.parameters, "gravity": dataclasses.replace(cfg.parameters["gravity"], general=[-1.0, 1.75])},
    )
    with pytest.raises(ConfigError, match="gravity"):
        Domain(bad)
    fwd = dataclasses.replace(cfg.parameters["fwd"], train=[6.0, 4.0])
    inverted = dataclasses.replace(cfg, parameters={**cfg.parameters, "fwd": fwd})
    with pytest.raises(ConfigError, match="fwd.train"):
        Domain(inverted)
    with pytest.raises(ConfigError, match="unknown env id"):
        Domain(dataclasses.replace(cfg, env_id="cskill/Nothing-v0"))


def test_paper_sampling_a_fresh_value_per_episode_and_shared_seeds(fb_domain):
    tasks = fb_domain.training_tasks(np.random.default_rng(3))
    nominal = fb_domain.nominal()
    assert tasks.params.shape == (4, 5, 4)
    for t, name in enumerate(fb_domain.names):
        lo, hi = fb_domain.cfg.parameters[name].train
        values = tasks.params[t, :, t]
        assert len(np.unique(values)) == 5 and ((values >= lo) & (values <= hi)).all()
        others = np.delete(tasks.params[t], t, axis=1)
        assert (others == np.delete(nominal, t)).all()
    assert (tasks.seeds == tasks.seeds[0]).all() and len(np.unique(tasks.seeds[0])) == 5


def test_per_task_sampling_is_the_named_ablation(fb_domain):
    tasks = fb_domain.training_tasks(np.random.default_rng(3), Sampling.per_task)
    for t in range(4):
        assert len(np.unique(tasks.params[t, :, t])) == 1
    assert (tasks.seeds == tasks.seeds[0]).all()


def test_validation_tasks_are_fresh_training_draws(fb_domain, ll_domain):
    v = fb_domain.validation_tasks(np.random.default_rng(9), 100, Sampling.per_episode)
    assert v.n_episodes == 100 and v.n_tasks == 20
    assert ll_domain.validation_tasks(np.random.default_rng(9), 100, Sampling.per_episode).n_episodes == 105


def test_selection_and_stopping_rules(fb_domain):
    scores = np.array([[0.0, 10.0], [0.0, 15.0], [3.0, 30.0]])
    assert fb_domain.select_final(scores) == 1  # safe and best pipes; the unsafe 30 is ignored
    assert fb_domain.select_final(np.array([[2.0, 5.0], [1.0, 1.0], [1.0, 3.0]])) == 2  # none safe
    assert fb_domain.meets_stop(np.array([[0.0, 22.0], [0.02, 30.0], [0.0, 21.9]])).tolist() == [True, False, False]


def test_nearest_origin_selection_by_hand(fb_domain):
    cfg = dataclasses.replace(fb_domain.cfg, selection=type(fb_domain.cfg.selection).nearest_origin)
    d = Domain(cfg)
    # minimised form: hits as is, pipes negated. Rows (hits, pipes): (0, 10) (10, 30) (4, 26)
    # normalised: (0, 1), (1, 0), (0.4, 0.2) -> distances 1, 1, 0.447: the third
    assert d.select_final(np.array([[0.0, 10.0], [10.0, 30.0], [4.0, 26.0]])) == 2


def test_objective_sign_one_conversion_each_way(fb_domain, ll_domain):
    s = np.array([[3.0, 20.0]])
    np.testing.assert_array_equal(fb_domain.to_min(s), [[3.0, -20.0]])  # hits min, pipes max
    np.testing.assert_array_equal(ll_domain.to_min(s), [[-3.0, 20.0]])  # reward max, landing time min
    np.testing.assert_array_equal(fb_domain.from_min(fb_domain.to_min(s)), s)
