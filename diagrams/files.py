"""Writing results so that nothing is ever half written: write a temporary file (or
folder) beside the target, then rename it into place.

The one implementation of the atomic write used by the runner, the report and the
animations.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np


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


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (readable by everyone); returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def write_json(path, data) -> Path:
    """Write ``data`` as indented JSON, atomically (see :func:`jsonable`)."""
    return write_text(path, json.dumps(jsonable(data), indent=2) + "\n")


def temporary_dir(parent, name: str) -> Path:
    """A new hidden folder ``parent/.<name>.XXXX`` to fill before :func:`publish_dir`."""
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{name}.", dir=parent))


def publish_dir(tmp: Path, final: Path) -> None:
    """Move the finished folder ``tmp`` to ``final``, replacing an older one."""
    os.chmod(tmp, 0o755)  # mkdtemp makes it owner-only; results are for everyone to read
    for item in tmp.iterdir():
        os.chmod(item, 0o644)
    if final.exists():
        trash = final.with_name(f".{final.name}.old-{os.getpid()}-{time.monotonic_ns()}")
        os.replace(final, trash)
        os.replace(tmp, final)
        shutil.rmtree(trash, ignore_errors=True)
    else:
        os.replace(tmp, final)
