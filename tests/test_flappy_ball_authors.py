"""The default Flappy Ball is the authors' game: equal to a line-for-line port of their FlappyBird_4D.py.

Training-range episodes (one parameter drawn per episode, as in training) with random actions: a third
uniformly random, the rest a fixed heuristic with random flips, so that balls also pass pipes cleanly.
Every observation, and the hits and pipes at the end, must be equal in the single env and in both
engines of the vector env; the corrected game must differ (the test can tell the two apart).
"""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode

import envs  # noqa: F401  (registers the ids)
from envs.flappy_ball.planner import heuristic_actions
from tests.fb_authors_game import game

ID = "cskill/FlappyBall-v0"
EPISODES = 240
TRAIN = {"flap": (-14.4, -9.6), "fwd": (4.0, 6.0), "gravity": (0.8, 1.2), "drag": (0.8, 1.2)}
NOMINAL = {"flap": -12.0, "fwd": 5.0, "gravity": 1.0, "drag": 1.0}


def episode_params(i: int, rng: np.random.Generator) -> dict:
    p = dict(NOMINAL)
    name = list(TRAIN)[i % 4]
    p[name] = float(rng.uniform(*TRAIN[name]))
    return p


@pytest.fixture(scope="module")
def played():
    """The port's episodes: parameters, the actions it took, what it saw, its totals."""
    rng = np.random.default_rng(2024)
    out = []
    for i in range(EPISODES):
        params = episode_params(i, rng)
        flips = np.random.default_rng([i, 7]).random((500, 2)) < (0.5 if i % 3 == 0 else 0.02)
        taken = np.zeros((500, 2), dtype=np.int8)

        def policy(obs, t, flips=flips, taken=taken, uniform=i % 3 == 0):
            base = np.zeros(2, np.int8) if uniform else heuristic_actions(obs.astype(np.float32)[None])[0]
            taken[t] = base ^ flips[t]
            return tuple(np.where(taken[t] > 0, 1.0, -1.0))

        ref = game(
            policy,
            seeding.np_random(i)[0],
            lift=params["flap"],
            gravity=params["gravity"],
            fwd_flap=params["fwd"],
            drag=params["drag"],
        )
        out.append({"params": params, "actions": taken, **ref})
    return out


def test_the_episodes_exercise_the_game(played):
    pipes = np.array([e["pipes"] for e in played])
    hits = np.array([e["hits"] for e in played])
    assert pipes.sum() > 1000 and (pipes >= 10).sum() > 50 and (hits == 0).sum() < len(played)
    assert all(e["offscreen"] > 0 for e in played[::3])
    # removals: every episode removes pipes (the loop's skip of the next pipe happens each time)
    removals = [sum(len(a[3]) < len(b[3]) for a, b in zip(e["states"], e["states"][1:])) for e in played]
    assert min(removals) >= 5


def test_the_single_env_is_the_authors_game(played):
    env = gymnasium.make(ID)
    for i, e in enumerate(played[:40]):
        obs, info = env.reset(seed=i, options={"params": e["params"]})
        for t in range(500):
            np.testing.assert_array_equal(obs, e["obs"][t].astype(np.float32), err_msg=f"episode {i}, step {t}")
            obs, _, _, truncated, info = env.step(e["actions"][t])
        assert (info["hits"], info["pipes"], info["offscreen_steps"]) == (e["hits"], e["pipes"], e["offscreen"])
        assert truncated
        y, vy, vx, xs = e["states"][-1]
        sim = env.unwrapped.sim
        assert (sim.y[0], sim.vy[0], sim.vx[0]) == (y, vy, vx)
        np.testing.assert_array_equal(sim.px[0, sim.n_removed[0] : sim.n_spawned[0]], xs)  # every pipe's x


@pytest.mark.parametrize("engine", ["fused", "pymunk"])
def test_both_vector_engines_are_the_authors_game(played, engine):
    n = len(played)
    vec = gymnasium.make_vec(
        ID, num_envs=n, vectorization_mode="vector_entry_point", engine=engine, autoreset_mode=AutoresetMode.DISABLED
    )
    params = {k: np.array([e["params"][k] for e in played]) for k in NOMINAL}
    obs, _ = vec.reset(seed=list(range(n)), options={"params": params})
    seen = np.stack([e["obs"] for e in played], 1).astype(np.float32)  # (500, n, 6)
    actions = np.stack([e["actions"] for e in played], 1)
    for t in range(500):
        np.testing.assert_array_equal(obs, seen[t], err_msg=f"step {t}")
        obs, _, _, truncated, info = vec.step(actions[t])
    assert truncated.all()
    np.testing.assert_array_equal(info["hits"], [e["hits"] for e in played])
    np.testing.assert_array_equal(info["pipes"], [e["pipes"] for e in played])


def test_the_corrected_game_is_another_game(played):
    """The control: pipes at fixed track positions give other observations and totals on the same episodes."""
    n = len(played)
    vec = gymnasium.make_vec(
        ID,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        rules="corrected",
        autoreset_mode=AutoresetMode.DISABLED,
    )
    params = {k: np.array([e["params"][k] for e in played]) for k in NOMINAL}
    obs, _ = vec.reset(seed=list(range(n)), options={"params": params})
    seen = np.stack([e["obs"] for e in played], 1).astype(np.float32)
    actions = np.stack([e["actions"] for e in played], 1)
    differs = np.zeros(n, dtype=bool)
    for t in range(500):
        differs |= (obs != seen[t]).any(axis=1)
        obs, _, _, _, info = vec.step(actions[t])
    totals = np.array([[e["hits"], e["pipes"]] for e in played])
    assert differs.mean() > 0.9
    assert (np.stack([info["hits"], info["pipes"]], 1) != totals).any(axis=1).mean() > 0.3
