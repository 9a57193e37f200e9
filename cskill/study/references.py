"""Reference controllers on the study's episodes: what is achievable (a planner) and a floor (a fixed heuristic).

A domain names its references as data (``references: {planner: "module:function", ...}``),
reached by import path like an env id; each function takes ``(names, params (N, n),
seeds (N,), options {name: (N,)})`` for the study's N episodes, plus the domain's
``env_kwargs`` as keyword arguments when it has any (an env's game, say: the
references play the game the networks play), and returns per-episode
arrays keyed by the env's info keys (``info:KEY`` sources), or ``return`` / ``length``.
Results are cached per domain, reference, env kwargs, episode set (a hash of the parameters,
seeds and options) and the reference module's ``VERSION`` in ``cache_dir``, so a study
does not recompute them.

With a ``planner`` and a ``heuristic`` reference the study adds: per grid point both
scores; each network's safety score normalized between them (0 = heuristic, 1 =
planner), as maps and distributions; the share of each group's f0 that falls in
worlds the planner itself does not solve; and the seed-level comparisons repeated on
the feasible part of the grid, the points where the planner's mean scores meet the
domain's ``feasible`` rule (default: its safety rule).
"""

from __future__ import annotations

import hashlib
import importlib
import json
import warnings
from pathlib import Path

import numpy as np

from cskill.domain import Domain, TaskSet
from cskill.evaluation import Table
from cskill.study import episode_cache
from cskill.study.episode_cache import tasks_digest

FLOOR, TOP = "heuristic", "planner"


def plain_kwargs(domain: Domain) -> dict:
    """The domain's env kwargs as a plain, sorted dict."""
    return {k: domain.cfg.env_kwargs[k] for k in sorted(domain.cfg.env_kwargs)}


def _key(domain: Domain, name: str, target: str, tasks: TaskSet) -> str:
    """The cache key: the domain, the reference, the episodes and the reference module's ``VERSION`` (when it
    has one: a module bumps it when its results change, e.g. a new default budget)."""
    h = hashlib.sha256()
    words = [domain.name, name, target, list(tasks.names)]
    if domain.cfg.env_kwargs:
        words.append(plain_kwargs(domain))
    version = getattr(importlib.import_module(target.partition(":")[0]), "VERSION", None)
    if version is not None:
        words.append(version)
    h.update(json.dumps(words).encode())
    tasks_digest(h, tasks)
    return h.hexdigest()[:16]


def evaluate(domain: Domain, tasks: TaskSet, cache_dir: Path, progress=print) -> dict[str, dict[str, np.ndarray]]:
    """Each reference's per-episode f0, f1 (natural sense) and metrics, shaped (tasks, episodes)."""
    out = {}
    flat = {k: v.reshape(-1) for k, v in tasks.options.items()}
    sources = [o.source for o in domain.objectives] + [m.source for m in domain.cfg.metrics]
    cols = ["f0", "f1", *domain.metric_names]
    for name, target in domain.cfg.references.items():
        k = _key(domain, name, target, tasks)
        path = Path(cache_dir) / f"{domain.name}_{name}_{k}.npz"
        res = episode_cache.load(path, tasks.n_episodes, k, tuple(cols), warn=progress or print)
        if res is None:
            module, _, fn = target.partition(":")
            if progress:
                progress(f"reference {name!r} ({target}) on {tasks.n_episodes} episodes -> {path}")
            raw = getattr(importlib.import_module(module), fn)(
                tasks.names,
                tasks.params.reshape(-1, len(tasks.names)),
                tasks.seeds.reshape(-1),
                flat,
                **plain_kwargs(domain),
            )
            res = {
                c: np.asarray(raw[s[5:] if s.startswith("info:") else s], dtype=np.float64)
                for c, s in zip(cols, sources)
            }
            episode_cache.save(path, res, k)
        out[name] = {c: res[c].reshape(tasks.seeds.shape) for c in cols}
    return out


def subset(tasks: TaskSet, steps: int | None) -> np.ndarray:
    """The tasks on a coarser grid: per parameter axis ``steps`` of its values, evenly spread and ends included
    (all tasks when ``steps`` is None or the grid is no finer)."""
    keep = np.ones(tasks.n_tasks, dtype=bool)
    if steps is None:
        return np.flatnonzero(keep)
    for j in range(len(tasks.names)):
        col = tasks.params[:, 0, j]
        values = np.unique(col)
        if len(values) > steps:
            chosen = values[np.unique(np.round(np.linspace(0, len(values) - 1, steps)).astype(int))]
            keep &= np.isin(col, chosen)
    return np.flatnonzero(keep)


def restrict(table: Table, idx: np.ndarray) -> Table:
    """The rows of the tasks ``idx``, their task index renumbered 0..len(idx)-1 (as in ``tasks.take(idx)``)."""
    rows = np.isin(table["task"], idx)
    out = {k: v[rows] for k, v in table.items()}
    renumber = np.full(max(int(table["task"].max()), int(idx.max())) + 1, -1)
    renumber[idx] = np.arange(len(idx))
    out["task"] = renumber[out["task"]]
    return out


def _per_task(table: Table, net: int, col: str, n_tasks: int) -> np.ndarray:
    m = table["network"] == net
    return np.bincount(table["task"][m], table[col][m], n_tasks) / np.maximum(
        np.bincount(table["task"][m], minlength=n_tasks), 1
    )


def normalized(x: np.ndarray, floor: np.ndarray, top: np.ndarray) -> np.ndarray:
    """(x - floor) / (top - floor): 0 = the heuristic's score, 1 = the planner's; NaN where the two are equal."""
    span = top - floor
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(np.abs(span) > 1e-9, (x - floor) / np.where(span == 0, 1.0, span), np.nan)


def analyse(table: Table, nets, domain: Domain, refs: dict, seed: int, n_boot: int) -> tuple[dict, dict]:
    """The references' summary and the per-network normalized scores; returns (stats, per-task arrays)."""
    from cskill.study.runs import family, group
    from cskill.study.stats import groups_of, seed_summary, seed_tests

    n_tasks = next(iter(refs.values()))["f0"].shape[0]
    means = {name: np.stack([r["f0"].mean(1), r["f1"].mean(1)], 1) for name, r in refs.items()}
    st: dict = {
        "references": {name: {"mean": dict(zip(domain.obj_names, m.mean(0).tolist()))} for name, m in means.items()}
    }
    arrays: dict = {}
    if FLOOR in refs:  # per group: on how much of the grid its networks beat the floor (each objective's sense)
        st["better_than_floor"] = {}
        for g, idx in groups_of(nets).items():
            share = {}
            for j, ob in enumerate(domain.objectives):
                x = np.stack([_per_task(table, i, f"f{j}", n_tasks) for i in idx])
                floor = means[FLOOR][:, j]
                better = x < floor if ob.sense.value == "min" else x > floor
                share[ob.name] = float(better.mean())
            st["better_than_floor"][g] = share
    if TOP not in refs or FLOOR not in refs:
        return st, arrays
    rules = domain.cfg.feasible or domain.cfg.safety
    feasible = domain.rule_mask(means[TOP], rules)
    which = "feasible rule" if domain.cfg.feasible else "safety rule"
    text = " and ".join(f"{r.objective} {r.op.value} {r.value:g}" for r in rules) or "none (every point)"
    st["feasible"] = {
        "rule": f"the planner's mean scores at the point meet the domain's {which}: {text}",
        "points": int(feasible.sum()),
        "of": int(n_tasks),
        "share": float(feasible.mean()),
    }
    arrays["feasible"] = feasible
    sense = domain.objectives[0].sense.value
    per_group = {}
    for g, idx in groups_of(nets).items():
        nets_f0 = np.stack([_per_task(table, i, "f0", n_tasks) for i in idx])
        norm = normalized(nets_f0, means[FLOOR][:, 0], means[TOP][:, 0])
        with warnings.catch_warnings():  # all-NaN points (planner = heuristic) stay NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            arrays[f"normalized_{g}"] = np.nanmedian(norm, axis=0)
        entry = {
            "normalized_mean": float(np.nanmean(norm)),
            "normalized_median": float(np.nanmedian(norm)),
            "normalized_points": int(np.isfinite(norm).sum()),
        }
        if sense == "min":
            total = nets_f0.sum()
            entry["share_of_f0_in_infeasible_worlds"] = float(nets_f0[:, ~feasible].sum() / total) if total else 0.0
        per_group[g] = entry
    st["groups"] = per_group
    keep = np.isin(table["task"], np.flatnonzero(feasible))
    if keep.any():
        sub = {k: v[keep] for k, v in table.items()}
        summary = seed_summary(sub, nets, domain, seed, n_boot)
        st["feasible_seed_summary"] = summary
        st["feasible_seed_tests"] = seed_tests(summary, domain, seed, n_boot)
        if any(group(n) != family(n) for n in nets):  # the secondary analysis's grouping, on the same points
            every = seed_summary(sub, nets, domain, seed, n_boot, by_arch=True)
            st["feasible_all_runs_seed_summary"] = every
            st["feasible_all_runs_seed_tests"] = seed_tests(every, domain, seed, n_boot)
    return st, arrays
