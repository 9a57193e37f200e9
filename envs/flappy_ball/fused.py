"""The batched Flappy Ball step as one compiled pass over the balls (numba).

:class:`FusedFlappyBallSim` is :class:`~envs.flappy_ball.sim.FlappyBallSim` with
``step`` and ``observe`` done by one numba kernel: sub-steps 3-7 and the next
step's 1-2 for every moving ball, then the observation of every ball, with no
per-ball Python and no pymunk call. Episode starts (``reset``) stay the numpy code
of the base class. The collision test is pymunk's circle-versus-rectangle test in
closed form: the distance from the ball's centre to the nearest point of each pipe
rectangle, strictly below the game's bound (``d < 14``, pymunk asked ``d <= 14 - 1e-7``;
in the authors' game their own closest-point test, ``sqrt(dx**2 + dy**2) < 14 - 1e-3``,
written as they write it). Tests bind the two step for step, the exact-touch case
included; every other rule is the base class's, operation for operation, so the
doubles are the same. The authors' game has its own kernel, :func:`step_observe_authors`:
their loop over the pipe list, the skip after a removal included.
"""

from __future__ import annotations

import numba
import numpy as np

from envs.flappy_ball import sim as fb

_R2 = float(fb.RADIUS * fb.RADIUS)
_HALF_GAP = fb.PIPE_GAP / 2
# The step functions' state, by name, in their arguments' order (after actions and moving balls); the last two
# are the envs.compiled contract's rewards and observations. A test checks them against the kernels' signatures.
AUTHORS_STATE = (
    "p_flap", "p_fwd", "p_grav", "p_drag", "y", "vy", "vx", "last_dy", "px", "track", "removed_track", "gaps", "hit",
    "n_spawned", "n_passed", "n_removed", "hits", "pipe_hits", "offscreen", "pipes", "t", "rewards", "obs",
)  # fmt: skip
CORRECTED_STATE = tuple(name for name in AUTHORS_STATE if name not in ("px", "removed_track"))  # the kernel moves pipes
_PARAMS = {"flap": "flap", "fwd": "fwd", "grav": "gravity", "drag": "drag"}
_VX, _TRACK = AUTHORS_STATE.index("vx"), AUTHORS_STATE.index("track")


@numba.njit(cache=True, inline="always")
def _pipe_x(k, track):
    return float(fb.SCREEN + fb.PIPE_PERIOD * k) - track


@numba.njit(cache=True, inline="always")
def _physics(i, action, p_flap, p_fwd, p_grav, p_drag, y, vy, vx, last_dy):
    """Sub-steps 3-4 for ball i (act, then gravity, clamps, move; the same operations in both games); the
    new vx."""
    dvy = p_flap[i] if action[i, 0] > 0 else 0.0
    dvx = p_fwd[i] if action[i, 1] > 0 else 0.0
    v = min(max(vy[i] + dvy + p_grav[i], fb.VY_CLAMP[0]), fb.VY_CLAMP[1])
    u = min(max(vx[i] + dvx - p_drag[i], fb.VX_CLAMP[0]), fb.VX_CLAMP[1])
    vy[i] = v
    y[i] = y[i] + v
    last_dy[i] = v
    vx[i] = u
    return u


@numba.njit(cache=True, inline="always")
def _observe(obs, i, y, vy, vx, pipe_x, gap):
    """Ball i's six observations, given the left edge and gap centre of the pipe it sees."""
    top = gap - _HALF_GAP
    obs[i, 0] = y[i] / fb.SCREEN
    obs[i, 1] = (vy[i] - fb.VY_CLAMP[0]) / (fb.VY_CLAMP[1] - fb.VY_CLAMP[0])
    obs[i, 2] = (vx[i] - fb.VX_CLAMP[0]) / (fb.VX_CLAMP[1] - fb.VX_CLAMP[0])
    obs[i, 3] = (pipe_x + fb.PIPE_WIDTH - fb.BALL_X) / fb.SCREEN
    obs[i, 4] = top / fb.SCREEN
    obs[i, 5] = (fb.SCREEN - top - fb.PIPE_GAP) / fb.SCREEN


@numba.njit(cache=True)
def _prepare(i, y, last_dy, track, hit, n_spawned, n_removed, hits, offscreen):
    """Sub-steps 1-2 for ball i: spawn a pipe if due, the off-screen check."""
    if n_spawned[i] == 0 or _pipe_x(n_spawned[i] - 1, track[i]) <= fb.SCREEN - fb.PIPE_SPACING - fb.PIPE_WIDTH:
        n_spawned[i] += 1
    if y[i] + fb.RADIUS > fb.SCREEN or y[i] - fb.RADIUS < 0:
        hits[i] += fb.OFFSCREEN_HITS
        offscreen[i] += 1
        y[i] -= last_dy[i]
        for k in range(n_removed[i], n_spawned[i]):
            hit[i, k] = True


@numba.njit(cache=True)
def step_observe(
    action,
    move,
    p_flap,
    p_fwd,
    p_grav,
    p_drag,
    y,
    vy,
    vx,
    last_dy,
    track,
    gaps,
    hit,
    n_spawned,
    n_passed,
    n_removed,
    hits,
    pipe_hits,
    offscreen,
    pipes,
    t,
    rewards,
    obs,
):
    """One step of every ball in ``move`` (rewards written), then every ball's observation."""
    n = y.shape[0]
    last = gaps.shape[1] - 1
    for i in range(n):
        rewards[i] = 0.0
        if not move[i]:
            continue
        before = pipes[i] - hits[i]
        u = _physics(i, action, p_flap, p_fwd, p_grav, p_drag, y, vy, vx, last_dy)
        track[i] = track[i] + u
        # sub-step 5: the one pipe the ball can reach, closest-point distance to its two rectangles
        k = max(int(np.floor((track[i] - (fb.SCREEN + fb.PIPE_WIDTH - (fb.BALL_X - fb.RADIUS))) / fb.PIPE_PERIOD)), 0)
        if not _pipe_x(k, track[i]) + fb.PIPE_WIDTH >= fb.BALL_X - fb.RADIUS:
            k += 1
        if n_removed[i] <= k < n_spawned[i]:
            kc = min(k, last)
            rel_x = fb.BALL_X - _pipe_x(k, track[i])
            rel_y = y[i] - gaps[i, kc]
            dx = rel_x - min(max(rel_x, 0.0), float(fb.PIPE_WIDTH))
            up = max(rel_y + _HALF_GAP, 0.0)  # below the top pipe's lower edge by this much
            down = max(_HALF_GAP - rel_y, 0.0)  # above the bottom pipe's upper edge by this much
            if dx * dx + up * up < _R2 or dx * dx + down * down < _R2:
                hits[i] += 1
                pipe_hits[i] += 1
                hit[i, kc] = True
        if n_removed[i] < n_spawned[i] and _pipe_x(n_removed[i], track[i]) + fb.PIPE_WIDTH <= 0:
            n_removed[i] += 1
        if n_passed[i] < n_spawned[i] and fb.BALL_X - fb.RADIUS > _pipe_x(n_passed[i], track[i]) + fb.PIPE_WIDTH:
            if not hit[i, min(n_passed[i], last)]:
                pipes[i] += 1
            n_passed[i] += 1
        t[i] += 1
        if t[i] < fb.EPISODE_STEPS:
            _prepare(i, y, last_dy, track, hit, n_spawned, n_removed, hits, offscreen)
        rewards[i] = float((pipes[i] - hits[i]) - before)
    for i in range(n):
        k = max(int(np.floor((track[i] - (fb.SCREEN + fb.PIPE_WIDTH - fb.BALL_X)) / fb.PIPE_PERIOD)), 0)
        if not _pipe_x(k, track[i]) + fb.PIPE_WIDTH >= fb.BALL_X:
            k += 1
        k = min(max(k, 0), max(n_spawned[i] - 1, 0))
        _observe(obs, i, y, vy, vx, _pipe_x(k, track[i]), gaps[i, k])


_BOUND = fb.RADIUS - fb.AUTHORS_TOLERANCE


@numba.njit(cache=True, inline="always")
def _authors_touch(x, top, cy):
    """The authors' ``Pipe.hits``: closest point of each rectangle to the ball's centre, distance < 14 - 1e-3."""
    cx = float(fb.BALL_X)
    tx = cx
    if cx < x:
        tx = x
    elif cx > x + fb.PIPE_WIDTH:
        tx = x + fb.PIPE_WIDTH
    dx = cx - tx
    # the top rectangle spans y in [0, top], the bottom one [top + 130, 432]
    ty = cy
    if cy < 0.0:
        ty = 0.0
    elif cy > top:
        ty = top
    dy = cy - ty
    if np.sqrt(dx * dx + dy * dy) < _BOUND:
        return True
    ry = top + fb.PIPE_GAP
    ty = cy
    if cy < ry:
        ty = ry
    elif cy > float(fb.SCREEN):
        ty = float(fb.SCREEN)
    dy = cy - ty
    return np.sqrt(dx * dx + dy * dy) < _BOUND


@numba.njit(cache=True)
def step_observe_authors(
    action,
    move,
    p_flap,
    p_fwd,
    p_grav,
    p_drag,
    y,
    vy,
    vx,
    last_dy,
    px,
    track,
    removed_track,
    gaps,
    hit,
    n_spawned,
    n_passed,
    n_removed,
    hits,
    pipe_hits,
    offscreen,
    pipes,
    t,
    rewards,
    obs,
):
    """:func:`step_observe` for the authors' game: every pipe's screen x in ``px``, moved as they move it."""
    n = y.shape[0]
    last = gaps.shape[1] - 1
    for i in range(n):
        rewards[i] = 0.0
        if not move[i]:
            continue
        before = pipes[i] - hits[i]
        u = _physics(i, action, p_flap, p_fwd, p_grav, p_drag, y, vy, vx, last_dy)
        # sub-steps 5-6: their loop over the list; removing a pipe makes it skip the next one
        skip = False
        first = n_removed[i]
        for k in range(first, n_spawned[i]):
            if skip:
                skip = False
                continue
            px[i, k] = px[i, k] - u
            if _authors_touch(px[i, k], gaps[i, k] - _HALF_GAP, y[i]):
                hits[i] += 1
                pipe_hits[i] += 1
                hit[i, k] = True
            if px[i, k] + fb.PIPE_WIDTH <= 0:  # only the list's first pipe gets here (the others lie 220 px on)
                n_removed[i] = k + 1
                removed_track[i, k] = track[i] + u  # the track after this step (step() adds u to it)
                skip = True
        # sub-step 7
        if n_passed[i] < n_spawned[i] and fb.BALL_X - fb.RADIUS > px[i, min(n_passed[i], last)] + fb.PIPE_WIDTH:
            if not hit[i, min(n_passed[i], last)]:
                pipes[i] += 1
            n_passed[i] += 1
        t[i] += 1
        if t[i] < fb.EPISODE_STEPS:  # the next step's sub-steps 1-2
            if n_spawned[i] == 0 or fb.SCREEN - (px[i, n_spawned[i] - 1] + fb.PIPE_WIDTH) >= fb.PIPE_SPACING:
                px[i, n_spawned[i]] = float(fb.SCREEN)
                n_spawned[i] += 1
            if y[i] + fb.RADIUS > fb.SCREEN or y[i] - fb.RADIUS < 0:
                hits[i] += fb.OFFSCREEN_HITS
                offscreen[i] += 1
                y[i] -= last_dy[i]
                for k in range(n_removed[i], n_spawned[i]):
                    hit[i, k] = True
        rewards[i] = float((pipes[i] - hits[i]) - before)
    for i in range(n):
        k = max(n_spawned[i] - 1, 0)
        for j in range(n_removed[i], n_spawned[i]):
            if px[i, j] + fb.PIPE_WIDTH >= fb.BALL_X:
                k = j
                break
        _observe(obs, i, y, vy, vx, px[i, k], gaps[i, k])


class FusedFlappyBallSim(fb.FlappyBallSim):
    """The batched simulator with ``step`` + ``observe`` in one compiled pass (no pymunk space)."""

    def _build_space(self) -> None:  # the closed-form test needs no space
        self._rewards = np.zeros(self.n)
        self._obs = np.zeros((self.n, 6), dtype=np.float32)  # the kernel rounds each double as astype does

    def _state(self) -> tuple:
        """The game's kernel arguments after (actions, moving balls), in the order of :data:`AUTHORS_STATE` or
        :data:`CORRECTED_STATE`: parameters, state, rewards, observations. Built at each call (a reset may
        replace the arrays)."""
        p = self.params
        arrays = {f"p_{k}": np.ascontiguousarray(p[name]) for k, name in _PARAMS.items()}
        arrays.update(
            {name: getattr(self, name, None) for name in ("y", "vy", "vx", "last_dy", "px", "track", "removed_track")}
        )
        arrays.update({name: getattr(self, name) for name in ("gaps", "hit", "n_spawned", "n_passed", "n_removed")})
        arrays.update(hits=self.hits, pipe_hits=self.pipe_hits, offscreen=self.offscreen_steps, pipes=self.pipes)
        arrays.update(t=self.t, rewards=self._rewards, obs=self._obs)
        return tuple(arrays[name] for name in (AUTHORS_STATE if self.authors else CORRECTED_STATE))

    def step(self, action: np.ndarray, m: np.ndarray) -> np.ndarray:
        step = authors_steps_state if self.authors else corrected_steps_state
        step(np.ascontiguousarray(action), np.ascontiguousarray(m, dtype=np.bool_), self._state())
        self._fresh = True
        return self._rewards.copy()

    def compiled_step(self):
        """(step function, its state): ``fn(actions (n, 2), moving (n,) bool, state)`` does what :meth:`step`
        does, compiled, writing the rewards to ``state[REWARDS]`` and the observations to ``state[OBS]`` (the
        :mod:`envs.compiled` contract; :meth:`observe` then returns them)."""
        self._fresh = True  # observe() returns what the steps write
        return (authors_steps_state if self.authors else corrected_steps_state), self._state()

    def observe(self) -> np.ndarray:
        if not getattr(self, "_fresh", False):  # after a reset: the base class's observation
            return super().observe()
        self._fresh = False
        return self._obs.copy()

    def reset(self, mask, rngs, params, courses=None) -> None:
        super().reset(mask, rngs, params, courses)
        self._fresh = False


@numba.njit(cache=True)
def authors_steps_state(action, move, state):
    """One step of the authors' game (:func:`step_observe_authors` on :meth:`FusedFlappyBallSim._state`), then
    the course position of each moving ball (not used by their rules): what ``step`` and a compiled rollout
    loop call."""
    step_observe_authors(action, move, *state)
    vx, track = state[_VX], state[_TRACK]
    for i in range(track.shape[0]):
        track[i] += vx[i] if move[i] else 0.0


@numba.njit(cache=True)
def corrected_steps_state(action, move, state):
    """:func:`authors_steps_state` for the corrected game (``rules="corrected"``: the kernel moves the track)."""
    step_observe(action, move, *state)
