"""The driving domain against independent facts: highway-env's own lanes and Vehicle, the CARLA points, brute force."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from highway_env.vehicle.kinematics import Vehicle

import envs  # noqa: F401
from envs.driving import physics as ph
from envs.driving import track as tk
from envs.driving.env import RAY_ANGLES, RAY_RANGE, DrivingEnv
from envs.driving.reference import reference_action, success_map

DATA = tk.DATA


def _boundary_lines(tr: tk.Track, spacing: float = 0.02) -> list[np.ndarray]:
    """Both boundary lines of every lane as polylines sampled from the lanes' own ``position(s, +-w/2)``."""
    lines = []
    for lane in tk.lanes(tr):
        s = np.linspace(0.0, lane.length, int(lane.length / spacing) + 2)
        for lat in (-tr.width / 2, tr.width / 2):
            lines.append(np.array([lane.position(si, lat) for si in s]))
    return lines


def _brute_rays(lines: list[np.ndarray], x: float, y: float, psi: float) -> np.ndarray:
    """Brute force: where each ray's line crosses a polyline segment (sign change), the nearest ahead, capped."""
    out = []
    for a in RAY_ANGLES:
        u = np.array([math.cos(psi + a), math.sin(psi + a)])
        best = RAY_RANGE
        for pts in lines:
            rel = pts - (x, y)
            side = rel[:, 0] * u[1] - rel[:, 1] * u[0]
            cross = np.flatnonzero(np.sign(side[:-1]) != np.sign(side[1:]))
            w = side[cross] / (side[cross] - side[cross + 1])
            hit = rel[cross] + w[:, None] * (rel[cross + 1] - rel[cross])
            t = hit @ u
            t = t[t > 0]
            if len(t):
                best = min(best, float(t.min()))
        out.append(best)
    return np.array(out)


@pytest.mark.parametrize("name", tk.TRACKS)
def test_track_pieces_follow_the_carla_centre_line(name):
    """The rebuilt centre line (run-outs aside) is within 2 cm of CARLA's points, and lanes chain without gaps."""
    tr = tk.load(name)
    base = "A" if name.startswith("A") else "B"
    carla = np.load(DATA / f"carla_track{base}_points.npz")
    pieces, counts = tk.packed()
    first, last = tr.pieces[1], tr.pieces[-1]  # the file's own pieces start and end where the run-outs meet them
    mid = carla["mid"]

    def beyond(p, sign):  # on the run-out's side of a track end, within a lane width of its line
        rel = mid - p[:2]
        along = rel @ [math.cos(p[2]), math.sin(p[2])]
        return (sign * along > 0) & (np.abs(rel @ [-math.sin(p[2]), math.cos(p[2])]) < tr.width)

    before, after = beyond(first, -1), beyond(last, 1)
    inside = mid[~before & ~after]
    assert len(inside) > 0.95 * len(mid)  # (CARLA's list has a point or two beyond the track's ends)
    off = np.empty(len(inside))
    tk.centre_offset(
        inside[:, 0].copy(), inside[:, 1].copy(), np.full(len(off), tk.TRACKS.index(name)), pieces, counts, off
    )
    assert off.max() < 0.02
    for side in ("left", "right"):  # the CARLA boundaries lie half a lane width from the centre
        pts = carla[side][~before & ~after]
        edge = np.empty(len(pts))
        tk.centre_offset(
            pts[:, 0].copy(), pts[:, 1].copy(), np.full(len(edge), tk.TRACKS.index(name)), pieces, counts, edge
        )
        assert np.abs(edge - tr.width / 2).max() < 0.05
    lanes = tk.lanes(tr)
    for a, b in zip(lanes, lanes[1:]):
        assert np.hypot(*(a.position(a.length, 0) - b.position(0, 0))) < 1e-9
    for (x0, y0, h0, length, k), lane in zip(tr.pieces, lanes):
        end = tk.piece_point(x0, y0, h0, length, k, length)
        assert np.allclose(end[:2], lane.position(length, 0), atol=1e-9)


def test_a_rev_is_a_backwards():
    a, r = tk.load("A"), tk.load("A_rev")
    assert r.length == pytest.approx(a.length, abs=1e-9)
    assert a.length == pytest.approx(298.7, abs=0.05) and tk.load("B").length == pytest.approx(220.9, abs=0.05)
    end = tk.piece_point(*a.pieces[-1], a.pieces[-1][3])  # the end of A's run-out ...
    assert np.allclose(end[:2], r.pieces[0][:2], atol=1e-9)  # ... is where A_rev's run-out starts
    assert r.target == a.start and r.start == a.target


@pytest.mark.parametrize("name", tk.TRACKS)
def test_rays_equal_brute_force_on_the_lanes_own_boundaries(name):
    """Closed-form ray casts = the nearest of densely sampled ``lane.position(s, +-3.5)`` points on each ray."""
    tr = tk.load(name)
    pts = _boundary_lines(tr)
    rng = np.random.default_rng(3)
    pieces, counts = tk.packed()
    checked = 0
    for lane in rng.choice(tk.lanes(tr), size=6):
        s = rng.uniform(0, lane.length)
        x, y = lane.position(s, rng.uniform(-3.0, 3.0))
        psi = lane.heading_at(s) + rng.uniform(-0.6, 0.6)
        out = np.empty((1, 5))
        tk.cast_rays(
            np.array([x]),
            np.array([y]),
            np.array([psi]),
            tk.track_index(name),
            pieces,
            counts,
            RAY_ANGLES,
            RAY_RANGE,
            tr.width / 2,
            out,
        )
        brute = _brute_rays(pts, x, y, psi)
        assert np.allclose(out[0], brute, atol=1e-3), (name, out[0], brute)
        checked += int((brute < RAY_RANGE).sum())
    assert checked >= 10  # the rays did hit boundaries, not only the cap


def test_rays_against_the_carla_boundary_points():
    """From CARLA's own centre points, the rays meet CARLA's own boundary points (within their 0.5 m spacing)."""
    carla = np.load(DATA / "carla_trackB_points.npz")
    lines = [carla["left"], carla["right"]]
    pieces, counts = tk.packed()
    mid = carla["mid"]
    for i in range(20, len(mid) - 20, 37):
        d = mid[i + 1] - mid[i - 1]
        psi = math.atan2(d[1], d[0])
        out = np.empty((1, 5))
        tk.cast_rays(
            mid[i : i + 1, 0].copy(),
            mid[i : i + 1, 1].copy(),
            np.array([psi]),
            tk.track_index("B"),
            pieces,
            counts,
            RAY_ANGLES,
            RAY_RANGE,
            3.5,
            out,
        )
        brute = _brute_rays(lines, mid[i, 0], mid[i, 1], psi)
        assert np.allclose(out[0], brute, atol=0.05), (i, out[0], brute)


def test_without_grip_limit_the_car_is_highway_envs_vehicle_exactly():
    """grip=None: 600 steps of the env's car equal a plain highway-env ``Vehicle`` fed the same controls."""
    env = gymnasium.make("cskill/Driving-v0", grip=None).unwrapped
    env.reset(options={"track": "B", "params": {"alpha": 1.3, "beta": 1.2}})
    car = env.vehicle
    plain = Vehicle(None, car.position.copy(), car.heading, car.speed)
    rng = np.random.default_rng(0)
    for _ in range(600):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        steer, throttle = np.round(np.float64(a[0]), 1), (np.float64(a[1]) + 1) / 2
        wheel, accel = ph.controls(steer, throttle, car.speed, 1.3, 1.2)
        plain.act({"steering": float(wheel), "acceleration": float(accel)})
        plain.step(ph.DT)
        env.step(a)
        assert car.position[0] == plain.position[0] and car.position[1] == plain.position[1]
        assert car.heading == plain.heading and car.speed == plain.speed
    assert plain.speed > 10  # it did drive


def test_grip_limit_caps_lateral_acceleration_and_runs_wide():
    wheel, speed = np.radians(20.0), 25.0
    free = ph.slip(wheel, speed, grip=None)
    held = ph.slip(wheel, speed)
    lateral = speed**2 * np.sin(held) / (ph.LENGTH / 2)
    assert speed**2 * np.sin(free) / (ph.LENGTH / 2) > ph.G  # asked for more than 1 g ...
    assert lateral == pytest.approx(ph.GRIP * ph.G, rel=1e-12)  # ... got exactly 1 g
    assert ph.slip(wheel, 3.0) == free  # at low speed the limit does nothing


def test_powertrain_zero_to_hundred_and_beta():
    """Full throttle from rest: 0-100 km/h in about 10 s at nominal beta; less torque is slower."""

    def time_to_100(beta):
        v, t = np.array(0.0), 0
        while v < 100 / 3.6:
            _, a = ph.controls(0.0, 1.0, v, 1.0, beta)
            v, t = v + a * ph.DT, t + 1
        return t * ph.DT

    nominal = time_to_100(1.0)
    assert 8.0 < nominal < 12.0
    assert time_to_100(0.65) > nominal > time_to_100(1.35)
    _, coast = ph.controls(0.0, 0.0, np.array(0.0), 1.0, 1.0)
    assert coast == 0.0  # resistance stops a car, it never reverses it
    assert ph.GEAR * 40.0 / ph.WHEEL_RADIUS == pytest.approx(5729.577 * 2 * math.pi / 60)  # redline at 40 m/s


def test_steering_curve_is_carlas():
    kmh = np.array([0.0, 20.0, 60.0, 120.0, 200.0])
    assert np.allclose(ph.steer_fraction(kmh / 3.6, 1.0), [1.0, 0.9, 0.8, 0.7, 0.7])
    assert np.allclose(ph.steer_fraction(kmh / 3.6, 1.2), [1.0, 1.08, 0.96, 0.84, 0.84])
    assert np.allclose(ph.torque(np.array([0.0, 890.0, 5729.577]), 0.8), [400.0, 400.608, 400.0])


def test_episode_costs_by_hand():
    """At rest (throttle 0): each step costs the centre offset + 10 (slower than 5 km/h); f1 = 10 x distance."""
    env = gymnasium.make("cskill/Driving-v0")
    obs, info = env.reset(options={"track": "A"})
    tr = tk.load("A")
    start_offset = float(np.hypot(*(np.array(tr.start) - tk.piece_point(*tr.pieces[1], 8.21)[:2])))
    total = 0.0
    for _ in range(10):
        obs, reward, term, trunc, info = env.step(np.array([0.0, -1.0], np.float32))
        total += -reward
    assert info["speed"] == 0.0 and info["penalty"] == 100.0 and info["steer_change"] == 0.0
    assert info["centre"] == pytest.approx(10 * 1.5958, abs=1e-3) and start_offset == pytest.approx(1.6, abs=0.1)
    assert info["f0"] == pytest.approx(total, abs=1e-9)
    assert info["f1"] == pytest.approx(10 * math.dist(tr.start, tr.target), abs=1e-9)
    env.step(np.array([0.3, -1.0], np.float32))  # a steering jump of 0.3 costs 5.5 x 0.3
    assert env.unwrapped.sums["steer_change"] == pytest.approx(1.65)


def test_reference_controller_reaches_then_terminates_and_slow_car_truncates_at_600():
    env = gymnasium.make("cskill/Driving-v0")
    obs, _ = env.reset(options={"track": "A"})
    steps = 0
    while True:
        obs, _, term, trunc, info = env.step(reference_action(obs))
        steps += 1
        if term or trunc:
            break
    assert term and not trunc and info["reached"] and steps < 600
    assert info["f1"] <= 10 * math.sqrt(10)
    raw = DrivingEnv()
    raw.reset(options={"track": "A"})
    for _ in range(600):
        *_, term, trunc, info = raw.step(np.array([0.0, -1.0], np.float32))
    assert trunc and not term and not info["reached"]


def test_vector_env_equals_sync_vector_env_step_for_step():
    """Mixed tracks and physics, grip on, NEXT_STEP autoreset: observations, rewards, flags, costs all equal."""
    tracks = ["A", "A_rev", "B", "A", "B"]
    alpha, beta = np.array([1.0, 0.7, 1.3, 1.1, 0.9]), np.array([1.0, 1.3, 0.7, 0.9, 1.2])
    sync = SyncVectorEnv(
        [lambda: gymnasium.make("cskill/Driving-v0") for _ in tracks], autoreset_mode=AutoresetMode.NEXT_STEP
    )
    sync.reset()
    for i, e in enumerate(sync.envs):  # per-env options, as a SyncVectorEnv cannot take arrays
        e.reset(options={"track": tracks[i], "params": {"alpha": alpha[i], "beta": beta[i]}})
    o1 = np.stack([e.unwrapped._rays for e in sync.envs]).astype(np.float32)
    vec = gymnasium.make_vec("cskill/Driving-v0", num_envs=len(tracks), vectorization_mode="vector_entry_point")
    o2, _ = vec.reset(options={"track": tracks, "params": {"alpha": alpha, "beta": beta}})
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(900):
        a = np.clip(reference_action(o1) + rng.normal(0, 0.05, (len(tracks), 2)), -1, 1).astype(np.float32)
        o1, r1, te1, tr1, i1 = sync.step(a)
        o2, r2, te2, tr2, i2 = vec.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
        assert np.array_equal(te1, te2) and np.array_equal(tr1, tr2)
        for key in ("f0", "f1", "centre", "penalty", "speed"):
            assert np.array_equal(i1[key], i2[key]), key
        ends += int((te1 | tr1).sum())
    assert ends >= 5  # episodes ended and were restarted on both sides


def test_reference_controller_fails_on_part_of_the_grid_and_on_b():
    """The domain discriminates: the fixed controller reaches nominal A but not the whole grid, and B only partly."""
    a = success_map("A", steps=9)
    b = success_map("B", steps=9)
    assert a["reached"][4, 4]  # alpha = beta = 1
    assert 0.2 < a["reached"].mean() < 0.95
    assert b["reached"].mean() < 0.6
    no_grip = success_map("B", steps=9, grip=None)
    assert no_grip["reached"].mean() > b["reached"].mean()  # the grip limit is what makes B hard


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"track": "C"}, "unknown track"),
        ({"params": {"alpha": 2.0}}, "alpha"),
        ({"params": {"beta": float("nan")}}, "beta"),
        ({"params": {"gamma": 1.0}}, "unknown parameter"),
        ({"colour": "red"}, "unknown reset options"),
        ({"track": ["A", "B", "A"]}, "track"),  # neither one name nor one per car
    ],
)
def test_bad_reset_options_are_refused(bad, match):
    env = gymnasium.make("cskill/Driving-v0")
    with pytest.raises(ValueError, match=match):
        env.reset(options=bad)
    vec = gymnasium.make_vec("cskill/Driving-v0", num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match=match):
        vec.reset(options=bad)


@pytest.mark.parametrize("action", [np.array([0.0, np.nan]), np.array([1.5, 0.0]), np.zeros(3), np.zeros((1, 2))])
def test_bad_actions_are_refused(action):
    env = gymnasium.make("cskill/Driving-v0").unwrapped
    env.reset()
    with pytest.raises(ValueError, match="actions"):
        env.step(action)
    vec = gymnasium.make_vec("cskill/Driving-v0", num_envs=2, vectorization_mode="vector_entry_point")
    vec.reset()
    with pytest.raises(ValueError, match="actions"):
        vec.step(np.stack([action, action]) if action.shape == (2,) else action)


@pytest.mark.parametrize("video_driver", [None, "dummy"])
def test_render_draws_the_road_and_rays(video_driver, monkeypatch):
    """Also under SDL's dummy video driver (a machine without a screen; Flappy Ball's renderer sets it), under
    which highway-env's own viewer draws nothing."""
    if video_driver:
        monkeypatch.setenv("SDL_VIDEODRIVER", video_driver)
    else:
        monkeypatch.delenv("SDL_VIDEODRIVER", raising=False)
    env = gymnasium.make("cskill/Driving-v0", render_mode="rgb_array")
    obs, _ = env.reset(options={"track": "B"})
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[:2] == (600, 600)
    ray_pixels = ((frame[..., 0] == 255) & (frame[..., 1] == 120) & (frame[..., 2] == 0)).sum()
    assert ray_pixels > 50  # the rays that hit a boundary, in orange
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3  # the road and the car too, not a black frame
    env.close()


def test_the_floor_hook_plays_each_episode_as_the_single_env_does():
    """The study's driving floor: per-episode costs on mixed tracks and physics equal the fixed controller
    driving the single env."""
    from envs.driving.reference import heuristic_reference

    params = np.array([[1.0, 1.0], [0.7, 1.3], [1.3, 0.7], [0.9, 0.8]])
    tracks = np.array(["A", "B", "A_rev", "B"])
    got = heuristic_reference(("alpha", "beta"), params, np.arange(4), {"track": tracks}, chunk=3)
    env = gymnasium.make("cskill/Driving-v0")
    for i in range(4):
        obs, _ = env.reset(
            seed=i, options={"track": str(tracks[i]), "params": {"alpha": params[i, 0], "beta": params[i, 1]}}
        )
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(reference_action(obs))
            done = term or trunc
        for k in ("f0", "f1", "centre", "penalty", "steer_change", "reached"):
            assert got[k][i] == pytest.approx(float(info[k]), rel=1e-12, abs=1e-12), (i, k)
    assert got["reached"][0] == 1.0  # nominal physics on A: the controller gets there
