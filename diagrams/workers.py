"""Process pools whose workers die with the process that started them.

A ``ProcessPoolExecutor`` worker outlives its parent when the parent is killed
(``SIGKILL``, an out-of-memory kill): it goes on with its task, then waits for more, and
the resource tracker it shares stays with it, for minutes. :func:`worker_pool` makes the
pools of ``reproduce``, ``sweep`` and the claims' probes: spawned processes (Drake objects
are not fork-safe) whose initializer first calls :func:`die_with_parent`, so a worker exits
within :data:`POLL_S` seconds of its parent's death (at once on Linux), and the resource
tracker, left without users, exits too.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time

#: Seconds between two checks of a worker that its parent still runs.
POLL_S = 0.5
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def die_with_parent(parent: int) -> None:
    """In a worker process: exit as soon as ``parent`` (the id of the process that started
    it) has ended. On Linux the kernel kills the worker with its parent
    (``prctl(PR_SET_PDEATHSIG, SIGKILL)``); everywhere, a daemon thread checks every
    :data:`POLL_S` s that the worker's parent is still ``parent`` (a worker whose parent
    died is adopted by another process) and ends the worker (``os._exit``) otherwise."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # no libc prctl: the thread below does it
            pass
    if os.getppid() != parent:  # the parent ended before this worker got here
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(POLL_S)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def _start(parent: int, initializer, initargs: tuple) -> None:
    die_with_parent(parent)
    if initializer is not None:
        initializer(*initargs)


def worker_pool(max_workers: int, initializer=None, initargs: tuple = (),
                **kwargs) -> cf.ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` of ``max_workers`` spawned processes that die with this
    one (:func:`die_with_parent`), then run ``initializer(*initargs)`` (a module-level
    function, as for any pool); ``kwargs`` go to the executor (``max_tasks_per_child``)."""
    return cf.ProcessPoolExecutor(max_workers=max_workers,
                                  mp_context=multiprocessing.get_context("spawn"),
                                  initializer=_start,
                                  initargs=(os.getpid(), initializer, tuple(initargs)),
                                  **kwargs)


__all__ = ["POLL_S", "die_with_parent", "worker_pool"]
