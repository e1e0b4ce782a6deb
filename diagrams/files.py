"""Writing results so that nothing is ever half written: write a temporary file (or
folder) beside the target, then rename it into place.

The one implementation of the atomic write used by the runner, the report and the
animations, and of the rule for output names (:func:`check_name`). Temporaries are hidden
and carry the writing process's id (``.<name>.tmp-<pid>-XXXX``, and ``.<name>.old-<pid>-...``
for a folder being replaced), so :func:`remove_stale` can delete those an interrupted or
killed process left behind without touching the ones of a process still running.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from diagrams.errors import ScenarioError, excerpt

#: The longest output name (a result folder's), in bytes of UTF-8.
MAX_NAME_BYTES = 100
#: A temporary of :func:`write_text`, :func:`temporary_dir` or :func:`publish_dir`.
_TEMPORARY = re.compile(r"\..+\.(?:tmp|old)-(\d+)-.*", re.DOTALL)


def check_name(name, field: str = "name") -> str:
    """``name`` if it can name a result folder, else a :class:`ScenarioError` of ``field``.

    A name is letters, digits, ``_`` and ``-`` only (no dot, no path separator, so never
    hidden, ``..``, ``summary.json`` or ``index.html``), at most :data:`MAX_NAME_BYTES`
    bytes: the same rule for shipped scenarios, a user's files and file names in
    ``reproduce``.
    """
    plain = name.replace("_", "").replace("-", "") if isinstance(name, str) else ""
    if not plain.isalnum():
        raise ScenarioError(field, f"expected letters, digits, '_' or '-', got {excerpt(name)}")
    if len(name.encode("utf-8")) > MAX_NAME_BYTES:
        raise ScenarioError(field, f"expected at most {MAX_NAME_BYTES} characters, got "
                                   f"{len(name)}: {excerpt(name)}")
    return name


def _temporary_prefix(name: str, kind: str = "tmp") -> str:
    return f".{name}.{kind}-{os.getpid()}-"


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):  # no such process (or no such id at all)
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stale(parent) -> list:
    """Delete the temporaries in ``parent`` whose writing process no longer runs (an
    interrupted or killed run's); returns their names. Nothing else is touched."""
    parent = Path(parent)
    removed = []
    if not parent.is_dir():
        return removed
    for entry in parent.iterdir():
        match = _TEMPORARY.fullmatch(entry.name)
        if match is None or _alive(int(match.group(1))):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        removed.append(entry.name)
    return removed


def jsonable(value):
    """``value`` with numpy scalars/arrays turned into JSON types (NaN → null, ±inf →
    ``"inf"``/``"-inf"``)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(value, np.integer):
        return int(value)
    return value


def _write_atomic(path, write) -> Path:
    """Call ``write(binary_file)`` on a temporary file beside ``path``, then rename it to
    ``path`` (readable by everyone); nothing is left behind if ``write`` fails."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=_temporary_prefix(path.name), dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def write_bytes(path, data: bytes, sync: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically; ``sync``: flush it to the disk (fsync) before
    the rename, so a crash leaves the old file or the new one, complete (a sweep's rows)."""
    def write(f):
        f.write(data)
        if sync:
            f.flush()
            os.fsync(f.fileno())
    return _write_atomic(path, write)


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (readable by everyone); returns ``path``."""
    return write_bytes(path, text.encode("utf-8"))


def write_figure(path, figure) -> Path:
    """Save a matplotlib ``figure`` as PNG to ``path`` atomically; returns ``path``."""
    return _write_atomic(path, lambda f: figure.savefig(f, format="png"))


def write_json(path, data) -> Path:
    """Write ``data`` as indented JSON, atomically (see :func:`jsonable`)."""
    return write_text(path, json.dumps(jsonable(data), indent=2) + "\n")


def temporary_dir(parent, name: str) -> Path:
    """A new hidden folder ``parent/.<name>.tmp-<pid>-XXXX`` to fill before
    :func:`publish_dir` (``name`` must pass :func:`check_name`)."""
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=_temporary_prefix(check_name(name)), dir=parent))


def publish_dir(tmp: Path, final: Path) -> None:
    """Move the finished folder ``tmp`` to ``final`` (a sibling named by a valid
    :func:`check_name`), replacing an older one."""
    tmp, final = Path(tmp), Path(final)
    check_name(final.name)
    if final.parent.resolve() != tmp.parent.resolve():
        raise ValueError(f"publish_dir: {final} is not beside {tmp}")
    os.chmod(tmp, 0o755)  # mkdtemp makes it owner-only; results are for everyone to read
    for item in tmp.iterdir():
        os.chmod(item, 0o644)
    if final.exists():
        trash = final.with_name(f"{_temporary_prefix(final.name, 'old')}{time.monotonic_ns()}")
        os.replace(final, trash)
        os.replace(tmp, final)
        shutil.rmtree(trash, ignore_errors=True)
    else:
        os.replace(tmp, final)
