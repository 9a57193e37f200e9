"""The batched Flappy Ball equals N single envs, autoreset included."""

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import envs  # noqa: F401
from tests.helpers import sync_vector

ID = "cskill/FlappyBall-v0"


def test_make_vec_returns_the_batched_simulator():
    vec = gymnasium.make_vec(ID, num_envs=5, vectorization_mode="vector_entry_point")
    assert type(vec.unwrapped).__name__ == "FlappyBallVectorEnv"
    assert vec.observation_space.shape == (5, 6) and vec.single_action_space.n == 2


def test_vector_equals_single_envs_with_autoreset():
    n, seed = 6, 11
    params = {"flap": np.linspace(-21, -3, n), "gravity": np.linspace(0.25, 1.75, n)}
    vec = gymnasium.make_vec(ID, num_envs=n, vectorization_mode="vector_entry_point")
    ref = sync_vector(ID, n, params)
    obs_v, info_v = vec.reset(seed=seed, options={"params": params})
    obs_r, _ = ref.reset(seed=seed)
    np.testing.assert_array_equal(obs_v, obs_r)
    rng = np.random.default_rng(0)
    for t in range(1100):  # two autoresets (NEXT_STEP, with nominal parameters as for a single env)
        a = (rng.random((n, 2)) < [0.15, 0.4]).astype(np.int8)
        ov, rv, tv, uv, iv = vec.step(a)
        orf, rr, tr, ur, ir = ref.step(a)
        np.testing.assert_array_equal(ov, orf, err_msg=f"step {t}")
        np.testing.assert_array_equal(rv, rr)
        np.testing.assert_array_equal(uv, ur)
        np.testing.assert_array_equal(tv, tr)
        np.testing.assert_array_equal(iv["hits"], ir["hits"])
        np.testing.assert_array_equal(iv["pipes"], ir["pipes"])
    assert uv.sum() == 0 and iv["hits"].sum() > 0


def test_balls_that_share_a_seed_share_its_course_and_go_on_as_their_own_generators():
    """A course is drawn once per seed (a population plays shared seeds); each ball's generator is still its
    own: the autoresets after a shared-seed episode, and a fresh env's unseeded reset, are single envs' own."""
    seeds, n = [4, 4, 9, 4, 9], 5
    vec = gymnasium.make_vec(ID, num_envs=n, vectorization_mode="vector_entry_point")
    ref = sync_vector(ID, n)
    np.testing.assert_array_equal(vec.reset(seed=seeds)[0], ref.reset(seed=seeds)[0])
    courses = vec.unwrapped.sim.gaps.copy()
    assert (courses[0] == courses[1]).all() and (courses[2] == courses[4]).all() and (courses[0] != courses[2]).any()
    a = np.zeros((n, 2), np.int8)
    for t in range(1001):  # two autoresets, each drawn from the ball's generator where its last episode left it
        ov, rv, *_ = vec.step(a)
        orf, rr, *_ = ref.step(a)
        np.testing.assert_array_equal(ov, orf, err_msg=f"step {t}")
        np.testing.assert_array_equal(rv, rr)
    again = vec.unwrapped.sim.gaps
    assert (again[0] == again[1]).all() and (again[0] != courses[0]).any()  # the same generators, gone on
    fresh = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point")
    fresh.reset()  # never seeded: the OS's entropy, a new course each time
    first = fresh.unwrapped.sim.gaps.copy()
    fresh.reset()
    assert not np.array_equal(first, fresh.unwrapped.sim.gaps) and not np.array_equal(first[0], first[1])


def test_disabled_autoreset_partial_reset():
    vec = gymnasium.make_vec(
        ID, num_envs=3, vectorization_mode="vector_entry_point", autoreset_mode=AutoresetMode.DISABLED
    )
    vec.reset(seed=0)
    for _ in range(500):
        obs, r, te, tr, info = vec.step(np.zeros((3, 2), np.int8))
    assert tr.all()
    frozen, *_ = vec.step(np.ones((3, 2), np.int8))
    np.testing.assert_array_equal(frozen, obs)
    mask = np.array([False, True, False])
    new, info = vec.reset(seed=[None, 7, None], options={"reset_mask": mask, "params": {"gravity": 0.5}})
    single, _ = gymnasium.make(ID).reset(seed=7, options={"params": {"gravity": 0.5}})
    np.testing.assert_array_equal(new[1], single)
    np.testing.assert_array_equal(new[0], obs[0])
    assert info["params"]["gravity"][1] == 0.5


def test_bad_reset_options_are_refused():
    vec = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="reset_mask"):
        vec.reset(options={"reset_mask": np.ones(3, bool)})
    with pytest.raises(ValueError, match="'drag'"):
        vec.reset(options={"params": {"drag": [1.0, 99.0]}})
    with pytest.raises(ValueError, match="expected 2 seeds"):
        vec.reset(seed=[1, 2, 3])


def _both_engines(n, seed, params, rules="authors"):
    out = []
    for engine in ("fused", "pymunk"):
        env = gymnasium.make_vec(
            ID,
            num_envs=n,
            vectorization_mode="vector_entry_point",
            engine=engine,
            autoreset_mode=AutoresetMode.DISABLED,
            rules=rules,
        )
        out.append((env, env.reset(seed=seed, options={"params": params})[0]))
    return out


@pytest.mark.parametrize("rules", ["authors", "corrected"])
def test_fused_engine_equals_the_pymunk_engine_ball_for_ball(rules):
    """The closed-form collision test is bound to pymunk's over many contacts in the generalization box."""
    n, rng = 512, np.random.default_rng(5)
    params = {
        "flap": rng.uniform(-21, -3, n),
        "fwd": rng.uniform(1.25, 8.75, n),
        "gravity": rng.uniform(0.25, 1.75, n),
        "drag": rng.uniform(0.25, 1.75, n),
    }
    (fused, of), (pym, op) = _both_engines(n, 3, params, rules)
    np.testing.assert_array_equal(of, op)
    for t in range(500):
        a = rng.random((n, 2)) < [0.12, 0.35]
        of, rf, _, uf, inf = fused.step(a)
        op, rp, _, up, inp = pym.step(a)
        np.testing.assert_array_equal(of, op, err_msg=f"step {t}")
        np.testing.assert_array_equal(rf, rp)
        np.testing.assert_array_equal(uf, up)
        for k in ("hits", "pipes", "pipe_hits", "offscreen_steps"):
            np.testing.assert_array_equal(inf[k], inp[k], err_msg=k)
    assert inf["pipe_hits"].sum() > 50_000 and inf["pipes"].sum() > 200 and inf["offscreen_steps"].sum() > 100_000
    sf, sp = fused.unwrapped.sim, pym.unwrapped.sim
    np.testing.assert_array_equal(sf.n_removed, sp.n_removed)
    if rules == "authors":
        np.testing.assert_array_equal(sf.px, sp.px)  # every pipe's x, the removal quirk's delays included
        np.testing.assert_array_equal(sf.removed_track, sp.removed_track)  # where each pipe left the list
        assert sf.n_removed.sum() > 5 * n


@pytest.mark.parametrize(
    "rules,gap_offset,expect_hit",
    [
        ("corrected", -65 + 14, False),
        ("corrected", -65 + 13.9, True),
        ("corrected", -65 + 14.1, False),
        ("corrected", 65 - 14, False),
        ("corrected", 65 - 13.9, True),
        ("authors", -65 + 13.9991, False),
        ("authors", -65 + 13.9989, True),
        ("authors", 65 - 13.9991, False),
        ("authors", 65 - 13.9989, True),
    ],
)
def test_fused_engine_is_strict_at_the_radius_as_pymunk(rules, gap_offset, expect_hit):
    """Ball held at a fixed distance from a pipe edge (top, then bottom pipe) through the pipe, both engines."""
    hits = []
    for env, _ in _both_engines(1, 2, {}, rules):
        sim = env.unwrapped.sim
        centre = sim.gaps[0, 0]
        while sim.n_passed[0] == 0:
            sim.y[0], sim.vy[0] = centre + gap_offset, -1.0  # vy -1 + gravity 1 = 0: y stays
            env.step(np.array([[0, 1]], dtype=np.int8))
        hits.append(int(sim.hits[0]))
    assert hits[0] == hits[1] and (hits[0] > 0) == expect_hit
