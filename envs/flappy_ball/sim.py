"""Flappy Ball on pymunk: the paper's first domain.

One batched simulator, :class:`FlappyBallSim`, holds N balls as numpy arrays and one
pymunk ``Space``; :class:`FlappyBallEnv` is the single Gymnasium env (N = 1) and
:class:`FlappyBallVectorEnv` the ``vector_entry_point`` (N = num_envs).

Two games, chosen by ``rules`` (an env kwarg, ``domain.env_kwargs.rules`` in a run's config):

- ``"authors"`` (the default): the game of the authors' ``FlappyBird_4D.py``
  (``nnrg/ContextSkillFlappyBall``), which the paper's numbers come from. A pipe spawns at
  screen x = 432, at the start of a step, once the last pipe's right edge is 160 px or more
  from the screen's right edge, so the spacing is 220 px plus an overshoot of up to one
  step's vx and a pipe's position depends on the ball's own speed. The collision test is
  ``distance < 14 - 1e-3``. The authors remove a pipe from the list they are iterating,
  so the pipe after a removed one skips its move and its collision test in that step (it
  stays one step's vx behind for good). Every pipe's screen x is stored and moved
  (``x -= vx``), operation for operation as theirs.
- ``"corrected"``: pipe k sits at track position ``432 + 220 k``, so an episode's course
  is a function of its seed alone and every individual meets the same pipes; no removal
  quirk; the collision test is ``distance < 14``. This is the game of the package's first
  FB results (kept so that they can be reproduced).

Collision: every ball has its own lane in the pymunk space holding one reference
pipe (two static rectangles). Each step the ball body is placed relative to the
one pipe it can reach (pipes are 160 px apart, the ball 28 px wide, so at most one
pipe can touch it) and pymunk's circle-vs-polygon test decides the overlap; all
balls' positions are written and all contacts read with ``pymunk.batch`` in one
call each. pymunk's test is ``d <= r``, so the circle's radius is the game's bound
less 1e-7 (``14 - 1e-7``, or ``14 - 1e-3 - 1e-7``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pymunk
import pymunk.batch as pmb

from envs.parameters import ParameterSpec

SCREEN = 432
BALL_X = 86
RADIUS = 14
PIPE_WIDTH = 60
PIPE_GAP = 130
PIPE_SPACING = 160
PIPE_PERIOD = PIPE_SPACING + PIPE_WIDTH  # 220 px of track per pipe
GAP_CENTRE_RANGE = (100, 332)
START_Y_RANGE = (86, 345)  # integers in [86, 345)
VY_CLAMP = (-12.0, 12.0)
VX_CLAMP = (3.0, 12.0)
EPISODE_STEPS = 500
OFFSCREEN_HITS = 5
MAX_PIPES = 32  # 500 steps * 12 px / 220 px + 1 = 28.3 pipes at most
_LANE = 4096.0  # lanes are this far apart in the pymunk space
_FAR = 2000.0  # relative x of a ball with no reachable pipe (inside its own lane)
_PIPE_DEPTH = 400.0  # rectangles extend this far beyond the gap edges (the ball stays within 345)
RULES = ("authors", "corrected")
AUTHORS_TOLERANCE = 1e-3  # the authors' test: distance < RADIUS - 1e-3

PARAMETERS: dict[str, ParameterSpec] = {
    "flap": ParameterSpec(-12.0, (-24.0, 0.0), "velocity added to vy by a flap (negative = up)"),
    "fwd": ParameterSpec(5.0, (0.0, 12.0), "velocity added to vx by a forward flap"),
    "gravity": ParameterSpec(1.0, (0.0, 12.0), "added to vy every step"),
    "drag": ParameterSpec(1.0, (0.0, 12.0), "subtracted from vx every step"),
}
PARAM_NAMES = tuple(PARAMETERS)


def check_rules(rules: str) -> str:
    """The game's name, or a clear error."""
    if rules not in RULES:
        raise ValueError(
            f"rules must be one of {list(RULES)} ('authors': the authors' game, the default; "
            f"'corrected': pipes at fixed track positions), got {rules!r}"
        )
    return rules


def draw_course(rng: np.random.Generator) -> tuple[int, np.ndarray]:
    """Draw one episode's start height and pipe gap centres from its generator."""
    y0 = int(rng.integers(START_Y_RANGE[0], START_Y_RANGE[1]))
    gaps = rng.integers(GAP_CENTRE_RANGE[0], GAP_CENTRE_RANGE[1] + 1, size=MAX_PIPES)
    return y0, gaps


class FlappyBallSim:
    """N Flappy Balls stepped together; numpy state plus one pymunk space."""

    def __init__(self, n: int, rules: str = "authors"):
        if n < 1:
            raise ValueError(f"number of balls must be >= 1, got {n}")
        self.n = n
        self.rules = check_rules(rules)
        self.authors = rules == "authors"
        self.params = {k: np.full(n, p.nominal) for k, p in PARAMETERS.items()}
        self._alloc_state()
        self._build_space()

    # ----------------------------------------------------------------- state
    def _alloc_state(self) -> None:
        n = self.n
        self.y = np.zeros(n)
        self.vy = np.zeros(n)
        self.vx = np.zeros(n)
        self.last_dy = np.zeros(n)
        self.track = np.zeros(n)  # distance the pipes have moved left so far
        self.gaps = np.zeros((n, MAX_PIPES))
        self.px = np.zeros((n, MAX_PIPES))  # screen x of each pipe's left edge (the authors' game only)
        self.removed_track = np.zeros((n, MAX_PIPES))  # the track when each pipe left the list (the authors' game)
        self.hit = np.zeros((n, MAX_PIPES), dtype=bool)
        self.n_spawned = np.zeros(n, dtype=np.int64)
        self.n_passed = np.zeros(n, dtype=np.int64)
        self.n_removed = np.zeros(n, dtype=np.int64)
        self.hits = np.zeros(n, dtype=np.int64)  # pipe_hits + OFFSCREEN_HITS * offscreen_steps
        self.pipe_hits = np.zeros(n, dtype=np.int64)  # steps touching a pipe
        self.offscreen_steps = np.zeros(n, dtype=np.int64)  # steps found off-screen
        self.pipes = np.zeros(n, dtype=np.int64)
        self.t = np.zeros(n, dtype=np.int64)
        self._rows = np.arange(n)
        self._k = np.arange(MAX_PIPES)

    def _build_space(self) -> None:
        space = pymunk.Space()
        space.collision_persistence = 1  # cached arbiters = contacts of this step only
        space.use_spatial_hash(256.0, max(1000, 26 * self.n))  # ~1.7x the default bbtree here
        side = math.ceil(math.sqrt(self.n))
        lanes = np.stack([np.arange(self.n) % side, np.arange(self.n) // side], 1) * _LANE
        self._lane = lanes.astype(np.float64)
        self._balls = []
        for _ in range(self.n):
            body = pymunk.Body(1.0, float("inf"))
            shape = pymunk.Circle(body, RADIUS - (AUTHORS_TOLERANCE if self.authors else 0.0) - 1e-7)
            shape.sensor = True
            space.add(body, shape)
            self._balls.append(body)
        half = PIPE_GAP / 2
        static = space.static_body
        for lx, ly in lanes:
            top = [
                (lx, ly - half - _PIPE_DEPTH),
                (lx + PIPE_WIDTH, ly - half - _PIPE_DEPTH),
                (lx + PIPE_WIDTH, ly - half),
                (lx, ly - half),
            ]
            bottom = [
                (lx, ly + half),
                (lx + PIPE_WIDTH, ly + half),
                (lx + PIPE_WIDTH, ly + half + _PIPE_DEPTH),
                (lx, ly + half + _PIPE_DEPTH),
            ]
            space.add(pymunk.Poly(static, top), pymunk.Poly(static, bottom))
        self.space = space
        order = pmb.Buffer()
        pmb.get_space_bodies(space, pmb.BodyFields.BODY_ID, order)
        ids = np.frombuffer(order.int_buf(), dtype=np.uintp).copy()
        by_id = {b.id: i for i, b in enumerate(self._balls)}
        native = np.array([by_id.get(int(i), -1) for i in ids])  # native order -> ball (-1: static)
        self._native = native[native >= 0]
        self._native_rows = np.flatnonzero(native >= 0)
        ball_ids = ids[native >= 0]
        self._id_sorted = np.sort(ball_ids)
        self._id_ball = np.array([by_id[int(i)] for i in self._id_sorted])
        self._pos = np.zeros((len(ids), 2))  # static bodies keep their position (0, 0)
        self._pos_buf = pmb.Buffer()
        self._pos_buf.set_float_buf(self._pos.reshape(-1))
        self._arb_buf = pmb.Buffer()

    # ------------------------------------------------------------ episodes
    def reset(
        self,
        mask: np.ndarray,
        rngs: Sequence[np.random.Generator] | None,
        params: Mapping[str, np.ndarray],
        courses: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """Start new episodes for balls in ``mask``: params per ball, and per ball either its generator
        (``rngs[i]``, drawn from by :func:`draw_course`) or its course already drawn (``courses``: start heights
        (N,) and gap centres (N, MAX_PIPES), read for the balls in ``mask``)."""
        idx = np.flatnonzero(mask)
        for name in PARAM_NAMES:
            self.params[name][idx] = params[name][idx]
        if courses is not None:
            self.y[idx], self.gaps[idx] = courses[0][idx], courses[1][idx]
        else:
            for i in idx:  # only at episode starts, never inside a time step
                y0, gaps = draw_course(rngs[i])
                self.y[i] = y0
                self.gaps[i] = gaps
        for arr, value in ((self.vy, -5.0), (self.vx, 5.0), (self.last_dy, 0.0), (self.track, 0.0)):
            arr[idx] = value
        self.px[idx] = 0.0
        self.removed_track[idx] = 0.0
        for arr in (
            self.n_spawned,
            self.n_passed,
            self.n_removed,
            self.hits,
            self.pipe_hits,
            self.offscreen_steps,
            self.pipes,
            self.t,
        ):
            arr[idx] = 0
        self.hit[idx] = False
        self._prepare(mask)

    def _pipe_x(self, k: np.ndarray) -> np.ndarray:
        """Screen x of the left edge of pipe k of each ball."""
        if self.authors:
            return self.px[self._rows, np.clip(k, 0, MAX_PIPES - 1)]
        return SCREEN + PIPE_PERIOD * k - self.track

    def _listed(self) -> np.ndarray:
        """(N, MAX_PIPES): the pipes in each ball's list (spawned, not yet removed)."""
        return (self._k >= self.n_removed[:, None]) & (self._k < self.n_spawned[:, None])

    def _prepare(self, m: np.ndarray) -> None:
        """Sub-steps 1-2 of a step for balls in ``m``: spawn a pipe, off-screen check."""
        last_x = self._pipe_x(self.n_spawned - 1)
        if self.authors:  # their test, as they write it
            due = m & ((self.n_spawned == 0) | (SCREEN - (last_x + PIPE_WIDTH) >= PIPE_SPACING))
            self.px[self._rows[due], self.n_spawned[due]] = float(SCREEN)
        else:
            due = m & ((self.n_spawned == 0) | (last_x <= SCREEN - PIPE_SPACING - PIPE_WIDTH))
        self.n_spawned += due
        off = m & ((self.y + RADIUS > SCREEN) | (self.y - RADIUS < 0))
        self.hits += OFFSCREEN_HITS * off
        self.offscreen_steps += off
        self.y -= np.where(off, self.last_dy, 0.0)
        self.hit |= self._listed() & off[:, None]

    def step(self, action: np.ndarray, m: np.ndarray) -> np.ndarray:
        """Sub-steps 3-7 (act, physics, pipes) then the next step's 1-2; returns rewards."""
        before = self.pipes - self.hits
        flap = action[:, 0] > 0
        fwd = action[:, 1] > 0
        p = self.params
        vy = np.clip(self.vy + np.where(flap, p["flap"], 0.0) + p["gravity"], *VY_CLAMP)
        vx = np.clip(self.vx + np.where(fwd, p["fwd"], 0.0) - p["drag"], *VX_CLAMP)
        self.vy = np.where(m, vy, self.vy)
        self.y = np.where(m, self.y + vy, self.y)
        self.last_dy = np.where(m, vy, self.last_dy)
        self.vx = np.where(m, vx, self.vx)
        self.track = np.where(m, self.track + vx, self.track)
        if self.authors:
            self._move_pipes(m)
        else:
            self._collide(m, *self._reachable_corrected(m))
            self.n_removed += m & (self._pipe_x(self.n_removed) + PIPE_WIDTH <= 0) & (self.n_removed < self.n_spawned)
        nxt = np.minimum(self.n_passed, MAX_PIPES - 1)
        passed = m & (self.n_passed < self.n_spawned) & (BALL_X - RADIUS > self._pipe_x(self.n_passed) + PIPE_WIDTH)
        self.pipes += passed & ~self.hit[self._rows, nxt]
        self.n_passed += passed
        self.t += m
        self._prepare(m & (self.t < EPISODE_STEPS))
        return ((self.pipes - self.hits) - before).astype(np.float64)

    def _move_pipes(self, m: np.ndarray) -> None:
        """Sub-steps 5-6 of the authors' game: their loop moves, tests and removes each pipe of the list in
        turn, and a removal makes the loop skip the next pipe (its move and its test) in this step. Only the
        first pipe of a list can leave the screen (the others are at least 220 px to its right)."""
        listed = self._listed()
        first = np.minimum(self.n_removed, MAX_PIPES - 1)
        has = m & (self.n_removed < self.n_spawned)
        removed = has & (self.px[self._rows, first] - self.vx + PIPE_WIDTH <= 0)
        skip = (self._k == (self.n_removed + 1)[:, None]) & removed[:, None]
        move = listed & m[:, None] & ~skip
        self.px = np.where(move, self.px - self.vx[:, None], self.px)
        # the one pipe a ball can reach: the first moved pipe whose right edge is not left of the ball
        cand = move & (self.px + PIPE_WIDTH >= BALL_X - RADIUS)
        self._collide(m, np.argmax(cand, axis=1), m & cand.any(axis=1))
        self.removed_track[self._rows[removed], first[removed]] = self.track[removed]
        self.n_removed += removed

    def _reachable_corrected(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The one pipe each ball can reach under fixed track positions (closed form), and whether it exists."""
        k0 = np.floor((self.track - (SCREEN + PIPE_WIDTH - (BALL_X - RADIUS))) / PIPE_PERIOD)
        k0 = np.maximum(k0, 0).astype(np.int64)
        k = np.where(self._pipe_x(k0) + PIPE_WIDTH >= BALL_X - RADIUS, k0, k0 + 1)
        return k, m & (k < self.n_spawned) & (k >= self.n_removed)

    def _collide(self, m: np.ndarray, k: np.ndarray, reach: np.ndarray) -> None:
        """Sub-step 5: pymunk decides which balls overlap their reachable pipe ``k`` (where ``reach``)."""
        kc = np.minimum(k, MAX_PIPES - 1)
        rel_x = np.where(reach, BALL_X - self._pipe_x(k), _FAR)
        rel_y = np.where(reach, self.y - self.gaps[self._rows, kc], 0.0)
        self._pos[self._native_rows, 0] = (self._lane[:, 0] + rel_x)[self._native]
        self._pos[self._native_rows, 1] = (self._lane[:, 1] + rel_y)[self._native]
        pmb.set_space_bodies(self.space, pmb.BodyFields.POSITION, self._pos_buf)
        self.space.step(1.0)
        self._arb_buf.clear()
        pmb.get_space_arbiters(self.space, pmb.ArbiterFields.BODY_A_ID | pmb.ArbiterFields.BODY_B_ID, self._arb_buf)
        ids = np.frombuffer(self._arb_buf.int_buf(), dtype=np.uintp)
        pos = np.searchsorted(self._id_sorted, ids)
        known = (pos < self.n) & (self._id_sorted[np.minimum(pos, self.n - 1)] == ids)
        touched = np.zeros(self.n, dtype=bool)
        touched[self._id_ball[pos[known]]] = True
        touched &= reach
        self.hits += touched
        self.pipe_hits += touched
        self.hit[self._rows[touched], kc[touched]] = True

    # --------------------------------------------------------- observation
    def observe(self) -> np.ndarray:
        """The six normalized observations of every ball (float32, shape (N, 6))."""
        if self.authors:  # the first pipe of the list whose right edge is at or ahead of the ball's centre
            ahead = self._listed() & (self.px + PIPE_WIDTH >= BALL_X)
            k = np.where(ahead.any(axis=1), np.argmax(ahead, axis=1), np.maximum(self.n_spawned - 1, 0))
        else:
            k0 = np.floor((self.track - (SCREEN + PIPE_WIDTH - BALL_X)) / PIPE_PERIOD)
            k0 = np.maximum(k0, 0).astype(np.int64)
            k = np.where(self._pipe_x(k0) + PIPE_WIDTH >= BALL_X, k0, k0 + 1)
            k = np.clip(k, 0, np.maximum(self.n_spawned - 1, 0))
        top = self.gaps[self._rows, k] - PIPE_GAP / 2
        obs = np.stack(
            [
                self.y / SCREEN,
                (self.vy - VY_CLAMP[0]) / (VY_CLAMP[1] - VY_CLAMP[0]),
                (self.vx - VX_CLAMP[0]) / (VX_CLAMP[1] - VX_CLAMP[0]),
                (self._pipe_x(k) + PIPE_WIDTH - BALL_X) / SCREEN,
                top / SCREEN,
                (SCREEN - top - PIPE_GAP) / SCREEN,
            ],
            axis=1,
        )
        return obs.astype(np.float32)

    def visible_pipes(self, i: int) -> list[tuple[float, float, bool]]:
        """(screen x, top height, hit) of each pipe of ball i now on screen."""
        ks = np.arange(int(self.n_removed[i]), int(self.n_spawned[i]))
        xs = self._pipe_x_of(i, ks)
        return [(float(x), float(self.gaps[i, k] - PIPE_GAP / 2), bool(self.hit[i, k])) for x, k in zip(xs, ks)]

    def course_x(self, i: int) -> np.ndarray:
        """Left edges, in the course frame (``position[0]`` = 86 + track), of ball i's spawned pipes: a pipe's
        screen x plus the track, frozen when it left the list."""
        ks = np.arange(int(self.n_spawned[i]))
        if not self.authors:
            return (SCREEN + PIPE_PERIOD * ks).astype(np.float64)
        return self.px[i, ks] + np.where(ks < self.n_removed[i], self.removed_track[i, ks], self.track[i])

    def _pipe_x_of(self, i: int, ks: np.ndarray) -> np.ndarray:
        return self.px[i, ks] if self.authors else SCREEN + PIPE_PERIOD * ks - self.track[i]
