"""Parameter perturbation and per-task episode grouping, single and vector."""

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import envs  # noqa: F401
from envs.wrappers import (
    Episode,
    EpisodeSchedule,
    GroupEpisodesByTask,
    GroupEpisodesByTaskVector,
    MultiBinaryAsDiscrete,
    PerturbParameters,
    PerturbParametersVector,
    TaskAsEpisode,
    bits,
    task_sampler,
    uniform_sampler,
)

ID = "cskill/FlappyBall-v0"
NAMES = ("flap", "fwd", "gravity", "drag")


def vec(n):
    return gymnasium.make_vec(
        ID, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=AutoresetMode.DISABLED
    )


def test_perturb_schedule_is_cycled_and_reported():
    env = PerturbParameters(gymnasium.make(ID), schedule=[{"gravity": 0.5}, {"drag": 1.5}])
    got = [env.reset(seed=i)[1]["params"] for i in range(3)]
    assert [g["gravity"] for g in got] == [0.5, 1.0, 0.5]
    assert [g["drag"] for g in got] == [1.0, 1.5, 1.0]


def test_perturb_sampler_one_parameter_at_a_time_within_range():
    ranges = {"flap": (-14.4, -9.6), "fwd": (4, 6), "gravity": (0.8, 1.2), "drag": (0.8, 1.2)}
    env = PerturbParameters(gymnasium.make(ID), sampler=uniform_sampler(ranges, one_at_a_time=True), seed=0)
    nominal = {"flap": -12.0, "fwd": 5.0, "gravity": 1.0, "drag": 1.0}
    for _ in range(20):
        p = env.reset()[1]["params"]
        changed = [k for k in p if p[k] != nominal[k]]
        assert len(changed) == 1 and ranges[changed[0]][0] <= p[changed[0]] <= ranges[changed[0]][1]


def test_perturb_needs_exactly_one_source():
    with pytest.raises(ValueError, match="exactly one"):
        PerturbParameters(gymnasium.make(ID))


def test_group_single_env_marks_task_starts_and_uses_seeds():
    tasks = [[Episode({"gravity": 0.8}, 1), Episode({"gravity": 0.8}, 2)], [Episode({"fwd": 6.0}, 3)]]
    env = GroupEpisodesByTask(gymnasium.make(ID), tasks)
    infos = [env.reset()[1] for _ in range(3)]
    assert [i["task_start"] for i in infos] == [True, False, True]
    assert [(i["task"], i["episode"]) for i in infos] == [(0, 0), (0, 1), (1, 0)]
    assert infos[2]["params"]["fwd"] == 6.0
    with pytest.raises(RuntimeError, match="all 2 tasks"):
        env.reset()


def test_group_vector_plays_each_slot_with_task_boundaries():
    # slot 0 plays two tasks of 2 episodes; slot 1 one task of 1 episode
    slots = [
        [[Episode({"gravity": 0.8}, 1), Episode({"gravity": 0.8}, 2)], [Episode({"drag": 1.2}, 3)] * 2],
        [[Episode({"flap": -10.0}, 4)]],
    ]
    sch = EpisodeSchedule.from_tasks(slots, NAMES)
    env = GroupEpisodesByTaskVector(vec(2), sch)
    obs, info = env.reset()
    assert info["task_start"].tolist() == [True, True]
    single = gymnasium.make(ID).reset(seed=4, options={"params": {"flap": -10.0}})[0]
    np.testing.assert_array_equal(obs[1], single)
    starts, ends, steps = [], [], 0
    while not env.all_done:
        obs, r, te, tr, info = env.step(np.zeros((2, 2), np.int8))
        steps += 1
        if info["episode_done"].any():
            ends.append((steps, info["episode_done"].tolist(), info["active"].tolist()))
            starts.append(info["task_start"].tolist())
            if info["episode_done"][0] and info["active"][0]:
                name, value = ("gravity", 0.8) if len(ends) < 2 else ("drag", 1.2)  # the episode now starting
                assert info["params"][name][0] == value
    assert steps == 2000
    assert [e[0] for e in ends] == [500, 1000, 1500, 2000]
    assert starts == [[False, False], [True, False], [False, False], [False, False]]
    assert ends[0][2] == [True, False]


def test_group_vector_equals_single_env_episode_returns():
    slots = [[[Episode({"gravity": g}, s) for s in (5, 6)]] for g in (0.5, 1.5)]
    env = GroupEpisodesByTaskVector(vec(2), EpisodeSchedule.from_tasks(slots, NAMES))
    env.reset()
    got = []
    while not env.all_done:
        _, _, _, _, info = env.step(np.ones((2, 2), np.int8))
        got += [(i, info["episode_return"][i]) for i in np.flatnonzero(info["episode_done"])]
    want = []
    for i, g in enumerate((0.5, 1.5)):
        for s in (5, 6):
            e = gymnasium.make(ID)
            e.reset(seed=s, options={"params": {"gravity": g}})
            want.append((i, sum(e.step(np.ones(2, np.int8))[1] for _ in range(500))))
    assert sorted(got) == sorted(want)


def test_perturb_vector_draws_per_sub_env():
    env = PerturbParametersVector(vec(4), sampler=uniform_sampler({"gravity": (0.5, 1.5)}), seed=1)
    _, info = env.reset(seed=0)
    g = info["params"]["gravity"]
    assert len(set(g.tolist())) == 4 and ((g >= 0.5) & (g <= 1.5)).all()


def test_vector_wrappers_need_disabled_autoreset():
    base = gymnasium.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="DISABLED"):
        PerturbParametersVector(base, schedule=[{}])


def test_a_finished_slot_is_not_simulated_while_others_play():
    slots = [[[Episode({}, 1)]], [[Episode({}, 2), Episode({}, 3)]]]
    env = GroupEpisodesByTaskVector(vec(2), EpisodeSchedule.from_tasks(slots, NAMES))
    env.reset()
    for _ in range(750):
        env.step(np.ones((2, 2), np.int8))
    # slot 0 froze after its one episode (500 steps); slot 1 is 250 steps into its second
    assert env.unwrapped.sim.t.tolist() == [500, 250]
    assert env.active.tolist() == [False, True] and env.cursor.tolist() == [1, 1]


def test_bits_and_multibinary_as_discrete():
    np.testing.assert_array_equal(bits(np.arange(4), 2), [[0, 0], [1, 0], [0, 1], [1, 1]])
    np.testing.assert_array_equal(bits(np.array([5]), 3), [[1, 0, 1]])
    with pytest.raises(ValueError, match="0..3"):
        bits(np.array([4]), 2)
    env = MultiBinaryAsDiscrete(gymnasium.make(ID))
    assert env.action_space == gymnasium.spaces.Discrete(4)
    np.testing.assert_array_equal(env.action(2), [0, 1])  # action 2 = forward only
    with pytest.raises(ValueError, match="MultiBinary"):
        MultiBinaryAsDiscrete(gymnasium.make("cskill/LunarLander-v0"))


def test_task_sampler_keeps_one_parameter_for_a_task_and_draws_each_episode():
    ranges = {"gravity": (0.8, 1.2), "drag": (0.8, 1.2), "fwd": (4.0, 6.0)}
    sample, rng = task_sampler(ranges, 3), np.random.default_rng(0)
    draws = [sample(rng) for _ in range(30)]
    for t in range(10):
        task = draws[3 * t : 3 * t + 3]
        assert len({next(iter(d)) for d in task}) == 1 and all(len(d) == 1 for d in task)
        (name,) = task[0]
        values = [d[name] for d in task]
        assert len(set(values)) == 3 and all(ranges[name][0] <= v <= ranges[name][1] for v in values)
    assert len({next(iter(d)) for d in draws}) == 3  # every parameter gets tasks
    with pytest.raises(ValueError, match="episodes_per_task"):
        task_sampler(ranges, 0)


def test_task_as_episode_plays_the_episodes_a_plain_env_plays():
    """Three seeded episodes as one: the same per-episode counters as three plain resets with those seeds."""
    tasks = [[Episode({"gravity": g}, seed=s) for g, s in ((0.9, 11), (1.1, 12), (1.0, 13))] + [Episode({}, 0)]]
    env = TaskAsEpisode(GroupEpisodesByTask(gymnasium.make(ID), tasks), 3)
    actions = np.random.default_rng(1).integers(0, 2, size=(2000, 2))
    env.reset()
    steps = 0
    while True:
        _, _, term, trunc, info = env.step(actions[steps % 2000])
        steps += 1
        if term or trunc:
            break
    inner = info["inner_episodes"]
    plain = gymnasium.make(ID)
    for k, (g, s) in enumerate(((0.9, 11), (1.1, 12), (1.0, 13))):
        plain.reset(seed=s, options={"params": {"gravity": g}})
        offset = sum(e["length"] for e in inner[:k])
        ret = 0.0
        for t in range(inner[k]["length"]):
            _, r, term, trunc, last = plain.step(actions[(offset + t) % 2000])
            ret += r
        assert term or trunc
        assert inner[k]["final_info"]["hits"] == last["hits"] and inner[k]["final_info"]["pipes"] == last["pipes"]
        assert inner[k]["return"] == pytest.approx(ret) and inner[k]["final_info"]["params"]["gravity"] == g
    assert steps == sum(e["length"] for e in inner) == 1500
