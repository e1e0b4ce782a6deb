"""Process pools whose workers die with the process that started them.

A ``ProcessPoolExecutor`` worker outlives its parent when the parent is killed
(``SIGKILL``, an out-of-memory kill): it goes on with its task, then waits for more, and
the resource tracker it shares stays with it, for minutes. :func:`worker_pool` makes the
pools of ``reproduce``, ``sweep`` and the claims' probes: spawned processes (Drake objects
are not fork-safe) whose initializer first calls :func:`die_with_parent`, so a worker exits
within :data:`POLL_S` seconds of its parent's death (at once on Linux), and the resource
tracker, left without users, exits too.

The command line's console settings (:class:`Console`: Drake's log level, one line per
warning, each warning once per command) are carried into every worker of these pools
(:func:`configure_console`), so what a worker prints on the terminal it shares with the
command reads as the command's own output.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import dataclasses as dc
import hashlib
import logging
import multiprocessing
import os
import re
import signal
import sys
import tempfile
import threading
import time
import warnings
from typing import List, Optional

from diagrams.robots import ScenarioWarning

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


# ----------------------------------------------------------------------------- console

@dc.dataclass(frozen=True)
class Console:
    """How a command talks on stderr, in its own process and in its workers.

    ``verbose``: Drake's INFO lines (e.g. Meshcat's ``listening for connections``) are
    shown (Drake's default); otherwise Drake logs warnings and errors only. ``seen``: a
    folder private to the command in which each warning printed leaves a record (a file
    named by the warning's key, made with ``O_CREAT | O_EXCL``, which succeeds in exactly
    one process), so a warning repeated by several scenarios, or by the same scenario in
    several worker processes, is printed once; empty: once per process."""

    verbose: bool = False
    seen: str = ""


_console: Optional[Console] = None
_printed: set = set()


def configure_console(console: Console) -> None:
    """Make this process talk as ``console`` says: Drake's ``drake`` logger at INFO when
    ``console.verbose`` (Drake's default), else at WARNING; and every warning (Python's
    ``warnings``, after the filters in force: ``-W``, ``PYTHONWARNINGS``) printed on one
    line, ``warning: <message>`` (a :class:`~diagrams.robots.ScenarioWarning`:
    ``warning: <scenario>: <file or field>: <detail>``; any other adds its category and
    where it was raised), at most once per command for the same key
    (:class:`Console`). Called by the command line, and in each worker of
    :func:`worker_pool` with the settings of the process that made the pool. A library user
    who never calls it keeps Drake's and Python's defaults."""
    global _console
    _console = console
    logging.getLogger("drake").setLevel(logging.INFO if console.verbose else logging.WARNING)
    warnings.showwarning = _show_warning


def current_console() -> Optional[Console]:
    """The settings :func:`configure_console` installed in this process, if any."""
    return _console


def _first_time(key) -> bool:
    """Whether the warning ``key`` is printed for the first time in this command."""
    digest = hashlib.sha256(repr(key).encode("utf-8", "replace")).hexdigest()[:40]
    if digest in _printed:
        return False
    _printed.add(digest)
    if _console is None or not _console.seen:
        return True
    try:
        os.close(os.open(os.path.join(_console.seen, digest),
                         os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
    except FileExistsError:
        return False
    except OSError:  # no record can be kept (the folder is gone): print rather than lose it
        return True
    return True


#: Prefix of the folder of a command's warning records (:func:`warning_records`), followed
#: by the command's process id and ``-``.
RECORDS_PREFIX = "diagrams-warnings-"
_RECORD_NAME = re.compile(r"^[0-9a-f]{40}$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def remove_dead_records(folder: Optional[str] = None) -> List[str]:
    """Remove the warning-record folders of commands that died without cleaning up (killed
    with SIGKILL): ``<tmp>/diagrams-warnings-<pid>-*`` whose process is gone and that hold
    only empty 40-hex-digit record files (what :func:`_first_time` writes); anything else
    is left alone. Returns the folders removed."""
    base = folder or tempfile.gettempdir()
    removed = []
    try:
        entries = list(os.scandir(base))
    except OSError:
        return removed
    for entry in entries:
        match = re.match(rf"^{RECORDS_PREFIX}(\d+)-", entry.name)
        if not match or not entry.is_dir(follow_symlinks=False) or _alive(int(match[1])):
            continue
        try:
            records = list(os.scandir(entry.path))
            if not all(_RECORD_NAME.match(r.name) and r.is_file(follow_symlinks=False)
                       and r.stat(follow_symlinks=False).st_size == 0 for r in records):
                continue
            for r in records:
                os.unlink(r.path)
            os.rmdir(entry.path)
            removed.append(entry.path)
        except OSError:
            continue
    return removed


@contextlib.contextmanager
def warning_records():
    """The folder of one command's warning records (``seen`` of :class:`Console`), named
    by the command's process id and removed when it ends; the folders of commands that
    were killed are removed first (:func:`remove_dead_records`)."""
    remove_dead_records()
    with tempfile.TemporaryDirectory(prefix=f"{RECORDS_PREFIX}{os.getpid()}-") as seen:
        yield seen


def _is_terminal(stream) -> bool:
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    if isinstance(message, ScenarioWarning):
        text, key = str(message), ("scenario", message.key)
    else:
        where = f"{os.path.basename(str(filename))}:{lineno}"
        text = f"{message} ({category.__name__}, {where})"
        key = (category.__name__, str(message), str(filename), lineno)
    if not _first_time(key):
        return
    stream = sys.stderr if file is None else file
    if stream is None:
        return
    # a progress bar being redrawn on the same terminal: the warning takes its line
    clear = "\r\033[K" if _is_terminal(stream) and _is_terminal(sys.stdout) else ""
    try:
        stream.write(clear + "warning: " + " ".join(text.split()) + "\n")
        stream.flush()
    except (OSError, ValueError):  # a closed or broken stream: a warning is not worth dying
        pass


# ----------------------------------------------------------------------------- pools

def _start(parent: int, console: Optional[Console], initializer, initargs: tuple) -> None:
    die_with_parent(parent)
    if console is not None:
        configure_console(console)
    if initializer is not None:
        initializer(*initargs)


def worker_pool(max_workers: int, initializer=None, initargs: tuple = (),
                **kwargs) -> cf.ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` of ``max_workers`` spawned processes that die with this
    one (:func:`die_with_parent`), talk on stderr as this one does (the
    :func:`configure_console` settings of this process, when it has any), then run
    ``initializer(*initargs)`` (a module-level function, as for any pool); ``kwargs`` go to
    the executor (``max_tasks_per_child``)."""
    return cf.ProcessPoolExecutor(max_workers=max_workers,
                                  mp_context=multiprocessing.get_context("spawn"),
                                  initializer=_start,
                                  initargs=(os.getpid(), _console, initializer,
                                            tuple(initargs)),
                                  **kwargs)


__all__ = ["POLL_S", "Console", "configure_console", "current_console", "die_with_parent",
           "worker_pool"]
