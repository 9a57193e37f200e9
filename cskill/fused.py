"""The population's time step as one compiled pass (numba): the fast path of :class:`~cskill.networks.PopulationNet`.

:class:`FusedPopulationNet` plays the same genomes as ``PopulationNet`` (and so as
:class:`~cskill.networks.ContextSkillNet`), but one step of every rollout is one
numba call instead of about twenty small torch calls. Two things make it fast:

- **Slots innermost.** Every weight is expanded once to one copy per rollout slot,
  stored ``(inputs, outputs, slots)``; a layer is then ``out[o, :] += x[i, :] *
  w[i, o, :]`` over contiguous rows of all slots, which LLVM vectorizes (AVX2/512),
  instead of ~100 tiny GEMMs of 4 rows. The copies cost ``slots x n_params x 4``
  bytes (384 FB rollouts of CS: 1.9 MB, in L2).
- **A vectorizable tanh.** ``math.tanh`` is a scalar libm call (no SVML here); the
  activations use a rational minimax form (degree 13/6, Eigen's float tanh
  coefficients) that is plain multiply/add/divide, evaluated in float64 and rounded,
  and sigmoid(x) = (1 + tanh(x/2)) / 2. Compiled with ``error_model="numpy"`` so the
  divisions are not guarded (the guard blocks vectorization) and without fastmath,
  so the result does not depend on the CPU's vector width.

Accuracy (tested): the activation is within 7e-8 of the exact tanh (torch's within
3e-8; float32's spacing below 1 is 6e-8). Over 200 LSTM steps the actions are as
close to a float64 ``ContextSkillNet`` as torch's own float32 modules are (both a few
1e-6), and a rollout's table on the test episodes equals the torch path's. Results
are float32-close to the torch path, not bitwise: a network output within ~1e-6 of
an action threshold can come out the other way. NaN propagates (the clamps are
selects), so a NaN genome still yields NaN actions and the engine's clear error.
"""

from __future__ import annotations

import numba
import numpy as np
import torch

from cskill.networks import CONTEXT_SIZE, PopulationNet
from envs.compiled import OBS, REWARDS, CompiledRunner, CompiledStep

_F = np.float32
# tanh(x) ~ x P(x^2) / Q(x^2): Eigen's float32 minimax coefficients (degree 13/6), evaluated here in float64
_P = (
    4.89352455891786e-03,
    6.37261928875436e-04,
    1.48572235717979e-05,
    5.12229709037114e-08,
    -8.60467152213735e-11,
    2.00018790482477e-13,
    -2.76076847742355e-16,
)
_Q = (4.89352518554385e-03, 2.26843463243900e-03, 1.18534705686654e-04, 1.19825839466702e-06)
A1, A3, A5, A7, A9, A11, A13 = (float(_F(v)) for v in _P)
B0, B2, B4, B6 = (float(_F(v)) for v in _Q)
CLAMP = 8.9  # in float64 the form stays within 3e-8 of tanh up to 9 and below 1; tanh(8.9) = 1 - 3.7e-8
HALF = _F(0.5)
_JIT = dict(error_model="numpy", cache=True)


@numba.njit(inline="always", **_JIT)
def fast_tanh(x):
    """tanh of a float32, evaluated in float64 and rounded (|error| < 7e-8); NaN in, NaN out."""
    x = np.float64(x)
    x = CLAMP if x > CLAMP else x
    x = -CLAMP if x < -CLAMP else x
    x2 = x * x
    p = x2 * A13 + A11
    p = x2 * p + A9
    p = x2 * p + A7
    p = x2 * p + A5
    p = x2 * p + A3
    p = x2 * p + A1
    p = x * p
    q = x2 * B6 + B4
    q = x2 * q + B2
    q = x2 * q + B0
    return np.float32(p / q)


@numba.njit(**_JIT)
def tanh_array(x):
    """``fast_tanh`` of every element (tests and the bench)."""
    out = np.empty_like(x)
    flat, res = x.reshape(-1), out.reshape(-1)
    for i in range(flat.shape[0]):
        res[i] = fast_tanh(flat[i])
    return out


@numba.njit(**_JIT)
def _dense(x, x0, n_in, w, b, out, o0, n_out):
    """out[o0 + o, :] = b[o, :] + sum_i x[x0 + i, :] * w[i, o, :]."""
    S = out.shape[1]
    for o in range(n_out):
        for s in range(S):
            out[o0 + o, s] = b[o, s]
    for i in range(n_in):
        for o in range(n_out):
            for s in range(S):
                out[o0 + o, s] += x[x0 + i, s] * w[i, o, s]


@numba.njit(**_JIT)
def _tanh_rows(a, lo, hi):
    for o in range(lo, hi):
        for s in range(a.shape[1]):
            a[o, s] = fast_tanh(a[o, s])


@numba.njit(**_JIT)
def _sigmoid_rows(a, lo, hi):
    for o in range(lo, hi):
        for s in range(a.shape[1]):
            a[o, s] = HALF * fast_tanh(HALF * a[o, s]) + HALF


@numba.njit(**_JIT)
def step_kernel(obs, h, c, w_in, b_in, w_s2, b_s2, w_c0, b_c0, w_c2, b_c2, pre, x, hid, act, has_context):
    """One step of every slot. obs (n_obs, S); h, c (K, S) updated in place; act (n_act, S) written.

    ``pre`` rows: the LSTM gates (i, f, g, o; 4K rows, when ``has_context``) then the skill's
    hidden layer (``w_s2.shape[0]`` rows, 0 without a skill); ``x`` the controller input
    [h (K rows, with context), skill output (5 rows, with a skill)].
    """
    n_obs = obs.shape[0]
    K = h.shape[0]
    G = 4 * K if has_context else 0
    H = w_s2.shape[0]
    S = obs.shape[1]
    _dense(obs, 0, n_obs, w_in, b_in, pre, 0, G + H)
    if has_context:
        for k in range(K):  # the gates also read h (the skill's block on h is zero and skipped)
            for o in range(G):
                for s in range(S):
                    pre[o, s] += h[k, s] * w_in[n_obs + k, o, s]
        _sigmoid_rows(pre, 0, 2 * K)
        _tanh_rows(pre, 2 * K, 3 * K)
        _sigmoid_rows(pre, 3 * K, G)
        for k in range(K):
            for s in range(S):
                cc = pre[K + k, s] * c[k, s] + pre[k, s] * pre[2 * K + k, s]
                c[k, s] = cc
                hh = pre[3 * K + k, s] * fast_tanh(cc)
                h[k, s] = hh
                x[k, s] = hh
    k0 = K if has_context else 0
    if H > 0:
        _tanh_rows(pre, G, G + H)
        _dense(pre, G, H, w_s2, b_s2, x, k0, w_s2.shape[1])
        _tanh_rows(x, k0, x.shape[0])
    _dense(x, 0, x.shape[0], w_c0, b_c0, hid, 0, hid.shape[0])
    _tanh_rows(hid, 0, hid.shape[0])
    _dense(hid, 0, hid.shape[0], w_c2, b_c2, act, 0, act.shape[0])
    _tanh_rows(act, 0, act.shape[0])


@numba.njit(error_model="numpy")  # not cacheable: numba compiles it for the env step function it is given
def run_threshold(
    k, step, state, move, obs0, returns, active, h, c, w_in, b_in, w_s2, b_s2, w_c0, b_c0, w_c2, b_c2, pre, x, hid, act,
    has_context, obs_t, bits,
):  # fmt: skip
    """k steps of the population and a ``MultiBinary`` env in one compiled loop: the network's step
    (:func:`step_kernel`), an output > 0 fires (``threshold``, as ``Domain.map_actions``), then the env's compiled
    ``step(bits, move, state)``, which writes its rewards to ``state[REWARDS]`` and its observations to
    ``state[OBS]`` (the :mod:`envs.compiled` contract; starting from ``obs0``); each step's reward of the active
    slots is added to ``returns``. Returns the steps done: fewer than k when a network output NaN (that step is
    not taken)."""
    obs = state[OBS]
    rewards = state[REWARDS]
    S, n_obs = obs.shape
    for s in range(S):  # (a loop: numba's slice assignment alone costs seconds of compile time)
        for j in range(n_obs):
            obs[s, j] = obs0[s, j]
    for t in range(k):
        for s in range(S):
            for j in range(n_obs):
                obs_t[j, s] = obs[s, j]
        step_kernel(obs_t, h, c, w_in, b_in, w_s2, b_s2, w_c0, b_c0, w_c2, b_c2, pre, x, hid, act, has_context)
        for s in range(S):
            for j in range(act.shape[0]):
                v = act[j, s]
                if v != v:
                    return t
                bits[s, j] = 1 if v > 0 else 0
        step(bits, move, state)
        for s in range(S):
            returns[s] += rewards[s] if active[s] else 0.0
    return k


def _per_slot(w: torch.Tensor, n_tasks: int) -> np.ndarray:
    """(P, in, out) -> (in, out, P * n_tasks): slot p * n_tasks + t holds individual p's copy."""
    return np.ascontiguousarray(np.repeat(w.numpy(), n_tasks, axis=0).transpose(1, 2, 0))


class FusedPopulationNet:
    """``P`` genomes on ``n_tasks`` rollouts each, slot ``p * n_tasks + t`` (the engine's order).

    ``reset(mask)`` zeroes the memory of the slots where mask (S,) is True (all when None);
    ``act(obs)`` maps (S, n_obs) float32 observations to (S, n_act) controller outputs.
    """

    def __init__(self, genomes, arch: str, n_obs: int, n_act: int, n_tasks: int):
        ref = PopulationNet(torch.as_tensor(genomes, dtype=torch.float32), arch, n_obs, n_act)  # checks, rearranges
        T = n_tasks
        self.S, self.n_obs, self.has_context = ref.P * T, n_obs, ref.has_context
        g = 4 * CONTEXT_SIZE if ref.has_context else 0
        # the first layer keeps its rows on obs (all columns) and on h (the gate columns)
        self.w_in = _per_slot(ref.w_in, T)
        self.b_in = _per_slot(ref.b_in, T)[0]
        if ref.has_skill:
            self.w_s2, self.b_s2 = _per_slot(ref.w_s2, T), _per_slot(ref.b_s2, T)[0]
        else:
            self.w_s2, self.b_s2 = np.zeros((0, 0, self.S), _F), np.zeros((0, self.S), _F)
        self.w_c0, self.b_c0 = _per_slot(ref.w_c0, T), _per_slot(ref.b_c0, T)[0]
        self.w_c2, self.b_c2 = _per_slot(ref.w_c2, T), _per_slot(ref.b_c2, T)[0]
        self.h = np.zeros((CONTEXT_SIZE, self.S), _F)
        self.c = np.zeros((CONTEXT_SIZE, self.S), _F)
        self.pre = np.zeros((g + self.w_s2.shape[0], self.S), _F)
        self.x = np.zeros((self.w_c0.shape[0], self.S), _F)
        self.hid = np.zeros((self.w_c0.shape[1], self.S), _F)
        self.out = np.zeros((n_act, self.S), _F)

    def reset(self, mask: np.ndarray | None) -> None:
        if mask is None:
            self.h[:] = 0
            self.c[:] = 0
        else:
            self.h[:, mask] = 0
            self.c[:, mask] = 0

    def act(self, obs: np.ndarray) -> np.ndarray:
        if obs.shape != (self.S, self.n_obs):
            raise ValueError(f"observations of shape {obs.shape}, expected {(self.S, self.n_obs)}")
        step_kernel(
            np.ascontiguousarray(obs.T, dtype=_F),
            self.h,
            self.c,
            self.w_in,
            self.b_in,
            self.w_s2,
            self.b_s2,
            self.w_c0,
            self.b_c0,
            self.w_c2,
            self.b_c2,
            self.pre,
            self.x,
            self.hid,
            self.out,
            self.has_context,
        )
        return self.out.T

    def threshold_runner(self) -> CompiledRunner:
        """A runner for ``envs.wrappers``' ``run_compiled`` (an :class:`envs.compiled.CompiledRunner`): k steps of
        these networks and a compiled ``MultiBinary`` env (an output > 0 fires), in one compiled loop; returns the
        steps done."""
        obs_t = np.zeros((self.n_obs, self.S), _F)
        bits = np.zeros((self.S, self.out.shape[0]), np.int8)

        def run(k: int, offer: CompiledStep, obs0: np.ndarray, returns: np.ndarray, active: np.ndarray) -> int:
            return run_threshold(
                k, offer.step, offer.state, offer.moving, obs0, returns, active, self.h, self.c, self.w_in,
                self.b_in, self.w_s2, self.b_s2, self.w_c0, self.b_c0, self.w_c2, self.b_c2, self.pre, self.x,
                self.hid, self.out, self.has_context, obs_t, bits,
            )  # fmt: skip

        return run

    @property
    def context(self) -> np.ndarray:
        """The context memory h of every slot, (S, K)."""
        return self.h.T
