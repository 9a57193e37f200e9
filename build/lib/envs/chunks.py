"""Reference controllers on many episodes: chunks of them over worker processes, results joined in order."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from envs.procs import pool


def in_chunks(
    play: Callable[..., dict[str, np.ndarray]],
    columns: Mapping[str, np.ndarray],
    seeds: np.ndarray,
    extra: tuple,
    chunk: int,
    workers: int | None,
    keys: Sequence[str],
) -> dict[str, np.ndarray]:
    """``play(columns chunk, seeds chunk, *extra)`` on chunks of ``chunk`` episodes over ``workers`` processes
    (default one per core; one: in this process); the per-episode ``keys`` of all chunks, joined in order.

    ``columns``: per-episode arrays (N,) (parameters, reset options), sliced like the seeds."""
    seeds = np.asarray(seeds, dtype=np.int64)
    parts = [
        ({k: np.asarray(v)[s : s + chunk] for k, v in columns.items()}, seeds[s : s + chunk], *extra)
        for s in range(0, len(seeds), chunk)
    ]
    workers = min(workers or os.cpu_count() or 1, len(parts))
    if workers <= 1:
        done = [play(*p) for p in parts]
    else:
        with pool(workers) as workers_pool:  # the workers end with this process, however it ends
            done = list(workers_pool.map(_Part(play), parts))
    return {k: np.concatenate([d[k] for d in done]) for k in keys}


class _Part:
    """A picklable ``play(*args)`` for a process pool."""

    def __init__(self, play):
        self.play = play

    def __call__(self, args) -> dict[str, np.ndarray]:
        return self.play(*args)
