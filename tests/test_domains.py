"""One shared test every registered domain (env id + conf/domain/*.yaml) must pass."""

import gymnasium
import numpy as np
import pytest

import envs  # noqa: F401
from cskill.config import CONF_DIR, available, load_domain_cfg
from cskill.domain import Domain

DOMAINS = available("domain", str(CONF_DIR))


@pytest.mark.parametrize("name", DOMAINS)
def test_domain_config_matches_its_environment(name):
    cfg = load_domain_cfg(name)
    domain = Domain(cfg)
    env = gymnasium.make(cfg["env_id"], **cfg["env_kwargs"]).unwrapped
    assert env.observation_space.shape == (cfg["obs_size"],)
    space = env.action_space
    n_act = space.n if cfg["action"] in ("threshold", "argmax") and hasattr(space, "n") else space.shape[0]
    assert n_act == cfg["n_actions"]
    specs = env.parameter_specs
    assert set(cfg["parameters"]) == set(specs)
    for pname, p in cfg["parameters"].items():
        lo, hi = specs[pname].bounds
        assert p["nominal"] == pytest.approx(specs[pname].nominal)
        assert lo <= p["general"][0] <= p["train"][0] <= p["nominal"] <= p["train"][1] <= p["general"][1] <= hi
    tasks = domain.training_tasks(np.random.default_rng(0))
    assert tasks.n_tasks == len(specs) and tasks.seeds.shape[1] == cfg["episodes_per_task"]
    for t in range(tasks.n_tasks):  # task t varies parameter t only, within its training range
        varied = np.flatnonzero(tasks.params[t, 0] != domain.nominal())
        assert varied.tolist() in ([t], [])
        env.reset(seed=int(tasks.seeds[t, 0]), options={"params": dict(zip(tasks.names, tasks.params[t, 0]))})


def test_unknown_domain_is_named():
    with pytest.raises(ValueError, match="unknown domain 'nope'; available"):
        load_domain_cfg("nope")


def test_selection_rule(fb_domain):
    scores = np.array([[0.0, 10.0], [0.0, 15.0], [3.0, 30.0]])
    assert fb_domain.select_final(scores) == 1  # safe and best pipes; the unsafe 30 is ignored
    assert fb_domain.select_final(np.array([[2.0, 5.0], [1.0, 1.0], [1.0, 3.0]])) == 2  # none safe
    assert fb_domain.should_stop(np.array([[0.0, 22.0]])) and not fb_domain.should_stop(np.array([[0.02, 30.0]]))
