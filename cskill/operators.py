"""pymoo's SBX with its arithmetic compiled: the same draws, the same children, bit for bit.

pymoo's ``cross_sbx`` is about half of a generation's ask with a thousand genes: it repeats the bounds and
settings over every gene of every mating and evaluates both branches of its spread factor on every crossed
gene. :func:`cross_sbx` draws the same random numbers, in the same order, from the same generator, and
computes each crossed gene's two children in one compiled loop with pymoo's formula, operation for operation
(IEEE arithmetic, no fused multiply-add, the C library's ``pow``). Its children equal pymoo's bit for bit
where numpy's ``power`` calls the C library's too, as on every CPU without AVX-512 (``tests/test_operators.py``
compares them on many draws, and the committed runs' checkpoints replay through it to their recorded digests).
On a CPU with AVX-512 numpy uses its own vectorized ``power`` instead, and a child may differ from pymoo's in
its last bit; this module's children stay those of the runs made without it. :class:`SBX` is pymoo's class
with only that function changed: its settings, name and summary are pymoo's.
"""

from __future__ import annotations

import numba
import numpy as np
from pymoo.core.variable import get
from pymoo.operators.crossover import sbx as pymoo_sbx


@numba.njit(cache=True)
def _betaq(beta: float, rand: float, eta: float) -> float:
    """pymoo's ``calc_betaq`` for one gene (0 where its ``alpha`` is NaN, as pymoo's masks leave it)."""
    alpha = 2.0 - np.power(beta, -(eta + 1.0))
    inv = 1.0 / alpha
    if rand <= inv:
        return np.power(rand * alpha, 1.0 / (eta + 1.0))
    if rand > inv:
        return np.power(1.0 / (2.0 - rand * alpha), 1.0 / (eta + 1.0))
    return 0.0


@numba.njit(cache=True)
def _children(Q, X, rows, cols, xl, xu, eta, prob_bin, rand, exch):  # pragma: no cover  (compiled)
    """Each crossed gene k (mating rows[k], gene cols[k]): its two children into Q, as pymoo computes them."""
    for k in range(rows.shape[0]):
        i, j = rows[k], cols[k]
        p1, p2 = X[0, i, j], X[1, i, j]
        sm = p1 < p2
        y1 = p1 if sm else p2
        y2 = p2 if sm else p1
        delta = y2 - y1
        e = eta[i, 0]
        b1 = _betaq(1.0 + (2.0 * (y1 - xl[j]) / delta), rand[k], e)
        c1 = 0.5 * ((y1 + y2) - b1 * delta)
        b2 = _betaq(1.0 + (2.0 * (xu[j] - y2) / delta), rand[k], e)
        c2 = 0.5 * ((y1 + y2) + b2 * delta)
        child1 = c1 if sm else c2
        child2 = c2 if sm else c1
        if (exch[k] < prob_bin[i, 0]) != (p1 > p2):
            child1, child2 = child2, child1
        Q[0, i, j] = child1
        Q[1, i, j] = child2


def cross_sbx(X, xl, xu, eta, prob_var, prob_bin, eps=1.0e-14, random_state=None):
    """pymoo's ``cross_sbx`` (same arguments, same draws, same result; ``X`` float64)."""
    _, n_matings, n_var = X.shape
    cross = random_state.random((n_matings, n_var)) < prob_var
    cross[np.abs(X[0] - X[1]) <= eps] = False
    cross[:, xl == xu] = False
    rows, cols = np.nonzero(cross)  # the order in which pymoo's boolean masks pick the crossed genes
    rand = random_state.random(len(rows))
    exch = random_state.random(len(rows))
    Q = np.copy(X)
    _children(
        Q,
        X,
        rows,
        cols,
        np.asarray(xl, dtype=np.float64),
        np.asarray(xu, dtype=np.float64),
        np.asarray(eta, dtype=np.float64),
        np.asarray(prob_bin, dtype=np.float64),
        rand,
        exch,
    )
    np.clip(Q, xl, xu, out=Q)  # pymoo's repair_clamp: out-of-bounds genes onto their bound, NaN left as it is
    return Q


class SBX(pymoo_sbx.SBX):
    """pymoo's ``SBX``, its ``_do`` as pymoo's with :func:`cross_sbx` (the name stays ``SBX``)."""

    def __init__(self, **kwargs):
        super().__init__(name="SBX", **kwargs)

    def _do(self, problem, X, *args, random_state=None, **kwargs):
        _, n_matings, _ = X.shape
        eta, prob_var, prob_exch, prob_bin = get(
            self.eta, self.prob_var, self.prob_exch, self.prob_bin, size=(n_matings, 1)
        )
        rand = random_state.random((len(prob_bin), 1))
        prob_bin[rand > prob_exch] = 0.0
        Q = cross_sbx(X.astype(float), problem.xl, problem.xu, eta, prob_var, prob_bin, random_state=random_state)
        if self.n_offsprings == 1:
            rand = random_state.random(size=n_matings) < 0.5
            Q[0, rand] = Q[1, rand]
            Q = Q[[0]]
        return Q
