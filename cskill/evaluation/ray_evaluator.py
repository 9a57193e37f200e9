"""Evaluation on a Ray cluster: actors that hold the domain and run the batched engine on a slice each.

Each generation ships the genomes and the task set once (``ray.put``) and sends
every actor one job of :func:`~cskill.evaluation.evaluators.plan` (one contiguous
slice of the population per actor: each slice pays the per-step overheads once, so
fewer, larger slices are faster than per-individual tasks). An actor is the same
:func:`~cskill.evaluation.evaluators.play` as a worker process, so the per-episode
table is byte-identical to the in-process one. If an actor dies, its job is re-run
on a new actor and the result is unchanged; if the cluster is gone, evaluation
raises :class:`EvaluatorError` and training stops after saving its last finished
generation. Like worker processes, the actors are replaced by new ones every
``recycle_after`` evaluations (a simulator's per-reset leak would pile up in them;
see :class:`~cskill.evaluation.evaluators.ProcessEvaluator`).
"""

from __future__ import annotations

from cskill.domain import Domain, TaskSet
from cskill.evaluation.engine import PlayerSpec, Table
from cskill.evaluation.evaluators import RECYCLE_AFTER, EvaluatorError, Progress, Recycling, gather, plan, play

_RETRIES = 3  # replacements of dead actors per job before giving up
_POLL_S = 1.0  # how often a waiting evaluation checks that the cluster is still there


def _reachable(address: str | None) -> None:
    """Fail fast on a host:port nobody answers at (Ray itself retries for minutes)."""
    import socket

    if not address or address in ("auto", "local"):
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        socket.create_connection((host, int(port)), timeout=3.0).close()
    except (OSError, ValueError) as err:
        raise EvaluatorError(
            f"could not reach the Ray cluster at {address!r} ({err}); start one with "
            "`ray start --head`, or leave evaluator.address unset for a local one"
        ) from None


class _Actor:
    """A Ray actor: one domain, one torch thread, the same job function as a worker process."""

    def __init__(self, domain: Domain, compiled: bool = True):
        import torch

        torch.set_num_threads(1)
        self.domain, self.compiled = domain, compiled

    def pid(self) -> int:
        import os

        return os.getpid()

    def play(self, players: PlayerSpec, tasks: TaskSet, job: tuple[slice, slice]) -> Table:
        return play(self.domain, players, tasks, job, self.compiled)


class RayEvaluator:
    """Jobs on Ray actors. ``address``: None starts a local cluster, ``"auto"`` or ``"ray://host:port"``
    joins one; ``num_actors``: default the CPUs the cluster reports; ``cpus_per_actor``: resources of each;
    ``recycle_after``: evaluations before the actors are replaced by new ones (0: never)."""

    def __init__(
        self,
        domain: Domain,
        address: str | None = None,
        num_actors: int | None = None,
        cpus_per_actor: float = 1.0,
        recycle_after: int = RECYCLE_AFTER,
        compiled: bool = True,
    ):
        self.recycling, self.compiled = Recycling(recycle_after), compiled
        import os
        import sys

        if address is None and "ray" not in sys.modules:  # a cluster of our own listens on loopback only
            os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        import ray

        self.ray, self.domain = ray, domain
        self._owns = not ray.is_initialized()
        if self._owns:
            _reachable(address)
            try:
                ray.init(
                    address=address or "local", include_dashboard=False, log_to_driver=False, logging_level="ERROR"
                )
            except (ConnectionError, RuntimeError, ValueError) as err:
                raise EvaluatorError(
                    f"could not reach the Ray cluster at {address!r} ({err}); start one with "
                    "`ray start --head`, or leave evaluator.address unset for a local one"
                ) from err
        n = num_actors or int(ray.cluster_resources().get("CPU", 1) // cpus_per_actor) or 1
        self._cls = ray.remote(num_cpus=cpus_per_actor, max_restarts=0)(_Actor)
        self.actors = [self._cls.remote(domain, compiled) for _ in range(n)]

    def evaluate(self, players: PlayerSpec, tasks: TaskSet, progress: Progress = None) -> Table:
        ray = self.ray
        if self.recycling.due():
            self._kill_actors()
            self.actors = [self._cls.remote(self.domain, self.compiled) for _ in range(len(self.actors))]
        jobs = plan(len(players), tasks.n_tasks, len(self.actors))
        try:
            g_ref, t_ref = ray.put(players), ray.put(tasks)
            pending = {}
            for i, job in enumerate(jobs):
                actor = self.actors[i % len(self.actors)]
                pending[actor.play.remote(g_ref, t_ref, job)] = (i, 0, actor)
            parts: dict[int, Table] = {}
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=_POLL_S)
                if not ready:
                    self._check_alive()
                    continue
                i, tries, actor = pending.pop(ready[0])
                try:
                    parts[i] = ray.get(ready[0])
                except ray.exceptions.RayActorError:  # the actor died: a new one replays its job
                    if tries >= _RETRIES:
                        raise
                    slot = i % len(self.actors)
                    if self.actors[slot] is actor:  # not yet replaced for another of its jobs
                        self.actors[slot] = self._cls.remote(self.domain, self.compiled)
                    new = self.actors[slot]
                    pending[new.play.remote(g_ref, t_ref, jobs[i])] = (i, tries + 1, new)
                    continue
                if progress:
                    pop, sub = jobs[i]
                    progress((pop.stop - pop.start) * (sub.stop - sub.start))
        except ray.exceptions.RayError as err:
            raise EvaluatorError(
                f"the Ray cluster failed during evaluation ({type(err).__name__}: "
                f"{str(err).splitlines()[0] if str(err) else ''})"
            ) from err
        return gather([parts[i] for i in range(len(jobs))])

    def _check_alive(self) -> None:
        """Raise :class:`EvaluatorError` when the cluster's GCS no longer answers (Ray itself would wait forever)."""
        import socket

        host, _, port = self.ray.get_runtime_context().gcs_address.rpartition(":")
        try:
            socket.create_connection((host, int(port)), timeout=3.0).close()
        except OSError as err:
            self._gone = True
            raise EvaluatorError(f"the Ray cluster at {host}:{port} is gone ({err.strerror or err})") from None

    def _kill_actors(self) -> None:
        for actor in self.actors:
            try:
                self.ray.kill(actor)
            except Exception:  # already dead, or the cluster is gone
                pass

    def close(self, force: bool = False) -> None:
        """Kill the actors; shut down the cluster this evaluator started (never one it joined)."""
        if getattr(self, "_gone", False):  # nothing left to talk to
            self.actors = []
            return
        self._kill_actors()
        self.actors = []
        if self._owns and self.ray.is_initialized():
            self.ray.shutdown()
