"""Evaluators: where rollouts run (this process, worker processes), behind one interface.

Training and the generalization study both call ``evaluator.evaluate(players, tasks)``
(``players``: an :class:`~cskill.evaluation.engine.PlayerSpec`, evolution's ``Genomes`` or a trained
agent's spec). Work is cut into jobs of contiguous individuals (one slice per worker, so
each pays the per-step overheads once) and, when there are many tasks, contiguous
task slices (bounding the slots of one vector env); the job count is a multiple of
the workers. Every job is the same function, :func:`play`.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Protocol

import numpy as np
import torch

from cskill.domain import Domain, TaskSet
from cskill.evaluation.engine import PlayerSpec, Table, concat_tables, rollout, sort_table
from envs import procs


class EvaluatorError(RuntimeError):
    """The evaluation engine itself failed (e.g. the cluster is gone); the message says what to do."""


MAX_SLOTS = 4096  # sub-envs of one vector env (memory bound)
RECYCLE_AFTER = 500  # evaluations between replacements of the workers (EvaluatorConfig.recycle_after's default)
Progress = Callable[[int], None] | None


class Evaluator(Protocol):
    """What training and the study need from an evaluation engine (local, processes, or distributed)."""

    def evaluate(self, players: PlayerSpec, tasks: TaskSet, progress: Progress = None) -> Table: ...

    def close(self, force: bool = False) -> None: ...


def plan(n_genomes: int, n_tasks: int, workers: int, max_slots: int = MAX_SLOTS) -> list[tuple[slice, slice]]:
    """Jobs (individuals, tasks) covering everything: one individual slice per worker, tasks cut to fit."""
    pops = [c for c in np.array_split(np.arange(n_genomes), min(workers, n_genomes)) if len(c)]
    k = min(n_tasks, -(-max(len(c) for c in pops) * n_tasks // max_slots))
    while (len(pops) * k) % workers and k < n_tasks:
        k += 1
    bounds = np.linspace(0, n_tasks, k + 1).astype(int)
    return [
        (slice(int(c[0]), int(c[-1]) + 1), slice(int(a), int(b)))
        for c in pops
        for a, b in zip(bounds, bounds[1:])
        if b > a
    ]


def play(domain: Domain, players: PlayerSpec, tasks: TaskSet, job: tuple[slice, slice], compiled: bool = True) -> Table:
    """One job: a slice of the individuals on a slice of the tasks, indices made global (``compiled``: the engine's
    compiled rollout loop where the domain offers it, as ``EvaluatorConfig.compiled_loop``)."""
    pop, sub = job
    part = rollout(domain, players.part(pop), tasks.select(sub.start, sub.stop), compiled=compiled)
    part["individual"] = part["individual"] + pop.start
    part["task"] = part["task"] + sub.start
    return part


def gather(parts: list[Table]) -> Table:
    return sort_table(concat_tables(parts), "individual")


class LocalEvaluator:
    """Evaluates in this process (one torch thread while it plays, as the workers)."""

    def __init__(self, domain: Domain, compiled: bool = True):
        self.domain, self.compiled = domain, compiled

    def evaluate(self, players: PlayerSpec, tasks: TaskSet, progress: Progress = None) -> Table:
        parts = []
        threads = torch.get_num_threads()
        torch.set_num_threads(1)  # for this evaluation only: the caller's process keeps its own setting
        try:
            for job in plan(len(players), tasks.n_tasks, 1):
                parts.append(play(self.domain, players, tasks, job, self.compiled))
                if progress:
                    progress((job[0].stop - job[0].start) * (job[1].stop - job[1].start))
        finally:
            torch.set_num_threads(threads)
        return gather(parts)

    def close(self, force: bool = False) -> None:
        pass


class Recycling:
    """Counts an evaluator's evaluations and says when its workers are due to be replaced by new ones."""

    def __init__(self, recycle_after: int):
        if recycle_after < 0:
            raise ValueError(f"recycle_after={recycle_after}: must be >= 0 (0 = never replace the workers)")
        self.recycle_after, self.evaluations, self.restarts = recycle_after, 0, 0

    def due(self) -> bool:
        """Count one evaluation; True when the workers must be replaced before it."""
        due = bool(self.recycle_after) and self.evaluations >= self.recycle_after
        self.evaluations = 1 if due else self.evaluations + 1
        self.restarts += due
        return due


def _init_worker() -> None:
    torch.set_num_threads(1)


class ProcessEvaluator:
    """Jobs on worker processes (spawned, one torch thread each), restarted every ``recycle_after`` evaluations.

    Why restart: an env's simulator may leak memory at every reset, which no code of ours can free (one
    domain's physics bindings do, about 1.6 KB per reset: README, ``evaluator.recycle_after``), and a
    2500-generation run resets hundreds of thousands of episodes. The workers keep no state between jobs
    (each job builds its envs and networks afresh), so a restart between evaluations changes no result
    (tested); it costs one spawn (a few seconds) per ``recycle_after`` evaluations. ``recycle_after=0``: never.
    """

    def __init__(self, domain: Domain, workers: int, recycle_after: int = RECYCLE_AFTER, compiled: bool = True):
        self.domain, self.workers, self.recycling = domain, workers, Recycling(recycle_after)
        self.compiled = compiled
        self.pool = self._start()

    def _start(self) -> ProcessPoolExecutor:
        return procs.pool(self.workers, mp_context=mp.get_context("spawn"), initializer=_init_worker)  # die with us

    def evaluate(self, players: PlayerSpec, tasks: TaskSet, progress: Progress = None) -> Table:
        if self.recycling.due():
            self.pool.shutdown(wait=True)
            self.pool = self._start()
        jobs = plan(len(players), tasks.n_tasks, self.workers)
        futures = [self.pool.submit(play, self.domain, players, tasks, job, self.compiled) for job in jobs]
        parts = []
        for job, fut in zip(jobs, futures):
            parts.append(fut.result())
            if progress:
                progress((job[0].stop - job[0].start) * (job[1].stop - job[1].start))
        return gather(parts)

    def worker_pids(self) -> list[int]:
        """The worker processes' ids (started on demand: empty before the first evaluation)."""
        return sorted(self.pool._processes)

    def close(self, force: bool = False) -> None:
        """Shut the workers down; ``force`` (on an interrupt) stops them mid-rollout."""
        if force:
            for proc in list(self.pool._processes.values()):
                proc.terminate()
        self.pool.shutdown(wait=not force, cancel_futures=True)
