"""A run's per-generation outputs written one generation behind, in order, on one thread.

A generation's table, its TensorBoard scalars and figure, and a checkpoint are written while the workers
evaluate the next generation, instead of keeping them idle: the training loop hands each write over with
:meth:`Writer.submit` and goes on. What is written, and in which order, is unchanged:

- one thread does every write, first in, first out, so a checkpoint on disk is never ahead of the tables
  before it, and the TensorBoard writer is only ever called from one thread at a time;
- a write that failed raises its error in the training loop at the next hand-over (or at :meth:`flush`),
  and nothing after it is written;
- :meth:`flush` waits for every write handed over; the loop calls it before it writes anything itself
  (a checkpoint on an interruption, the final files), so nothing is lost and nothing overtakes.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any


class Writer:
    """One background thread for a run's writes (``background=False``: each write done at once, in the
    caller's thread, as a reference)."""

    def __init__(self, background: bool = True):
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="cskill-writer") if background else None
        self._pending: deque[Future] = deque()
        self._failed = False  # set by the thread when a write raised: the writes queued after it are skipped

    def _guarded(self, fn: Callable[..., Any], *args: Any) -> None:
        if self._failed:
            return
        try:
            fn(*args)
        except BaseException:
            self._failed = True
            raise

    def submit(self, fn: Callable[..., Any], *args: Any) -> None:
        """Write ``fn(*args)`` after everything handed over before it; raise the error of an earlier write
        that failed."""
        self._raise_finished()
        if self._pool is None:
            fn(*args)
        else:
            self._pending.append(self._pool.submit(self._guarded, fn, *args))

    def _raise_finished(self) -> None:
        while self._pending and self._pending[0].done():
            self._pending.popleft().result()  # raises the write's own error

    def flush(self) -> None:
        """Wait until every write handed over is done; raise the first error among them."""
        while self._pending:
            self._pending.popleft().result()

    def close(self) -> None:
        """Flush, then end the thread (it ends even when a write failed; that error is raised)."""
        try:
            self.flush()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
