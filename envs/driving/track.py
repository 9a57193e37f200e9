"""The paper's CARLA tracks as exact chains of straight and circular pieces, and their geometry.

``data/tracks.json`` (the paper's CARLA tracks, fitted to CARLA's centre lines) gives each track's start
point and heading and its pieces as (length, signed curvature); positive
curvature increases the heading, which in CARLA's and highway-env's frame (x
right, y down on screen) turns right. ``A_rev`` is A driven backwards. Every
track gets a straight run-out of :data:`RUN_OUT` metres before its first piece
and after its last, so the rangefinder sees road at both ends (the file's note
allows this; the original added nothing).

Geometry is in closed form and compiled (numba): rays against the lane's two
boundary lines (segments and concentric arcs) and the distance to the centre
line. One packed array holds all tracks, so a batch of cars on different
tracks is one call. The same pieces become a highway-env ``RoadNetwork`` of
``StraightLane`` / ``CircularLane`` for rendering (:func:`road_network`); tests
bind the closed forms to those lanes' own ``position()``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numba
import numpy as np

DATA = Path(__file__).parent / "data"
RUN_OUT = 30.0  # m of straight road added before the first and after the last piece
TRACKS = ("A", "A_rev", "B")


@dataclass(frozen=True)
class Track:
    """One track: its pieces (run-outs included), lane width, start pose and target."""

    name: str
    pieces: np.ndarray  # (P, 5): x0, y0, heading0, length, curvature of each piece
    width: float
    start: tuple[float, float]
    start_heading: float  # rad
    target: tuple[float, float]

    @property
    def length(self) -> float:
        """Length of the centre line without the run-outs [m]."""
        return float(self.pieces[1:-1, 3].sum())


def _chain(x: float, y: float, h: float, pieces: list[tuple[float, float]]) -> np.ndarray:
    rows = []
    for length, k in pieces:
        rows.append((x, y, h, length, k))
        x, y, h = piece_point(x, y, h, length, k, length)
    return np.array(rows, dtype=np.float64)


def piece_point(x: float, y: float, h: float, length: float, k: float, s: float) -> tuple[float, float, float]:
    """Pose (x, y, heading) at arc length s along a piece that starts at (x, y, h)."""
    if k == 0.0:
        return x + s * math.cos(h), y + s * math.sin(h), h
    return (x + (math.sin(h + k * s) - math.sin(h)) / k, y + (math.cos(h) - math.cos(h + k * s)) / k, h + k * s)


@cache
def load(name: str) -> Track:
    """Track ``A``, ``A_rev`` or ``B``; an unknown name is a ValueError listing the known ones."""
    if name not in TRACKS:
        raise ValueError(f"unknown track {name!r}; known: {', '.join(TRACKS)}")
    raw = json.loads((DATA / "tracks.json").read_text())["tracks"]
    entry = raw[name]
    base = raw[entry.get("reverse_of", name)]
    pieces = list(zip(base["lengths"], base["curvatures"]))
    x, y, h = base["x0"], base["y0"], base["heading0"]
    if "reverse_of" in entry:
        for length, k in pieces:
            x, y, h = piece_point(x, y, h, length, k, length)
        h += math.pi
        pieces = [(length, -k) for length, k in reversed(pieces)]
    x, y = x - RUN_OUT * math.cos(h), y - RUN_OUT * math.sin(h)
    chain = _chain(x, y, h, [(RUN_OUT, 0.0), *pieces, (RUN_OUT, 0.0)])
    return Track(
        name,
        chain,
        float(base["width"]),
        tuple(entry["start"]),
        math.radians(entry["start_yaw_deg"]),
        tuple(entry["target"]),
    )


@cache
def packed() -> tuple[np.ndarray, np.ndarray]:
    """All tracks in one array and their piece counts.

    pieces: (len(TRACKS), P_max, 8), padded with zero-length pieces: x0, y0, heading0, length,
    curvature, then a circle holding the piece and its lane (centre x, y, radius: the point
    half-way along it, half its length plus half the lane width), used to skip far pieces.
    """
    tracks = [load(n) for n in TRACKS]
    p_max = max(len(t.pieces) for t in tracks)
    out = np.zeros((len(tracks), p_max, 8))
    for i, t in enumerate(tracks):
        for p, (x0, y0, h0, length, k) in enumerate(t.pieces):
            mx, my, _ = piece_point(x0, y0, h0, length, k, length / 2)
            out[i, p] = (x0, y0, h0, length, k, mx, my, length / 2 + t.width / 2)
    return out, np.array([len(t.pieces) for t in tracks], dtype=np.int64)


def track_index(names) -> np.ndarray:
    """Track names (a str or a sequence) -> indices into :data:`TRACKS`; unknown names are a ValueError."""
    names = [names] if isinstance(names, str) else list(names)
    bad = sorted({str(n) for n in names} - set(TRACKS))
    if bad:
        raise ValueError(f"unknown track(s) {bad}; known: {', '.join(TRACKS)}")
    return np.array([TRACKS.index(str(n)) for n in names], dtype=np.int64)


# ------------------------------------------------------------------ geometry (compiled)
@numba.njit(cache=True, inline="always")
def _arc(x0, y0, h0, k):
    """Centre, radius, start phase (polar angle of the start point about the centre), turning sign."""
    cx = x0 - math.sin(h0) / k
    cy = y0 + math.cos(h0) / k
    return cx, cy, 1.0 / abs(k), math.atan2(y0 - cy, x0 - cx), 1.0 if k > 0 else -1.0


@numba.njit(cache=True, inline="always")
def _on_arc(phi, phase0, sign, sweep):
    """Whether polar angle phi lies on the arc from phase0 sweeping ``sweep`` rad in direction ``sign``."""
    rel = ((phi - phase0) * sign) % (2.0 * math.pi)
    return rel <= sweep + 1e-12


@numba.njit(cache=True)
def _ray_piece(ox, oy, ux, uy, x0, y0, h0, length, k, half, best):
    """Shorten ``best`` to the nearest hit of ray o + t u (t > 0) on the piece's two boundary lines."""
    if length <= 0.0:
        return best
    if k == 0.0:
        dx, dy = math.cos(h0), math.sin(h0)
        nx, ny = -dy, dx
        for side in (-half, half):
            ax, ay = x0 + side * nx, y0 + side * ny
            den = ux * dy - uy * dx  # cross(u, d)
            if den == 0.0:
                continue
            wx, wy = ax - ox, ay - oy
            t = (wx * dy - wy * dx) / den
            s = (wx * uy - wy * ux) / den
            if 0.0 < t < best and -1e-12 <= s <= length + 1e-12:
                best = t
        return best
    cx, cy, r, phase0, sign = _arc(x0, y0, h0, k)
    sweep = abs(k) * length
    wx, wy = ox - cx, oy - cy
    b = ux * wx + uy * wy
    c0 = wx * wx + wy * wy
    for side in (-half, half):
        rr = r - side * sign  # lateral +half is towards the centre of a k > 0 arc (as highway-env's lanes)
        disc = b * b - (c0 - rr * rr)
        if disc < 0.0:
            continue
        q = math.sqrt(disc)
        for t in (-b - q, -b + q):
            if 0.0 < t < best:
                phi = math.atan2(oy + t * uy - cy, ox + t * ux - cx)
                if _on_arc(phi, phase0, sign, sweep):
                    best = t
    return best


@numba.njit(cache=True)
def cast_rays(x, y, psi, track, pieces, counts, angles, max_range, half_width, out):
    """Distances along rays at ``psi + angles`` to the first boundary line of each car's track, capped.

    x, y, psi, track: (N,) car poses and track indices; pieces, counts: :func:`packed`;
    out: (N, len(angles)) float64, written in place.
    """
    for i in range(x.shape[0]):
        tr = track[i]
        for a in range(angles.shape[0]):
            ux, uy = math.cos(psi[i] + angles[a]), math.sin(psi[i] + angles[a])
            best = max_range
            for p in range(counts[tr]):
                pc = pieces[tr, p]
                if math.hypot(x[i] - pc[5], y[i] - pc[6]) - pc[7] >= best:
                    continue  # the whole piece is farther than the nearest hit so far
                best = _ray_piece(x[i], y[i], ux, uy, pc[0], pc[1], pc[2], pc[3], pc[4], half_width, best)
            out[i, a] = best
    return out


@numba.njit(cache=True)
def centre_offset(x, y, track, pieces, counts, out):
    """Distance of each car to its track's centre line (the nearest piece, ends clamped) [m]; out: (N,)."""
    for i in range(x.shape[0]):
        tr = track[i]
        best = np.inf
        for p in range(counts[tr]):
            x0, y0, h0, length, k = (
                pieces[tr, p, 0],
                pieces[tr, p, 1],
                pieces[tr, p, 2],
                pieces[tr, p, 3],
                pieces[tr, p, 4],
            )
            if length <= 0.0 or math.hypot(x[i] - pieces[tr, p, 5], y[i] - pieces[tr, p, 6]) - pieces[tr, p, 7] >= best:
                continue  # cannot be nearer than the best so far
            if k == 0.0:
                dx, dy = math.cos(h0), math.sin(h0)
                s = min(max((x[i] - x0) * dx + (y[i] - y0) * dy, 0.0), length)
                d = math.hypot(x[i] - x0 - s * dx, y[i] - y0 - s * dy)
            else:
                cx, cy, r, phase0, sign = _arc(x0, y0, h0, k)
                phi = math.atan2(y[i] - cy, x[i] - cx)
                if _on_arc(phi, phase0, sign, abs(k) * length):
                    d = abs(math.hypot(x[i] - cx, y[i] - cy) - r)
                else:
                    ex, ey, _ = _end(x0, y0, h0, k, length)
                    d = min(math.hypot(x[i] - x0, y[i] - y0), math.hypot(x[i] - ex, y[i] - ey))
            best = min(best, d)
        out[i] = best
    return out


@numba.njit(cache=True, inline="always")
def _end(x, y, h, k, s):
    return x + (math.sin(h + k * s) - math.sin(h)) / k, y + (math.cos(h) - math.cos(h + k * s)) / k, h + k * s


# --------------------------------------------------------------------------- highway-env
def lanes(tr: Track) -> list:
    """The track's pieces as highway-env lanes (``StraightLane`` / ``CircularLane``), run-outs included."""
    from highway_env.road.lane import CircularLane, LineType, StraightLane

    out = []
    n = len(tr.pieces)
    for i, (x0, y0, h0, length, k) in enumerate(tr.pieces):
        lines = [LineType.CONTINUOUS if i in (0, n - 1) else LineType.CONTINUOUS_LINE] * 2
        if k == 0.0:
            end = (x0 + length * math.cos(h0), y0 + length * math.sin(h0))
            out.append(StraightLane((x0, y0), end, width=tr.width, line_types=lines, speed_limit=40))
        else:
            sign = 1.0 if k > 0 else -1.0
            centre = (x0 - math.sin(h0) / k, y0 + math.cos(h0) / k)
            phase0 = h0 - sign * math.pi / 2
            out.append(
                CircularLane(
                    centre,
                    1.0 / abs(k),
                    phase0,
                    phase0 + k * length,
                    clockwise=k > 0,
                    width=tr.width,
                    line_types=lines,
                    speed_limit=40,
                )
            )
    return out


def road_network(tr: Track):
    """A highway-env ``RoadNetwork`` with the track's lanes chained node to node ("p0" -> "p1" -> ...)."""
    from highway_env.road.road import RoadNetwork

    net = RoadNetwork()
    for i, lane in enumerate(lanes(tr)):
        net.add_lane(f"p{i}", f"p{i + 1}", lane)
    return net
