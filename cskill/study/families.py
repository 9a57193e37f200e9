"""Reading many tests at once, and how large an advantage the data leave standing.

- :func:`holm` and :func:`benjamini_hochberg`: adjusted p of a family of tests (the family-wise error rate and
  the false discovery rate); :func:`adjust_family` puts both beside each uncorrected p of a claim table.
- :func:`advantage_bound`: the largest advantage of one group over another compatible with the per-seed
  means (a one-sided 95 % bound), in the objective's units and as a share of the other's mean.
"""

from __future__ import annotations

import numpy as np


def holm(p: list[float]) -> list[float]:
    """Holm's step-down adjusted p of a family (same order), controlling the family-wise error rate."""
    m, order = len(p), np.argsort(p, kind="stable")
    out, running = np.empty(m), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out.tolist()


def benjamini_hochberg(p: list[float]) -> list[float]:
    """Benjamini-Hochberg adjusted p (q values) of a family (same order), controlling the false discovery rate."""
    m, order = len(p), np.argsort(p, kind="stable")
    out, running = np.empty(m), 1.0
    for rank in range(m - 1, -1, -1):
        i = order[rank]
        running = min(running, p[i] * m / (rank + 1))
        out[i] = min(1.0, running)
    return out.tolist()


def adjust_family(rows: list[dict]) -> int:
    """Put Holm- and BH-adjusted p (``holm_p``, ``bh_q``) beside the uncorrected ``perm_p`` of every testable row;
    the family is the rows given (one analysis of one study). Returns its size."""
    testable = [r for r in rows if r["verdict"] != "not testable"]
    ps = [float(r["perm_p"]) for r in testable]
    for r, h, q in zip(testable, holm(ps), benjamini_hochberg(ps)):
        r["holm_p"], r["bh_q"] = h, q
    return len(testable)


def advantage_bound(first: dict, second: dict, sense: str) -> dict:
    """The largest advantage of the first group over the second that the data leave standing: the one-sided 95 %
    upper bound on (second - first) for a minimised objective, (first - second) for a maximised one, by Welch's t
    on the per-seed means (a bootstrap percentile bound is too narrow at five seeds a side); and that bound as a
    share of the second group's mean (``None`` when its mean is 0)."""
    x, y = np.array(list(first.values()), float), np.array(list(second.values()), float)
    if len(x) < 2 or len(y) < 2:
        return {}
    from scipy import stats as sps

    adv = (x.mean() - y.mean()) * (1.0 if sense == "max" else -1.0)
    vx, vy = x.var(ddof=1) / len(x), y.var(ddof=1) / len(y)
    se = float(np.sqrt(vx + vy))
    if se == 0.0:
        bound = float(adv)
    else:
        df = (vx + vy) ** 2 / (vx**2 / (len(x) - 1) + vy**2 / (len(y) - 1)) if vx + vy > 0 else len(x) + len(y) - 2
        bound = float(adv + sps.t.ppf(0.95, df) * se)
    base = float(abs(y.mean()))
    return {"advantage": float(adv), "advantage_bound95": bound, "bound_share": bound / base if base > 0 else None}
