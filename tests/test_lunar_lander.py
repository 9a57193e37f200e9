"""LunarLander with per-instance parameters: Gymnasium parity, isolation, physical effects, batching."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401
from tests.helpers import sync_vector

ID, CID = "cskill/LunarLander-v0", "cskill/LunarLanderContinuous-v0"


@pytest.mark.parametrize("continuous", [False, True])
def test_nominal_equals_gymnasium_step_for_step(continuous):
    mine = gymnasium.make(CID if continuous else ID)
    ref = gymnasium.make("LunarLander-v3", continuous=continuous)
    rng = np.random.default_rng(1)
    steps = 0
    for seed in range(4):
        a, _ = mine.reset(seed=seed)
        b, _ = ref.reset(seed=seed)
        np.testing.assert_array_equal(a, b)
        done = False
        while not done:
            act = rng.uniform(-1, 1, 2).astype(np.float32) if continuous else int(rng.choice(4, p=[0.3, 0.2, 0.3, 0.2]))
            a, ra, ta, ua, _ = mine.step(act)
            b, rb, tb, ub, _ = ref.step(act)
            np.testing.assert_array_equal(a, b)
            assert (ra, ta, ua) == (rb, tb, ub)
            done = tb or ub
            steps += 1
    assert steps > 300


def _world(env) -> list[tuple]:
    """Everything Box2D holds of an env's world: bodies, their fixtures and shapes, joints, in creation order."""
    out = []
    for b in env.world.bodies:
        out.append((b.type, *b.position, b.angle, b.mass, b.inertia, *b.localCenter, *b.linearVelocity))
        out.append((b.angularVelocity, b.awake, getattr(b, "ground_contact", None)))
        for f in b.fixtures:
            s = f.shape
            out.append((f.density, f.friction, f.restitution, f.filterData.categoryBits, f.filterData.maskBits))
            out.append((type(s).__name__, s.radius, tuple(map(tuple, s.vertices)), getattr(s, "hasVertex0", None)))
    for j in env.world.joints:
        out.append((*j.anchorA, *j.anchorB, j.lowerLimit, j.upperLimit, j.motorEnabled, j.limitEnabled, j.angle))
        out.append((j.GetMotorTorque(1.0), j.motorSpeed, j.speed, j.bodyA == env.lander))
    return out


def test_the_world_is_built_as_gymnasiums_reset_builds_it():
    """Our reset builds each episode's world with Box2D definitions made once; Gymnasium's builds them anew.
    The worlds are the same, body for body and fixture for fixture, and so are the generators after them."""
    mine, ref = gymnasium.make(ID).unwrapped, gymnasium.make("LunarLander-v3").unwrapped
    for seed in (0, 1, 2, 17, 123, 2**31 - 1):
        np.testing.assert_array_equal(mine.reset(seed=seed)[0], ref.reset(seed=seed)[0])
        assert _world(mine) == _world(ref) and len(_world(mine)) == 2 * (4 + 11 + 3 + 2)  # bodies, fixtures, joints
        assert (mine.sky_polys, mine.helipad_x1, mine.helipad_x2) == (ref.sky_polys, ref.helipad_x1, ref.helipad_x2)
        assert mine.np_random.bit_generator.state == ref.np_random.bit_generator.state
    mine.reset(), ref.reset()  # no seed: both go on from their generators
    assert _world(mine) == _world(ref)


def test_instances_keep_their_own_physics_when_stepped_in_turn():
    def play(envs_, n=60):
        outs = [[e.reset(seed=3, options={"params": p})[0]] for e, p in envs_]
        for _ in range(n):
            for out, (e, _) in zip(outs, envs_):
                out.append(e.step(2)[0])
        return [np.array(o) for o in outs]

    weak, strong = {"main": 10.0, "mass": 12.0}, {"main": 30.0, "mass": 4.0}
    together = play([(gymnasium.make(ID), weak), (gymnasium.make(ID), strong)])
    alone_weak = play([(gymnasium.make(ID), weak)])[0]
    alone_strong = play([(gymnasium.make(ID), strong)])[0]
    np.testing.assert_array_equal(together[0], alone_weak)
    np.testing.assert_array_equal(together[1], alone_strong)
    assert not np.array_equal(alone_weak, alone_strong)
    import gymnasium.envs.box2d.lunar_lander as gll

    assert gll.MAIN_ENGINE_POWER == 13.0 and gll.SIDE_ENGINE_POWER == 0.6  # nothing global was touched


def _velocity_change(params, action, seed=0):
    """Velocity/angular velocity change of one step with ``action`` minus that of a no-op step."""
    out = []
    for a in (action, 0):
        env = gymnasium.make(ID).unwrapped
        env.reset(seed=seed, options={"params": params})
        v0, w0 = tuple(env.lander.linearVelocity), env.lander.angularVelocity
        env.step(a)
        v1, w1 = tuple(env.lander.linearVelocity), env.lander.angularVelocity
        out.append((v1[0] - v0[0], v1[1] - v0[1], w1 - w0))
    return np.subtract(out[0], out[1]), env


def test_mass_sets_the_hull_mass_against_gymnasiums_own():
    ref = gymnasium.make("LunarLander-v3").unwrapped
    ref.reset(seed=0)
    for mass in (4.0, 8.0, 12.0):
        env = gymnasium.make(ID).unwrapped
        env.reset(seed=0, options={"params": {"mass": mass}})
        assert env.lander.mass == pytest.approx(ref.lander.mass * mass / 8.0, rel=1e-9)
        assert env.legs[0].mass == pytest.approx(ref.legs[0].mass)


def test_main_power_gives_proportional_upward_kick_and_mass_divides_it():
    base, _ = _velocity_change({}, 2)
    strong, _ = _velocity_change({"main": 30.0}, 2)
    heavy, _ = _velocity_change({"mass": 12.0}, 2)
    assert base[1] > 0
    assert strong[1] / base[1] == pytest.approx(1.5, rel=0.02)
    assert heavy[1] < base[1]
    ref = gymnasium.make("LunarLander-v3").unwrapped
    ref.reset(seed=0)
    m_nominal = ref.lander.mass
    # impulse / mass: the heavier hull's kick is smaller by about the mass ratio (legs are joined)
    assert heavy[1] / base[1] == pytest.approx(m_nominal / (m_nominal * 1.5), rel=0.1)


def test_side_power_gives_more_angular_acceleration():
    base, _ = _velocity_change({}, 1)
    strong, _ = _velocity_change({"side": 1.5}, 1)
    assert abs(base[2]) > 0
    assert strong[2] / base[2] == pytest.approx(1.5, rel=0.05)


def test_parameter_validation():
    env = gymnasium.make(ID)
    with pytest.raises(ValueError, match=r"'mass' = 0.0 is outside.*\[0.5, 40.0\]"):
        env.reset(options={"params": {"mass": 0.0}})
    with pytest.raises(ValueError, match="unknown parameter"):
        env.reset(options={"params": {"gravity": -5.0}})
    with pytest.raises(ValueError, match="'main'"):
        env.reset(options={"params": {"main": float("nan")}})


def test_env_checker_and_render():
    check_env(gymnasium.make(ID).unwrapped, skip_render_check=True)
    env = gymnasium.make(ID, render_mode="rgb_array")
    env.reset(seed=0, options={"params": {"main": 25.0}})
    env.step(2)
    frame = env.render()
    assert frame.shape == (400, 600, 3) and frame.std() > 0


def _compare_vector_with_singles(
    continuous: bool, steps: int = 400, draw_block: int | None = None, memory: bool = True
) -> int:
    """Step the batched env and a SyncVectorEnv of single envs side by side; return the episode ends.

    ``memory``: the batched env reads and pushes its hulls in memory (``body_memory``; the single envs go
    through pybox2d), else it too goes through pybox2d."""
    n, id_ = 5, (CID if continuous else ID)
    params = {"main": np.linspace(12, 28, n), "side": np.linspace(0.6, 1.4, n), "mass": np.linspace(5, 11, n)}
    vec = gymnasium.make_vec(
        id_,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        **({} if draw_block is None else {"draw_block": draw_block}),
    )
    assert vec.unwrapped.body_memory  # this Box2D build is the one body_memory knows: the fast path is tested
    vec.unwrapped.body_memory = memory
    ref = sync_vector(id_, n, params)
    ov, _ = vec.reset(seed=7, options={"params": params})
    np.testing.assert_array_equal(ov, ref.reset(seed=7)[0])
    rng = np.random.default_rng(0)
    ends = touches = 0
    for t in range(steps):
        if continuous:
            a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        else:
            a = rng.choice(4, size=n, p=[0.25, 0.2, 0.35, 0.2])
        ov, rv, tv, uv, _ = vec.step(a)
        orf, rr, tr, ur, _ = ref.step(a)
        np.testing.assert_array_equal(ov, orf, err_msg=f"step {t}")
        np.testing.assert_array_equal(rv, rr)
        np.testing.assert_array_equal(tv, tr)
        np.testing.assert_array_equal(uv, ur)
        ends += int(tv.sum() + uv.sum())
        touches += int((orf[:, 6:8] > 0).sum())
    assert touches > 0  # legs touched down: the contact flags were compared too
    return ends


@pytest.mark.parametrize("memory", [True, False], ids=["in-memory", "swig"])
@pytest.mark.parametrize("continuous", [False, True])
def test_vector_equals_sync_vector_of_single_envs_with_autoreset(continuous, memory):
    assert _compare_vector_with_singles(continuous, memory=memory) >= 5  # autoresets happened


def test_vector_draws_ahead_yet_leaves_each_generator_where_the_single_env_would():
    # blocks of 3 steps: many refills and mid-block rewinds before each autoreset's terrain draws
    assert _compare_vector_with_singles(False, steps=250, draw_block=3) >= 5
    vec = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point").unwrapped
    single = gymnasium.make(ID).unwrapped
    vec.reset(seed=[4, 5]), single.reset(seed=4)
    for _ in range(10):
        vec.step(np.array([2, 0])), single.step(2)
    vec._sync_generator(0)
    assert vec.landers[0].np_random.bit_generator.state == single.np_random.bit_generator.state


def test_vector_reseeds_a_recurring_seed_as_a_new_gymnasium_generator():
    # the batched landers set their generator to a seed's initial state (cached) instead of making a new one
    from gymnasium.utils import seeding

    from envs.lunar_lander.vector import _initial_state

    vec = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point").unwrapped
    actions = np.random.default_rng(1).integers(0, 4, (3, 40, 2))
    for seeds, acts in zip(([3, 3], [3, 9], [9, 3]), actions):  # the same seeds again, on either lander
        obs, _ = vec.reset(seed=seeds)
        singles = [gymnasium.make(ID).unwrapped for _ in seeds]
        np.testing.assert_array_equal(obs, [e.reset(seed=s)[0] for e, s in zip(singles, seeds)])
        for a in acts:
            obs, *_ = vec.step(a)
            np.testing.assert_array_equal(obs, [e.step(int(x))[0] for e, x in zip(singles, a)])
        for i, (e, s) in enumerate(zip(singles, seeds)):
            vec._sync_generator(i)
            assert vec.landers[i].np_random.bit_generator.state == e.np_random.bit_generator.state
            assert vec.landers[i].np_random_seed == e.np_random_seed == s
    assert _initial_state(3) == seeding.np_random(3)[0].bit_generator.state  # the cache was not changed by use


def test_vector_refuses_invalid_actions():
    vec = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="in 0..3"):
        vec.step(np.array([0, 4]))
    with pytest.raises(ValueError, match="wind"):
        gymnasium.make(ID, enable_wind=True)


def test_vector_truncates_at_the_time_limit():
    vec = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=5)
    vec.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, _ = vec.step(np.zeros(2, dtype=np.int64))
    assert trunc.all() and not term.any()


def test_the_batched_heuristic_is_gymnasiums_own():
    """Action for action on random and on played states, and episode for episode against Gymnasium's heuristic
    driving our single env (its physics set per episode)."""
    from gymnasium.envs.box2d.lunar_lander import heuristic

    from envs.lunar_lander.reference import heuristic_actions, heuristic_reference

    rng = np.random.default_rng(0)
    states = rng.normal(0, 0.6, size=(5000, 8)).astype(np.float32)
    states[:, 6:] = rng.random((5000, 2)) < 0.2
    env = gymnasium.make("cskill/LunarLander-v0")
    np.testing.assert_array_equal(heuristic_actions(states), [heuristic(env, s) for s in states])
    params = np.array([[20.0, 1.0, 8.0], [12.0, 0.6, 11.0], [28.0, 1.4, 4.5], [10.0, 0.5, 12.0]])
    seeds = np.array([3, 4, 5, 6])
    got = heuristic_reference(("main", "side", "mass"), params, seeds, workers=1, chunk=3)
    for i in range(4):
        obs, _ = env.reset(seed=int(seeds[i]), options={"params": dict(zip(("main", "side", "mass"), params[i]))})
        ret, n, done = 0.0, 0, False
        while not done:
            obs, r, term, trunc, _ = env.step(heuristic(env, obs))
            ret, n, done = ret + r, n + 1, term or trunc
        assert got["length"][i] == n and got["return"][i] == pytest.approx(ret, abs=1e-9)
    assert got["return"][0] > 200  # nominal physics: Gymnasium's heuristic lands
    cont = gymnasium.make("cskill/LunarLanderContinuous-v0")
    np.testing.assert_array_equal(heuristic_actions(states, continuous=True), [heuristic(cont, s) for s in states])


def test_body_memory_reads_and_pushes_a_hull_as_pybox2d_does():
    """The in-memory reads and impulses against pybox2d's on a real lander's hull mid-flight, bit for bit;
    and an asleep body is woken by an impulse as Box2D wakes it."""
    from envs.lunar_lander import body_memory

    assert body_memory.available()
    env = gymnasium.make(ID).unwrapped
    env.reset(seed=3)
    for _ in range(30):
        env.step(2)
    hull = env.lander
    addresses, raw = np.array([body_memory.address(hull)]), np.zeros((1, 10))
    body_memory.read_states(addresses, raw)
    p, v = hull.position, hull.linearVelocity
    assert tuple(raw[0, :6]) == (p.x, p.y, v.x, v.y, hull.angle, hull.angularVelocity) and raw[0, 9] == 1.0
    before = (v.x, v.y, hull.angularVelocity)
    push = (0.5, 2.0), (p.x + 0.1, p.y - 0.3)
    body_memory.apply_impulses(addresses, np.array([[*push[0], *push[1], *[np.nan] * 4]]))
    ours = (hull.linearVelocity.x, hull.linearVelocity.y, hull.angularVelocity)
    f = np.float32  # Box2D's ApplyLinearImpulse by hand, in float32: v += impulse / m
    assert ours[:2] == (f(f(before[0]) + f(1.0) / f(hull.mass) * f(0.5)), f(f(before[1]) + f(1.0) / f(hull.mass) * 2))
    assert ours[2] != before[2]
    hull.linearVelocity, hull.angularVelocity = before[:2], before[2]  # the same push through pybox2d
    hull.ApplyLinearImpulse(*push, True)
    assert (hull.linearVelocity.x, hull.linearVelocity.y, hull.angularVelocity) == ours
    inv_m = f(1.0) / f(hull.mass)
    hull.awake = False
    body_memory.read_states(addresses, raw)
    assert raw[0, 9] == 0.0 and not hull.awake
    body_memory.apply_impulses(addresses, np.array([[0.0, 1.0, p.x, p.y, *[np.nan] * 4]]))
    assert hull.awake and hull.linearVelocity.y == f(inv_m * f(1.0))  # woken from rest (Box2D zeroes it asleep)
    env.close()
