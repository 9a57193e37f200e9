"""The generalization study: frozen final networks on paired test episodes far outside training.

Every grid point (all parameters varied at once, equal steps per axis over the
domain's ``general`` ranges) is a task with fresh context memory, played for
``general_episodes`` episodes; the seeds come from the study's seed, so every
network meets exactly the same episodes and results pair up episode by episode.
"""

from __future__ import annotations

import glob
import itertools
import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import multiprocessing as mp
import numpy as np
import torch
from scipy import stats

from cskill.domain import Domain, TaskSet
from cskill.rollout import Table, rollout

PAIRS = (("cs", "s"), ("cs", "c"), ("c", "s"))
_MAX_SLOTS = 4096  # slots per rollout call (memory bound)


@dataclass
class Network:
    """A frozen final network of one run."""

    run: str
    arch: str
    seed: int
    genome: np.ndarray
    domain: dict

    @property
    def label(self) -> str:
        return f"{self.arch}/seed{self.seed}"


def find_runs(patterns: Sequence[str | Path]) -> list[str]:
    """Run directories from paths or glob patterns (keeping the finished runs a pattern matches), each once."""
    out: list[str] = []
    for p in map(str, patterns):
        if glob.has_magic(p):
            hits = [h for h in sorted(glob.glob(p)) if os.path.exists(os.path.join(h, "final", "network.pt"))]
            if not hits:
                raise FileNotFoundError(f"no finished run (with final/network.pt) matches {p!r}")
        else:
            hits = [p]
        out += [h for h in hits if h not in out]
    return out


def load_networks(patterns: Sequence[str | Path]) -> list[Network]:
    """The final network (``final/network.pt``) of each run directory or glob match, with clear errors."""
    nets = []
    for run in find_runs(patterns):
        path = Path(run) / "final" / "network.pt"
        if not path.exists():
            raise FileNotFoundError(f"{path} does not exist: is {run} a finished training run?")
        try:
            blob = torch.load(path, map_location="cpu", weights_only=False)
            nets.append(Network(str(run), blob["arch"], int(blob["seed"]), blob["genome"].numpy(), blob["domain"]))
        except (KeyError, RuntimeError, EOFError, OSError) as err:
            raise ValueError(f"{path} is not a readable cskill network ({err})") from err
    names = {n.domain["name"] for n in nets}
    if len(names) > 1:
        raise ValueError(f"the runs come from different domains {sorted(names)}; study one domain at a time")
    return nets


def grid_points(domain: Domain, steps: int | None = None) -> np.ndarray:
    """All combinations of ``steps`` equally spaced values per parameter over its ``general`` range."""
    axes = []
    for name in domain.names:
        p = domain.cfg["parameters"][name]
        axes.append(np.linspace(p["general"][0], p["general"][1], steps or p["grid_steps"]))
    return np.array(list(itertools.product(*axes)), dtype=np.float64)


def study_tasks(domain: Domain, seed: int, steps: int | None = None, episodes: int | None = None) -> TaskSet:
    """The study's paired test episodes: one task per grid point."""
    return domain.fixed_tasks(grid_points(domain, steps), episodes or domain.cfg["general_episodes"], seed)


def _chunk_rollout(genomes: np.ndarray, tasks: TaskSet, domain_cfg: dict, arch: str) -> Table:
    torch.set_num_threads(1)
    return rollout(genomes, tasks, Domain(domain_cfg), arch)


def _split(tasks: TaskSet, n: int) -> list[tuple[int, TaskSet]]:
    bounds = np.linspace(0, tasks.n_tasks, n + 1).astype(int)
    return [(a, TaskSet(tasks.names, tasks.params[a:b], tasks.seeds[a:b])) for a, b in zip(bounds, bounds[1:]) if b > a]


def evaluate_networks(nets: list[Network], domain: Domain, tasks: TaskSet, workers: int,
                      progress: Callable[[int], None] | None = None) -> Table:
    """Play every network on every test episode (batched per architecture, tasks split over processes)."""
    jobs = []  # (network indices, first task, task chunk, genomes, arch)
    for arch in sorted({n.arch for n in nets}):
        idx = np.array([i for i, n in enumerate(nets) if n.arch == arch])
        genomes = np.stack([nets[i].genome for i in idx]).astype(np.float32)
        n_chunks = -(-tasks.n_tasks // max(1, _MAX_SLOTS // len(idx)))
        for start, sub in _split(tasks, -(-n_chunks // workers) * workers):  # a multiple of the workers
            jobs.append((idx, start, sub, genomes, arch))
    parts: list[Table] = []
    pool = ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) if workers > 1 else None
    try:
        futures = [pool.submit(_chunk_rollout, g, sub, domain.cfg, arch) if pool else None
                   for _, _, sub, g, arch in jobs]
        for (idx, start, sub, g, arch), fut in zip(jobs, futures):
            part = fut.result() if fut else _chunk_rollout(g, sub, domain.cfg, arch)
            part["task"] = part["task"] + start
            part["network"] = idx[part.pop("individual")]
            parts.append(part)
            if progress:
                progress(sub.n_tasks * len(idx))
    finally:
        if pool:
            pool.shutdown(cancel_futures=True)
    table = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    order = np.lexsort((table["episode"], table["task"], table["network"]))
    return {k: v[order] for k, v in table.items()}


# ------------------------------------------------------------------ statistics
def paired(table: Table, a: int, b: int, objective: str) -> np.ndarray:
    """Per-episode differences a - b of one objective ('f0' or 'f1'); episodes aligned by (task, episode)."""
    ta, tb = (table[objective][table["network"] == n] for n in (a, b))
    if len(ta) != len(tb):
        raise ValueError(f"networks {a} and {b} did not play the same episodes")
    return ta - tb


def wilcoxon(diff: np.ndarray) -> dict[str, float]:
    """Wilcoxon signed-rank test of paired differences, with the matched-pairs rank-biserial effect size.

    Zero differences are dropped (Wilcox's method). ``effect`` = (W+ - W-) / (W+ + W-)
    in [-1, 1]: +1 when every non-zero difference is positive.
    """
    d = np.asarray(diff, dtype=np.float64)
    nz = d[d != 0]
    out = {"n": int(len(d)), "n_nonzero": int(len(nz)), "median_diff": float(np.median(d)) if len(d) else float("nan"),
           "mean_diff": float(np.mean(d)) if len(d) else float("nan")}
    if len(nz) == 0:
        return {**out, "W_plus": 0.0, "W_minus": 0.0, "effect": 0.0, "p": 1.0}
    ranks = stats.rankdata(np.abs(nz))
    w_plus, w_minus = float(ranks[nz > 0].sum()), float(ranks[nz < 0].sum())
    p = float(stats.wilcoxon(nz, zero_method="wilcox").pvalue)
    return {**out, "W_plus": w_plus, "W_minus": w_minus, "effect": (w_plus - w_minus) / (w_plus + w_minus), "p": p}


def better(diff_stat: dict[str, float], sense: str) -> bool:
    """Does the first network of the pair win (lower for 'min', higher for 'max'), significantly (p < 0.05)?"""
    sign = -1 if sense == "min" else 1
    return diff_stat["p"] < 0.05 and sign * diff_stat["effect"] > 0


def network_scores(table: Table, n_nets: int) -> np.ndarray:
    """Mean (f0, f1) of each network over all its test episodes: (n_nets, 2)."""
    count = np.bincount(table["network"], minlength=n_nets)
    return np.stack([np.bincount(table["network"], table[f], minlength=n_nets) / np.maximum(count, 1)
                     for f in ("f0", "f1")], axis=1)


def compare(table: Table, nets: list[Network], domain: Domain) -> dict:
    """Paired tests per architecture pair and objective, per training seed and pooled over seeds."""
    by = {(n.arch, n.seed): i for i, n in enumerate(nets)}
    result = {}
    for a, b in PAIRS:
        seeds = sorted({s for (arch, s) in by if arch == a} & {s for (arch, s) in by if arch == b})
        if not seeds:
            continue
        entry = {}
        for j, ob in enumerate(domain.objectives):
            f = f"f{j}"
            per_seed = {s: wilcoxon(paired(table, by[(a, s)], by[(b, s)], f)) for s in seeds}
            pooled = wilcoxon(np.concatenate([paired(table, by[(a, s)], by[(b, s)], f) for s in seeds]))
            wins = sum(better(st, ob["sense"]) for st in per_seed.values())
            entry[ob["name"]] = {"pooled": pooled, "per_seed": per_seed, "seeds": seeds,
                                 "first_wins_on": wins, "first_wins_most": wins > len(seeds) / 2}
        result[f"{a}-{b}"] = entry
    return result


def arch_summary(table: Table, nets: list[Network], domain: Domain) -> dict:
    """Each architecture's mean and spread (across training seeds) of its networks' generalization scores."""
    scores = network_scores(table, len(nets))
    out = {}
    for arch in sorted({n.arch for n in nets}):
        rows = [i for i, n in enumerate(nets) if n.arch == arch]
        out[arch] = {ob["name"]: {"mean": float(scores[rows, j].mean()), "std": float(scores[rows, j].std(ddof=0)),
                                  "per_seed": {nets[i].seed: float(scores[i, j]) for i in rows}}
                     for j, ob in enumerate(domain.objectives)}
    return out


def save_table(path: Path, table: Table, nets: list[Network]) -> None:
    """The per-episode table plus the list of networks it refers to."""
    np.savez_compressed(path, **table, network_run=np.array([n.run for n in nets]),
                        network_arch=np.array([n.arch for n in nets]), network_seed=np.array([n.seed for n in nets]))


def dump_json(path: Path, obj) -> None:
    """JSON with numpy scalars and int keys made plain."""
    def fix(o):
        if isinstance(o, dict):
            return {str(k): fix(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [fix(v) for v in o]
        if isinstance(o, np.generic):
            return o.item()
        return o
    path.write_text(json.dumps(fix(obj), indent=2))
