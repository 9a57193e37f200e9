"""Worker processes that end with their parent, however the parent ends (a SIGKILL included).

A pool's workers outlive a parent killed with SIGKILL: nothing tells them, and each holds
its memory (about half a gigabyte for an evaluation worker) until it is killed by hand.
:func:`pool` starts every worker with Linux's ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, so the
kernel kills it the moment its parent dies; where that call is missing, a daemon thread
in the worker checks its parent once a second and exits when it has gone.
"""

from __future__ import annotations

import ctypes
import os
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """Called in a worker: be killed when the process ``parent`` dies (and exit now if it already has)."""
    armed = False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):  # not Linux
        pass
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)
    if not armed:

        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(1.0)
            os._exit(1)

        threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def _start(parent: int, initializer: Callable[[], None] | None) -> None:
    die_with_parent(parent)
    if initializer is not None:
        initializer()


def pool(workers: int, mp_context=None, initializer: Callable[[], None] | None = None) -> ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` whose workers end with this process. Create it (and submit to it) from the
    main thread: the kernel ties a worker to the thread that started it."""
    return ProcessPoolExecutor(workers, mp_context=mp_context, initializer=_start, initargs=(os.getpid(), initializer))
