"""CartPole and Pendulum with their physics per episode: the batched envs against Gymnasium's own envs, step for step,
after parameter changes; the attribute wrapper (CartPole's derived masses, refusals); the generic vector form."""

import math

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import envs  # noqa: F401
from envs.classic import CARTPOLE, PENDULUM, UPRIGHT
from envs.physics import AttributeParameters, ParameterVectorEnv

CP_POINTS = [  # nominal, each parameter far from it, all at once (CARL's bounds allow these)
    {},
    {"gravity": 2.45, "pole_length": 0.875},
    {"masscart": 1.75, "masspole": 0.025, "force_mag": 2.5},
    {"gravity": 17.15, "masscart": 0.25, "masspole": 0.175, "pole_length": 0.125, "force_mag": 17.5},
]
PD_POINTS = [{}, {"g": 2.5}, {"m": 1.75, "l": 0.25}, {"g": 17.5, "m": 0.25, "l": 1.75}]


def gymnasium_cartpole(params: dict) -> gymnasium.Env:
    """Gymnasium's own CartPole-v1 with its attributes set by hand, the derived two recomputed as its __init__ does."""
    env = gymnasium.make("CartPole-v1")
    u = env.unwrapped
    for k, v in params.items():
        setattr(u, "length" if k == "pole_length" else k, v)  # CARL's length is pole_length here
    u.total_mass = u.masspole + u.masscart
    u.polemass_length = u.masspole * u.length
    return env


def gymnasium_pendulum(params: dict) -> gymnasium.Env:
    env = gymnasium.make("Pendulum-v1")
    for k, v in params.items():
        setattr(env.unwrapped, k, v)
    return env


def full(points, specs):
    return {k: np.array([p.get(k, s.nominal) for p in points]) for k, s in specs.items()}


@pytest.mark.parametrize(
    "env_id,points,specs,reference,sample",
    [
        ("cskill/CartPole-v0", CP_POINTS, CARTPOLE, gymnasium_cartpole, lambda r, n: r.integers(0, 2, n)),
        (
            "cskill/Pendulum-v0",
            PD_POINTS,
            PENDULUM,
            gymnasium_pendulum,
            lambda r, n: r.uniform(-3, 3, (n, 1)).astype(np.float32),  # beyond the torque limit: clipped alike
        ),
    ],
)
def test_the_batched_env_is_gymnasiums_env_step_for_step(env_id, points, specs, reference, sample):
    n = len(points)
    vec = gymnasium.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=AutoresetMode.DISABLED
    )
    rng = np.random.default_rng(3)
    for episode in range(3):  # new episodes at new seeds on the same sub-envs
        seeds = [100 * episode + i for i in range(n)]
        obs, _ = vec.reset(seed=seeds, options={"params": full(points, specs)})
        refs = [reference(p) for p in points]
        want = np.stack([r.reset(seed=s)[0] for r, s in zip(refs, seeds)])
        np.testing.assert_array_equal(obs, want)
        done, steps = np.zeros(n, dtype=bool), 0
        while not done.all():
            a = sample(rng, n)
            obs, rew, term, trunc, _ = vec.step(a)
            steps += 1
            for i in np.flatnonzero(~done):
                o, r, te, tr, _ = refs[i].step(a[i])
                np.testing.assert_array_equal(obs[i], o)
                assert (rew[i], term[i], trunc[i]) == (r, te, tr), (episode, steps, i)
                done[i] = te or tr
            frozen = obs[done].copy()
            assert np.isfinite(obs).all() and np.array_equal(obs[done], frozen)
        assert steps <= gymnasium.spec(env_id).max_episode_steps


def test_info_holds_the_objectives_running_values_from_the_state():
    env = gymnasium.make("cskill/CartPole-v0")
    env.reset(seed=1, options={"params": {"pole_length": 0.3}})
    assert env.unwrapped.length == 0.3
    xs = []
    for _ in range(30):
        *_, term, _, info = env.step(1)
        xs.append(abs(env.unwrapped.state[0]))
        if term:
            break
    assert info["abs_x"] == pytest.approx(np.mean(xs), rel=1e-12)
    env = gymnasium.make("cskill/Pendulum-v0")
    env.reset(seed=2)
    ups, torques = [], []
    for u in [2.0, -5.0, 0.5] * 10:  # -5 is clipped to -2 by the env
        *_, info = env.step(np.array([u], dtype=np.float32))
        th = env.unwrapped.state[0]
        ups.append(abs((th + math.pi) % (2 * math.pi) - math.pi) <= UPRIGHT)
        torques.append(max(-2.0, min(2.0, u)) ** 2)
    assert info["upright"] == pytest.approx(np.mean(ups)) and info["torque_sq"] == pytest.approx(np.mean(torques))


def test_cartpoles_derived_masses_follow_its_parameters():
    """The trap of Gymnasium's CartPole: total_mass and polemass_length are computed once in __init__."""
    env = AttributeParameters(gymnasium.make("CartPole-v1"), {"masspole": (0.01, 1.0), "length": (0.05, 5.0)})
    env.reset(seed=0, options={"params": {"masspole": 0.5, "length": 2.0}})
    u = env.unwrapped
    assert (u.total_mass, u.polemass_length) == (1.5, 1.0)
    env.reset(seed=0)  # a parameter not given is nominal again
    assert (u.masspole, u.length, u.total_mass, u.polemass_length) == (0.1, 0.5, 1.1, 0.05)
    # without the recomputation the dynamics differ: the derivation is not a no-op
    stale = gymnasium.make("CartPole-v1")
    stale.unwrapped.masspole = 0.5
    stale.reset(seed=0)
    env.reset(seed=0, options={"params": {"masspole": 0.5}})
    assert not np.array_equal(stale.step(1)[0], env.step(1)[0])


def test_a_parameter_may_set_an_attribute_of_another_name():
    env = AttributeParameters(gymnasium.make("CartPole-v1"), {"pole": (0.05, 5.0)}, attributes={"pole": "length"})
    env.reset(seed=0, options={"params": {"pole": 2.0}})
    assert (env.unwrapped.length, env.unwrapped.polemass_length) == (2.0, 0.2)
    assert env.parameter_specs["pole"].nominal == 0.5


def test_the_attribute_wrapper_refuses_what_the_env_cannot_be():
    with pytest.raises(ValueError, match="CartPoleEnv has no attribute 'gravty'.*gravity"):
        AttributeParameters(gymnasium.make("CartPole-v1"), {"gravty": (0.1, 100.0)})
    with pytest.raises(ValueError, match="kinematics_integrator is str, not a real number"):
        AttributeParameters(gymnasium.make("CartPole-v1"), {"kinematics_integrator": (0.0, 1.0)})
    with pytest.raises(ValueError, match="gravity = 9.8 is outside its bounds"):
        AttributeParameters(gymnasium.make("CartPole-v1"), {"gravity": (10.0, 20.0)})
    env = AttributeParameters(gymnasium.make("CartPole-v1"), {"gravity": (0.1, 100.0)})
    for params, match in [({"gravity": 0.0}, "outside its physical range"), ({"mass": 1.0}, "unknown parameter")]:
        with pytest.raises(ValueError, match=match):
            env.reset(options={"params": params})
    with pytest.raises(ValueError, match="gravity.*outside"):
        gymnasium.make("cskill/CartPole-v0").reset(options={"params": {"gravity": float("nan")}})


def test_the_vector_form_of_single_envs_plays_each_as_its_single_env():
    """A domain without a batched env: N of Gymnasium's Acrobots, each with its own link masses."""
    bounds = {"LINK_MASS_1": (0.01, 100.0), "LINK_MASS_2": (0.01, 100.0)}
    n = 3
    vec = ParameterVectorEnv(lambda: gymnasium.make("Acrobot-v1"), n, bounds, AutoresetMode.DISABLED)
    masses = {"LINK_MASS_1": np.array([1.0, 0.3, 1.7]), "LINK_MASS_2": np.array([1.0, 1.5, 0.4])}
    obs, _ = vec.reset(seed=[5, 6, 7], options={"params": masses})
    refs = []
    for i in range(n):
        ref = gymnasium.make("Acrobot-v1")
        ref.unwrapped.LINK_MASS_1, ref.unwrapped.LINK_MASS_2 = masses["LINK_MASS_1"][i], masses["LINK_MASS_2"][i]
        np.testing.assert_array_equal(obs[i], ref.reset(seed=5 + i)[0])
        refs.append(ref)
    rng = np.random.default_rng(0)
    for _ in range(40):
        a = rng.integers(0, 3, n)
        obs, rew, *_ = vec.step(a)
        for i in range(n):
            o, r, *_ = refs[i].step(a[i])
            np.testing.assert_array_equal(obs[i], o)
            assert rew[i] == r
    only = vec.reset(options={"params": masses, "reset_mask": np.array([False, True, False])})[0]
    np.testing.assert_array_equal(only[[0, 2]], obs[[0, 2]])  # sub-envs outside the mask keep their state


def heuristic_cartpole(obs):
    return (10 * obs[:, 2] + obs[:, 3] + 0.3 * obs[:, 0] + 0.8 * obs[:, 1] > 0).astype(np.int64)


def heuristic_pendulum(obs):
    """Energy pumping below, a PD hold near the top: a good controller written by hand."""
    c, s, w = obs[:, 0], obs[:, 1], obs[:, 2]
    energy = 0.5 * w**2 / 15 + (c - 1)
    swing = np.where(energy < 0, 2 * np.sign(w + 1e-6), 0.0)
    hold = np.clip(-(8 * np.arctan2(s, c) + 1.5 * w), -2, 2)
    return np.where(c > 0.85, hold, swing)[:, None].astype(np.float32)


@pytest.mark.parametrize("name,policy", [("cartpole", heuristic_cartpole), ("pendulum", heuristic_pendulum)])
def test_a_good_controller_meets_the_stopping_rule_on_the_training_distribution(name, policy):
    """The rule is reachable: a hand-written controller meets it on fresh training-range episodes."""
    from cskill.config import Sampling, load_domain
    from cskill.domain import Domain
    from cskill.evaluation.engine import make_vector_env

    domain = Domain(load_domain(name))
    tasks = domain.validation_tasks(np.random.default_rng(0), 1000, Sampling.per_episode)
    params, seeds = tasks.params.reshape(-1, len(domain.names)), tasks.seeds.ravel()
    n = len(seeds)
    vec = make_vector_env(domain, n)
    obs, _ = vec.reset(seed=seeds.tolist(), options={"params": dict(zip(domain.names, params.T))})
    final, done = {"length": np.zeros(n)}, np.zeros(n, dtype=bool)
    while not done.all():
        obs, _, term, trunc, info = vec.step(policy(obs))
        end = (term | trunc) & ~done
        for k, v in info.items():
            final.setdefault(k, np.zeros(n))[end] = v[end]
        final["length"][end] = vec.unwrapped.t[end]
        done |= end
    mean = np.array([[final["length" if o.source == "length" else o.source[5:]].mean() for o in domain.objectives]])
    assert domain.meets_stop(mean)[0], dict(zip(domain.obj_names, mean[0]))
