"""The Flappy Ball planner and floor on hand-picked worlds whose achievable score is known."""

import importlib

import gymnasium
import numpy as np
import pytest

import envs  # noqa: F401
from envs.flappy_ball import planner as pl
from tests.helpers import run_summary


def _world(m, **values):
    base = {"flap": -12.0, "fwd": 5.0, "gravity": 1.0, "drag": 1.0, **values}
    return {k: np.full(m, float(v)) for k, v in base.items()}


def test_nominal_physics_the_planner_hits_nothing_and_beats_the_heuristic():
    seeds = np.arange(12)
    params = _world(12)
    planned = pl.plan_episodes(params, seeds, pl.Budget(64, 50, 5))
    floor = pl.heuristic_episodes(params, seeds)
    assert planned["hits"].sum() == 0
    assert planned["pipes"].mean() >= 22  # the paper's bar for a good FB network
    assert floor["hits"].mean() > 5 and floor["pipes"].mean() < planned["pipes"].mean()


def test_without_flap_power_the_forced_off_screen_hits_are_reported():
    """flap = 0: no action can lift the ball, so it reaches the floor and every later step is off-screen."""
    seeds = np.arange(4)
    params = _world(4, flap=0.0)
    planned = pl.plan_episodes(params, seeds, pl.Budget(8, 10, 5))
    env = gymnasium.make("cskill/FlappyBall-v0")
    for i, s in enumerate(seeds):  # the single env with no action at all: the same off-screen steps
        env.reset(seed=int(s), options={"params": {"flap": 0.0}})
        for _ in range(500):
            *_, info = env.step(np.zeros(2, dtype=np.int8))
        assert planned["offscreen_steps"][i] == info["offscreen_steps"] > 400
        assert planned["hits"][i] >= 5 * info["offscreen_steps"]


def test_results_are_deterministic_and_independent_of_the_batch():
    seeds = np.array([5, 11, 17, 23])
    params = _world(4, gravity=0.7, fwd=7.0)
    together = pl.plan_episodes(params, seeds, pl.Budget(8, 15, 5), seed=3, chunk=4)
    apart = pl.plan_episodes(params, seeds, pl.Budget(8, 15, 5), seed=3, chunk=1)
    again = pl.plan_episodes(params, seeds, pl.Budget(8, 15, 5), seed=3, chunk=2)
    for c in pl.COLUMNS:
        np.testing.assert_array_equal(together[c], apart[c])
        np.testing.assert_array_equal(together[c], again[c])


def test_planned_and_heuristic_episodes_replay_in_the_single_env():
    """The counts are the env's: the planner's actions and the heuristic, replayed in the (pymunk) single env."""
    seeds, params = np.array([7, 8]), _world(2, gravity=1.3, drag=0.6)
    res = pl.plan_episodes(params, seeds, pl.Budget(8, 15, 5), actions=True)
    floor = pl.heuristic_episodes(params, seeds)
    env = gymnasium.make("cskill/FlappyBall-v0")
    for i, s in enumerate(seeds):
        env.reset(seed=int(s), options={"params": {"gravity": 1.3, "drag": 0.6}})
        for t in range(500):
            *_, info = env.step(res["actions"][i, t])
        assert (info["hits"], info["pipes"]) == (res["hits"][i], res["pipes"][i])
        obs, _ = env.reset(seed=int(s), options={"params": {"gravity": 1.3, "drag": 0.6}})
        for _ in range(500):
            obs, *_, info = env.step(pl.heuristic_actions(obs[None])[0])
        assert (info["hits"], info["pipes"]) == (floor["hits"][i], floor["pipes"][i])
    assert (res["hits"] <= floor["hits"]).all()


def test_normalized_score_between_heuristic_and_planner():
    from cskill.study.references import normalized

    floor, top = np.array([40.0, 10.0, 5.0]), np.array([0.0, 2.0, 5.0])
    np.testing.assert_allclose(normalized(np.array([40.0, 2.0, 5.0]), floor, top)[:2], [0.0, 1.0])
    assert normalized(np.array([20.0]), floor[:1], top[:1])[0] == 0.5  # half-way in hits
    assert np.isnan(normalized(np.array([3.0, 3.0, 3.0]), floor, top)[2])  # planner = heuristic: undefined
    assert normalized(np.array([60.0]), floor[:1], top[:1])[0] == -0.5  # worse than the heuristic


def test_with_a_floor_alone_the_study_reports_where_each_group_beats_it(fb_domain):
    """Two networks on 4 grid points (1 episode each) against a heuristic: shares counted by hand."""
    from types import SimpleNamespace

    from cskill.study.references import analyse

    nets = [
        SimpleNamespace(arch="cs", seed=s, summary=run_summary("cs", s), label=f"cs/seed{s}", kind="evolved")
        for s in (0, 1)
    ]
    hits = np.array([0.0, 5.0, 9.0, 1.0, 3.0, 3.0, 3.0, 3.0])  # net 0 then net 1, tasks 0..3
    pipes = np.array([20.0, 10.0, 5.0, 30.0, 8.0, 8.0, 8.0, 8.0])
    table = {
        "network": np.repeat([0, 1], 4),
        "task": np.tile(np.arange(4), 2),
        "episode": np.zeros(8, int),
        "f0": hits,
        "f1": pipes,
    }
    refs = {"heuristic": {"f0": np.array([[2.0], [2.0], [2.0], [2.0]]), "f1": np.array([[10.0], [10.0], [9.0], [9.0]])}}
    st, arrays = analyse(table, nets, fb_domain, refs, seed=0, n_boot=100)
    # hits below 2: net 0 on tasks 0 and 3 (2 of 4), net 1 never -> 25 %; pipes above the floor: net 0 on 0 and 3
    assert st["better_than_floor"]["cs"] == {"hits": 0.25, "pipes": 0.25}
    assert st["references"]["heuristic"]["mean"] == {"hits": 2.0, "pipes": 9.5}
    assert "feasible" not in st and arrays == {}  # no planner: nothing normalized


def test_the_feasible_part_is_tested_in_both_groupings_on_the_planners_points_only(fb_domain):
    """Four networks on 4 grid points; the planner solves tasks 0 and 2 only: per-seed means by hand."""
    from types import SimpleNamespace

    from cskill.study.references import analyse

    nets = [
        SimpleNamespace(arch=a, seed=s, summary=run_summary(a, s, met), label=f"{a}/seed{s}", kind="evolved")
        for a, s, met in (("cs", 0, True), ("cs", 1, False), ("s", 0, True), ("s", 1, False))
    ]
    hits = np.array([[1.0, 50, 3, 50], [5, 50, 7, 50], [2, 0, 2, 0], [4, 0, 8, 0]])  # networks x tasks
    table = {
        "network": np.repeat(np.arange(4), 4),
        "task": np.tile(np.arange(4), 4),
        "episode": np.zeros(16, int),
        "f0": hits.ravel(),
        "f1": np.full(16, 20.0),
        "pipe_hits": hits.ravel(),
        "offscreen_steps": np.zeros(16),
    }
    refs = {
        "heuristic": {"f0": np.full((4, 1), 30.0), "f1": np.full((4, 1), 10.0)},
        "planner": {"f0": np.array([[0.0], [4.0], [0.0], [4.0]]), "f1": np.full((4, 1), 22.0)},
    }
    st, _ = analyse(table, nets, fb_domain, refs, seed=0, n_boot=100)
    assert st["feasible"]["points"] == 2  # hits <= 0.01 on tasks 0 and 2
    # the paper's grouping: the unfinished runs apart; one seed a side, so no test
    assert set(st["feasible_seed_summary"]) == {"cs", "cs-unfinished", "s", "s-unfinished"}
    assert st["feasible_seed_summary"]["cs"]["hits"]["per_seed"] == {0: 2.0}
    assert np.isnan(st["feasible_seed_tests"]["cs-s"]["hits"]["perm_p"])
    # all runs: two seeds each, means over tasks 0 and 2 alone (the 50s and 0s of tasks 1 and 3 do not count)
    every = st["feasible_all_runs_seed_summary"]
    assert every["cs"]["hits"]["per_seed"] == {0: 2.0, 1: 6.0} and every["s"]["hits"]["per_seed"] == {0: 2.0, 1: 6.0}
    assert st["feasible_all_runs_seed_tests"]["cs-s"]["hits"]["mean_diff"] == 0.0


# ------------------------------------------------------------------ LunarLander
def test_ll_rules_with_gymnasiums_gains_are_its_heuristic():
    from envs.lunar_lander.planner import GAINS, rule_actions
    from envs.lunar_lander.reference import heuristic_actions

    rng = np.random.default_rng(0)
    s = rng.normal(0, 0.6, size=(4000, 8)).astype(np.float32)
    s[:, 6:] = rng.random((4000, 2)) < 0.2
    np.testing.assert_array_equal(rule_actions(s, np.tile(GAINS, (4000, 1))), heuristic_actions(s))


def test_ll_replayed_copies_reach_the_real_state_exactly():
    from envs.lunar_lander.planner import _landers

    params = {"main": np.array([20.0, 14.0]), "side": np.array([1.0, 1.3]), "mass": np.array([8.0, 11.0])}
    seeds = np.array([5, 6])
    real, obs = _landers(params, seeds, np.arange(2), 1)
    actions = np.random.default_rng(1).integers(0, 4, size=(60, 2))
    for a in actions:
        obs, *_ = real.step(a)
    copy, cobs = _landers(params, seeds, np.arange(2), 3)
    for a in actions:
        cobs, *_ = copy.step(np.repeat(a, 3))
    np.testing.assert_array_equal(cobs, np.repeat(obs, 3, axis=0))


def test_ll_planner_lands_beats_the_heuristic_and_is_batch_independent():
    from envs.lunar_lander.planner import Budget, planner_reference
    from envs.lunar_lander.reference import heuristic_reference

    names = ("main", "side", "mass")
    # nominal twice, then worlds where Gymnasium's heuristic crashes (weak main engine, heavy or light hull)
    params = np.array([[20.0, 1.0, 8.0], [20.0, 1.0, 8.0], [18.47, 0.78, 8.23], [16.59, 0.66, 10.72]])
    seeds = np.array([1, 2, 105, 112])
    budget = Budget(8, 100, 25)
    plan = planner_reference(names, params, seeds, budget=budget, workers=1, chunk=4)
    floor = heuristic_reference(names, params, seeds, workers=1)
    assert (plan["return"][:2] >= 200).all()  # nominal physics: it lands
    assert plan["return"][2:].mean() > floor["return"][2:].mean() + 100  # where the heuristic fails, it does better
    split = planner_reference(names, params, seeds, budget=budget, workers=1, chunk=1)
    np.testing.assert_array_equal(plan["return"], split["return"])  # an episode's result is its own


def test_ll_planner_reports_a_crash_it_cannot_avoid():
    """No main engine: no controller can stop the fall, and the planner's episode ends in the crash."""
    from envs.lunar_lander.planner import Budget, planner_reference

    res = planner_reference(
        ("main", "side", "mass"), np.array([[0.0, 1.0, 8.0]]), np.array([3]), budget=Budget(4, 60, 20), workers=1
    )
    assert res["return"][0] < 0 and res["length"][0] < 1000


def test_reference_sub_grid_keeps_whole_axes_with_their_ends():
    from cskill.domain import TaskSet
    from cskill.study.references import restrict, subset

    axes = np.meshgrid(np.linspace(0, 1, 20), np.linspace(5, 6, 20), indexing="ij")
    points = np.stack([a.ravel() for a in axes], 1)
    tasks = TaskSet(("a", "b"), np.repeat(points[:, None], 2, 1), np.zeros((400, 2), dtype=np.int64))
    idx = subset(tasks, 5)
    assert len(idx) == 25 and set(np.unique(points[idx, 0])) >= {0.0, 1.0}
    assert len(np.unique(points[idx, 1])) == 5 and np.all(subset(tasks, None) == np.arange(400))
    assert len(subset(tasks, 30)) == 400  # a grid no finer: every task
    table = {"task": np.array([0, idx[1], idx[1], 7]), "f0": np.array([1.0, 2.0, 3.0, 4.0])}
    r = restrict(table, idx)
    assert r["task"].tolist() == [0, 1, 1] and r["f0"].tolist() == [1.0, 2.0, 3.0]


# ----------------------------------------------------------------------------- driving
def _drive(points, track):
    a = np.array([p[0] for p in points], dtype=np.float64)
    b = np.array([p[1] for p in points], dtype=np.float64)
    return {"alpha": a, "beta": b}, [track] * len(points)


def test_driving_rule_with_the_fixed_gains_is_the_fixed_controller():
    from envs.driving.planner import GAINS, rule_actions
    from envs.driving.reference import reference_action

    obs = np.random.default_rng(0).uniform(0, 25, (200, 5)).astype(np.float32)
    np.testing.assert_array_equal(rule_actions(obs, np.tile(GAINS, (200, 1))), reference_action(obs))


def test_driving_copies_are_exact_and_progress_is_arc_length():
    from gymnasium.vector import AutoresetMode

    from envs.driving import track as tk
    from envs.driving.env import DrivingVectorEnv
    from envs.driving.planner import _copy_state, _Geometry

    params, tracks = _drive([(1.0, 1.0), (0.7, 1.3), (1.3, 0.7)], "A")
    tracks[2] = "B"
    real = DrivingVectorEnv(3, autoreset_mode=AutoresetMode.DISABLED)
    copy = DrivingVectorEnv(6, autoreset_mode=AutoresetMode.DISABLED)
    real.reset(options={"track": tracks, "params": params})
    copy.reset(options={"track": list(np.repeat(tracks, 2)), "params": {k: np.repeat(v, 2) for k, v in params.items()}})
    rng = np.random.default_rng(1)
    for _ in range(40):
        real.step(rng.uniform(-1, 1, (3, 2)).astype(np.float32))
    _copy_state(real, copy, 2)
    for _ in range(60):  # the same actions from the copied state: the same car, double for double
        a = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        *_, info = real.step(a)
        *_, cinfo = copy.step(np.repeat(a, 2, axis=0))
    for key in ("f0", "f1", "position", "heading", "speed", "reached"):
        np.testing.assert_array_equal(np.repeat(info[key], 2, axis=0), cinfo[key])
    geo = _Geometry(real)
    for name in ("A", "B"):  # points on the centre line, piece by piece: their arc length back
        tr = tk.track_index(name)[0]
        pieces = tk.load(name).pieces
        start = 0.0
        for x0, y0, h0, length, k in pieces:
            for frac in (0.1, 0.5, 0.9):
                x, y, _ = tk.piece_point(x0, y0, h0, length, k, frac * length)
                got = geo.along(np.array([x]), np.array([y]), np.array([tr]))[0]
                assert abs(got - (start + frac * length)) < 1e-6
            start += length


def test_driving_planner_reaches_the_target_where_the_fixed_controller_fails_and_replays_in_the_env():
    import gymnasium

    from envs.driving.planner import Budget, plan_episodes
    from envs.driving.reference import heuristic_reference

    # nominal, and the two training-track corners where the fixed controller does not arrive (measured)
    points = [(1.0, 1.0), (0.65, 0.65), (1.35, 0.65)]
    params, tracks = _drive(points, "A")
    plan = plan_episodes(params, tracks, np.arange(3), Budget(16, 150, 15), actions=True)
    floor = heuristic_reference(("alpha", "beta"), np.array(points), np.arange(3), {"track": np.array(tracks)})
    assert plan["reached"].all() and floor["reached"][0] and not floor["reached"][1:].any()
    assert (plan["f0"] < floor["f0"]).all()  # and along a cheaper path
    env = gymnasium.make("cskill/Driving-v0")  # the single highway-env car, the same actions: the same costs
    for i, (a, b) in enumerate(points):
        env.reset(options={"track": "A", "params": {"alpha": a, "beta": b}})
        for t in range(600):
            *_, term, trunc, info = env.step(plan["actions"][i, t])
            if term or trunc:
                break
        assert info["reached"] and abs(info["f0"] - plan["f0"][i]) < 1e-9 and abs(info["f1"] - plan["f1"][i]) < 1e-9


def test_driving_planner_on_the_unseen_track_and_batch_independence():
    from envs.driving.planner import Budget, planner_reference
    from envs.driving.reference import heuristic_reference

    params = np.array([[1.0, 1.0], [1.35, 1.35], [0.65, 1.35]])  # the fixed controller leaves track B at the last two
    opts = {"track": np.array(["B"] * 3)}
    budget = Budget(16, 150, 15)
    plan = planner_reference(("alpha", "beta"), params, np.arange(3), opts, budget=budget, workers=1, chunk=3)
    floor = heuristic_reference(("alpha", "beta"), params, np.arange(3), opts)
    assert plan["reached"].all() and not floor["reached"][1:].any()
    split = planner_reference(("alpha", "beta"), params, np.arange(3), opts, budget=budget, workers=1, chunk=1)
    for key in plan:
        np.testing.assert_array_equal(plan[key], split[key])  # an episode's result is its own


def test_a_reference_modules_version_is_part_of_its_cache_key(monkeypatch):
    from cskill.config import load_domain
    from cskill.domain import Domain
    from cskill.study.grid import study_tasks
    from cskill.study.references import _key
    from envs.driving import planner

    domain = Domain(load_domain("drive"))
    tasks = study_tasks(domain, 0, steps=3, options={"track": "B"})
    target = domain.cfg.references["planner"]
    before = _key(domain, "planner", target, tasks)
    monkeypatch.setattr(planner, "VERSION", planner.VERSION + 1)
    assert _key(domain, "planner", target, tasks) != before  # a changed planner is not read from an old cache
    assert _key(domain, "planner", target, study_tasks(domain, 0, steps=3, options={"track": "A"})) != _key(
        domain, "planner", target, tasks
    )


@pytest.mark.parametrize("module", ["envs.flappy_ball.planner", "envs.lunar_lander.planner", "envs.driving.planner"])
@pytest.mark.parametrize("bad", [(1, 50, 5), (32, 0, 1), (32, 50, 0), (32, 10, 20)])
def test_every_planner_refuses_a_budget_it_cannot_plan_with(module, bad):
    """One candidate leaves nothing to choose; a plan must look ahead at least one step and act for 1..horizon."""
    budget = importlib.import_module(module).Budget
    with pytest.raises(ValueError, match="replan <= horizon"):
        budget(*bad)
    assert budget(2, 1, 1).candidates == 2  # the smallest budget that can plan
