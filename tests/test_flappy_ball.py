"""Flappy Ball against the spec's rules, hand-computed values and a plain-Python reference."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401  (registers the ids)
from envs.flappy_ball import sim as fb
from tests.fb_reference import ReferenceBall, overlaps

ID = "cskill/FlappyBall-v0"


def make(**kw):
    return gymnasium.make(ID, **kw).unwrapped


def set_state(env, **state):
    for k, v in state.items():
        getattr(env.sim, k)[0] = v


@pytest.mark.parametrize("rules", ["authors", "corrected"])
def test_reset_state_and_first_pipe(rules):
    env = make(rules=rules)
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(3)
    y0, gaps = fb.draw_course(rng)
    assert 86 <= y0 < 345 and np.all((gaps >= 100) & (gaps <= 332))
    top = gaps[0] - 65
    expected = [y0 / 432, (-5 + 12) / 24, (5 - 3) / 9, (432 + 60 - 86) / 432, top / 432, (432 - top - 130) / 432]
    np.testing.assert_allclose(obs, expected, rtol=1e-6)
    assert obs[4] + obs[5] == pytest.approx(302 / 432)
    assert info["pipes"] == 0 and info["hits"] == 0
    assert info["params"] == {"flap": -12.0, "fwd": 5.0, "gravity": 1.0, "drag": 1.0}
    assert info["position"] == (86.0, float(y0))
    obstacles = info["obstacles"]
    np.testing.assert_array_equal(obstacles[0], [432, 0, 492, top])
    if rules == "authors":  # only the pipe spawned so far: the next one's place depends on the ball's speed
        np.testing.assert_array_equal(obstacles[[0, fb.MAX_PIPES]], [[432, 0, 492, top], [432, top + 130, 492, 432]])
        assert obstacles.shape == (2 * fb.MAX_PIPES, 4) and np.isnan(obstacles[1 : fb.MAX_PIPES, [0, 2, 3]]).all()
        return
    # the corrected game: pipe k's two rectangles at track x 432 + 220 k
    np.testing.assert_array_equal(obstacles[fb.MAX_PIPES + 1], [652, gaps[1] - 65 + 130, 712, 432])


@pytest.mark.parametrize(
    "params,action,vy,vx",
    [
        ({"flap": -3.0, "gravity": 0.9}, (1, 0), -5 - 3 + 0.9, 5 - 1.0),
        ({"fwd": 4.5, "drag": 1.2}, (0, 1), -5 + 1.0, 5 + 4.5 - 1.2),
        ({"flap": -7.0, "fwd": 8.75, "gravity": 0.58, "drag": 0.58}, (1, 1), -5 - 7 + 0.58, 5 + 8.75 - 0.58),
        ({}, (0, 0), -4.0, 4.0),
    ],
)
def test_one_physics_step(params, action, vy, vx):
    env = make()
    env.reset(seed=0, options={"params": params})
    y0 = env.sim.y[0]
    env.step(np.array(action))
    vx_c = min(max(vx, 3), 12)
    assert env.sim.vy[0] == pytest.approx(vy)
    assert env.sim.y[0] == pytest.approx(y0 + vy)
    assert env.sim.vx[0] == pytest.approx(vx_c)
    assert env.sim.track[0] == pytest.approx(vx_c)


def test_clamps():
    env = make()
    env.reset(seed=0, options={"params": {"flap": -20.0, "fwd": 12.0}})
    set_state(env, y=300.0, vy=-8.0, vx=11.0)
    env.step(np.array([1, 1]))
    assert env.sim.vy[0] == -12.0 and env.sim.vx[0] == 12.0
    set_state(env, y=100.0, vy=11.5, vx=3.2)
    env.unwrapped.sim.params["drag"][0] = 2.0
    env.step(np.array([0, 0]))
    assert env.sim.vy[0] == 12.0 and env.sim.vx[0] == 3.0


def test_off_screen_costs_five_and_undoes_the_move():
    env = make()
    env.reset(seed=0)
    set_state(env, y=20.0, vy=-11.0)  # flap: vy -> -12 after gravity? -11-12+1 = -22 -> clamp -12
    _, reward, *_, info = env.step(np.array([1, 0]))
    # after the move y = 8 (y - 14 < 0); the next step's check fires inside this call
    assert info["hits"] == 5 and reward == -5
    assert env.sim.y[0] == pytest.approx(20.0)  # the -12 move undone
    assert env.sim.hit[0, 0]  # the pipe on screen can no longer score


def _run_to_pipe(env, y_of):
    """Play until pipe 0 is passed, holding y by hand; returns the last info."""
    info = {}
    while env.sim.n_passed[0] == 0:
        set_state(env, y=y_of(env), vy=-1.0)  # vy -1 + gravity 1 = 0: y stays
        _, _, _, _, info = env.step(np.array([0, 1]))
    return info


def test_pipe_passed_clean_scores_one():
    env = make()
    env.reset(seed=5)
    centre = env.sim.gaps[0, 0]
    info = _run_to_pipe(env, lambda e: centre)
    assert info["pipes"] == 1 and info["hits"] == 0


def test_pipe_hit_then_passed_scores_nothing():
    env = make()
    env.reset(seed=5)
    centre = env.sim.gaps[0, 0]
    y = centre - 65 + 10  # 10 px below the gap's top edge: the ball (r = 14) overlaps the top pipe
    expected, info = 0, {}
    while env.sim.n_passed[0] == 0:  # count, by hand, the steps whose position overlaps the pipe's rectangle
        set_state(env, y=y, vy=-1.0)
        _, _, _, _, info = env.step(np.array([0, 1]))
        x0 = 432 + 0 - env.sim.track[0]
        expected += overlaps(86, y, 14, x0, 0, x0 + 60, centre - 65)
    assert info["pipes"] == 0
    # 60 px of pipe plus 2 * sqrt(14^2 - 10^2) = 19.6 px of overlap pass at 12 px a step: 79.6 / 12 -> 6 steps here
    assert expected == 6 and info["hits"] == info["pipe_hits"] == expected


@pytest.mark.parametrize(
    "rules,gap_offset,expect_hit",
    [
        ("corrected", -65 + 14, False),
        ("corrected", -65 + 13.9, True),
        ("corrected", -65 + 14.1, False),
        ("authors", -65 + 13.9991, False),
        ("authors", -65 + 13.9989, True),
        ("authors", -65 + 14.1, False),
    ],
)
def test_collision_is_strict_at_the_radius(rules, gap_offset, expect_hit):
    """Corrected: the ball's top exactly on the top pipe's lower edge is no hit (distance 14 is not < 14).
    The authors' game: a hit is a distance below 14 - 1e-3."""
    env = make(rules=rules)
    env.reset(seed=2)
    centre = env.sim.gaps[0, 0]
    info = _run_to_pipe(env, lambda e: centre + gap_offset)
    assert (info["hits"] > 0) == expect_hit


def test_overlap_helper_is_closest_point():
    assert overlaps(0, 0, 14, 10, -5, 20, 5)  # 10 px to the left edge
    assert not overlaps(0, 0, 14, 14, -5, 20, 5)
    assert not overlaps(0, 0, 14, 10, 10, 20, 20)  # corner at distance sqrt(200) > 14
    assert overlaps(0, 0, 14, 9, 9, 20, 20)  # corner at sqrt(162) < 14


@pytest.mark.parametrize(
    "seed,params",
    [
        (0, {}),
        (1, {"flap": -7.0, "fwd": 8.75, "gravity": 0.58, "drag": 0.58}),
        (2, {"flap": -21.0, "fwd": 1.25, "gravity": 1.75, "drag": 0.25}),
        (3, {"gravity": 0.8, "drag": 1.2}),
    ],
)
def test_matches_plain_python_reference(seed, params):
    """The corrected game against the plain-Python reference of its rules (the authors' game has its own port)."""
    env = make(rules="corrected")
    obs, info = env.reset(seed=seed, options={"params": params})
    ref = ReferenceBall(np.random.default_rng(seed), **params)
    acts = np.random.default_rng(100 + seed).random((500, 2)) < [0.12, 0.35]
    for t in range(500):
        np.testing.assert_allclose(obs, ref.observe(), atol=1e-6, err_msg=f"step {t}")
        obs, _, _, truncated, info = env.step(acts[t].astype(np.int8))
        ref.step(*acts[t])
        assert (info["hits"], info["pipes"]) == (ref.hits, ref.score), f"step {t}"
    assert truncated and ref.t == 500
    assert ref.made >= 3  # the course really went past pipes


def test_parameter_validation():
    env = make()
    with pytest.raises(ValueError, match=r"'gravity'.*\[0.0, 12.0\]"):
        env.reset(options={"params": {"gravity": -1.0}})
    with pytest.raises(ValueError, match=r"'flap'"):
        env.reset(options={"params": {"flap": float("nan")}})
    with pytest.raises(ValueError, match=r"unknown parameter.*'wind'"):
        env.reset(options={"params": {"wind": 1.0}})
    with pytest.raises(ValueError, match=r"'fwd' = inf"):
        env.reset(options={"params": {"fwd": float("inf")}})


def test_episode_is_500_steps_and_reward_is_pipes_minus_hits():
    env = gymnasium.make(ID)
    env.reset(seed=9)
    total, steps, done = 0.0, 0, False
    rng = np.random.default_rng(0)
    while not done:
        _, r, terminated, truncated, info = env.step(rng.integers(0, 2, 2))
        assert not terminated
        total += r
        steps += 1
        done = truncated
    assert steps == 500 and total == info["pipes"] - info["hits"]


def test_determinism():
    def play(seed):
        env = make()
        out = [env.reset(seed=seed)[0]]
        rng = np.random.default_rng(1)
        for _ in range(200):
            out.append(env.step(rng.integers(0, 2, 2))[0])
        return np.array(out)

    np.testing.assert_array_equal(play(4), play(4))
    assert not np.array_equal(play(4), play(5))


def test_gymnasium_env_checker():
    check_env(gymnasium.make(ID).unwrapped, skip_render_check=True)


def test_stable_baselines3_env_checker():
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3.check_env(gymnasium.make(ID).unwrapped, warn=True)


def test_rgb_render_shows_ball_and_hit_pipe():
    env = make(render_mode="rgb_array")
    env.reset(seed=5)
    frame = env.render()
    assert frame.shape == (432, 432, 3) and frame.dtype == np.uint8
    centre = env.sim.gaps[0, 0]
    _run_to_pipe(env, lambda e: centre - 55 if e.sim.n_passed[0] == 0 and e.sim._pipe_x(0)[0] > 90 else centre)
    env.sim.track[0] -= 60  # bring the (hit) pipe back on screen to look at it
    frame = env.render()
    red = (frame[..., 0] > 180) & (frame[..., 1] < 80)
    assert red.sum() > 500
    assert (frame[int(env.sim.y[0]), 86] == (250, 200, 30)).all()


@pytest.mark.parametrize("suffix", ["gif", "mp4"])
def test_record_cli_saves_an_episode(tmp_path, suffix):
    import imageio.v2 as imageio

    from envs.record import main

    out = tmp_path / f"fb.{suffix}"
    main(["--out", str(out), "--steps", "12", "--param", "gravity=0.6"])
    if suffix == "gif":
        frames = imageio.mimread(out)
        assert len(frames) == 13 and frames[0].shape[:2] == (432, 432)
    else:
        reader = imageio.get_reader(out, "ffmpeg")
        assert reader.count_frames() == 13 and reader.get_data(0).shape[0] >= 432
    with pytest.raises(SystemExit, match="'gravity'"):
        main(["--out", str(out), "--param", "gravity=-3"])
