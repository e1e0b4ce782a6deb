"""Writing results so that nothing is ever half written, and nothing that is not the
project's is ever replaced or deleted.

**Atomic writes.** Write a temporary file (or folder) beside the target, then rename it
into place: the one implementation used by the runner, the report, the sweeps and the
animations, and the rule for output names (:func:`check_name`). Temporaries are hidden and
carry the project's token and the writing process's id
(``.<name>.manipulator-diagrams-tmp-<pid>-XXXX``, and ``...-old-<pid>-...`` for a folder
being replaced), so :func:`remove_stale` deletes those an interrupted or killed process
left behind without touching the ones of a process still running, nor a user's file.

**What is ours.** Every output folder of ``run``, ``reproduce`` and ``falsify`` holds
:data:`MANIFEST` (``manipulator-diagrams.json``): the names the project wrote there (result
folders, ``index.html``, ``summary.json``, the report's figures, ``falsify.*``), each with
its type, kind and the time it was written. A name is replaced or deleted only when the
manifest records it (:func:`owning`, :func:`remove_owned`); anything else under one of
the project's names is *foreign* and refused (:func:`refuse_foreign`, a
:class:`ScenarioError` naming the path, before anything runs) unless ``force``. A symbolic
link is always foreign and never followed: with ``force`` the link itself is replaced, its
target is left alone. A folder written before manifests existed is recognised by its
content alone (a result folder holding only what a run writes, with its own name in its
``metrics.json``; the report's two files; the figures that report lists).

:func:`check_output_dir` and :func:`check_output_file` refuse an output path that is a
file (or a folder), or that this process cannot write (a read-only folder or file system),
before anything runs.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import stat
import tempfile
import threading
import time
from pathlib import Path
from typing import Dict, Iterable

import numpy as np

from diagrams.errors import ScenarioError, excerpt

try:  # POSIX; without it (Windows) the manifest is updated without a lock
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None

#: The longest output name (a result folder's), in bytes of UTF-8.
MAX_NAME_BYTES = 100
#: The token in every temporary's name: a user's file cannot be taken for one by accident.
TOKEN = "manipulator-diagrams"
#: A temporary of :func:`write_text`, :func:`temporary_dir` or :func:`publish_dir`.
_TEMPORARY = re.compile(r"\..+\." + re.escape(TOKEN) + r"-(?:tmp|old)-(\d+)-.*", re.DOTALL)
#: The list of what the project wrote in an output folder.
MANIFEST = "manipulator-diagrams.json"
_MANIFEST_TAG = "manipulator-diagrams output folder"
_MANIFEST_NOTE = ("the names manipulator-diagrams wrote in this folder: it replaces or "
                  "deletes only these")
#: The files a result folder holds (besides figures, ``*.png``).
RESULT_FILES = ("metrics.json", "timeseries.npz", "animation.html")
_REPORT_TITLE = b"<title>manipulator-diagrams: reproduction report</title>"
_FALSIFY_HEADER = "key,claim,perturbation,edits,verdict_shipped,verdict_perturbed,flipped,status"
_FIGURE = re.compile(r"[A-Za-z0-9_-]+\.[^/\\]+\.png")


def check_name(name, field: str = "name") -> str:
    """``name`` if it can name a result folder, else a :class:`ScenarioError` of ``field``.

    A name is letters, digits, ``_`` and ``-`` only (no dot, no path separator, so never
    hidden, ``..``, ``summary.json``, ``index.html`` or :data:`MANIFEST`), at most
    :data:`MAX_NAME_BYTES` bytes: the same rule for shipped scenarios, a user's files and
    file names in ``reproduce``.
    """
    plain = name.replace("_", "").replace("-", "") if isinstance(name, str) else ""
    if not plain.isalnum():
        raise ScenarioError(field, f"expected letters, digits, '_' or '-', got {excerpt(name)}")
    if len(name.encode("utf-8")) > MAX_NAME_BYTES:
        raise ScenarioError(field, f"expected at most {MAX_NAME_BYTES} characters, got "
                                   f"{len(name)}: {excerpt(name)}")
    return name


def _temporary_prefix(name: str, kind: str = "tmp") -> str:
    short = name.encode("utf-8")[:MAX_NAME_BYTES].decode("utf-8", "ignore") or "_"
    return f".{short}.{TOKEN}-{kind}-{os.getpid()}-"


def is_temporary(name: str) -> bool:
    """``name`` is a temporary's name (of any process)."""
    return _TEMPORARY.fullmatch(name) is not None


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


def _remove(path: Path) -> None:
    """Delete ``path`` without following a symbolic link: a link or a file is unlinked,
    a real folder removed with its content (links inside it unlinked, not followed)."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    if stat.S_ISDIR(st.st_mode):
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            os.unlink(path)
        except FileNotFoundError:
            pass


def _set_aside(path: Path) -> None:
    """Delete ``path`` by renaming it to a temporary first (so a kill in the middle leaves
    a temporary that :func:`remove_stale` removes, not half a folder under its name)."""
    trash = path.with_name(f"{_temporary_prefix(path.name, 'old')}{time.monotonic_ns()}")
    os.replace(path, trash)
    _remove(trash)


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
        _remove(entry)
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


def from_jsonable(value):
    """The inverse of :func:`jsonable` for numbers read back: ``null`` → NaN,
    ``"inf"``/``"-inf"`` → ±inf (in lists and mappings too)."""
    if isinstance(value, dict):
        return {k: from_jsonable(v) for k, v in value.items()}
    if isinstance(value, list):
        return [from_jsonable(v) for v in value]
    if value is None:
        return math.nan
    if value == "inf":
        return math.inf
    if value == "-inf":
        return -math.inf
    return value


def _write_atomic(path, write) -> Path:
    """Call ``write(binary_file)`` on a temporary file beside ``path``, then rename it to
    ``path`` (readable by everyone); nothing is left behind if ``write`` fails. A symbolic
    link at ``path`` is replaced by the file, its target left alone."""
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
    """A new hidden folder ``parent/.<name>.manipulator-diagrams-tmp-<pid>-XXXX`` to fill
    before :func:`publish_dir` (``name`` must pass :func:`check_name`)."""
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=_temporary_prefix(check_name(name)), dir=parent))


def publish_dir(tmp: Path, final: Path) -> None:
    """Move the finished folder ``tmp`` to ``final`` (a sibling named by a valid
    :func:`check_name`), replacing what is there: an older folder is deleted, a symbolic
    link (or a file) is replaced itself, never followed (whoever calls this has checked
    that ``final`` is the project's, or was told to replace it: :func:`owning`)."""
    tmp, final = Path(tmp), Path(final)
    check_name(final.name)
    if final.parent.resolve() != tmp.parent.resolve():
        raise ValueError(f"publish_dir: {final} is not beside {tmp}")
    os.chmod(tmp, 0o755)  # mkdtemp makes it owner-only; results are for everyone to read
    for item in tmp.iterdir():
        os.chmod(item, 0o644)
    if os.path.lexists(final):
        trash = final.with_name(f"{_temporary_prefix(final.name, 'old')}{time.monotonic_ns()}")
        os.replace(final, trash)  # renames a link itself, not its target
        os.replace(tmp, final)
        _remove(trash)  # a link or a file unlinked, a folder removed
    else:
        os.replace(tmp, final)


# ----------------------------------------------------------------------------- output paths


def _shown(path) -> str:
    return repr(str(path))  # whole: a message names the path


def _not_writable(folder: Path) -> str:
    """Why this process cannot create (and delete) a file in the existing ``folder``
    (``""``: it can)."""
    if not os.access(folder, os.W_OK | os.X_OK):
        return "permission denied"
    try:
        fd, probe = tempfile.mkstemp(prefix=_temporary_prefix("write-check"), dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    return ""


def check_output_dir(path, field: str = "--out") -> Path:
    """``path`` if results can be written in it, else a :class:`ScenarioError` of ``field``
    naming it: a file (or a dangling link) is not a folder, and the folder (or, when it does
    not exist yet, the nearest folder above it, where it will be made) must be writable by
    this process (a read-only folder or file system is refused; the check creates and
    deletes one temporary file). Call it before anything runs."""
    path = Path(path)
    shown = _shown(path)
    try:
        if os.path.lexists(path):
            if not path.is_dir():
                what = "a dangling symbolic link" if not path.exists() else "a file"
                raise ScenarioError(field, f"{shown} is {what}, not a folder")
            why = _not_writable(path)
            if why:
                raise ScenarioError(field, f"cannot write in {shown}: {why}")
            return path
        above = Path(os.path.abspath(path)).parent
        while not os.path.lexists(above) and above != above.parent:
            above = above.parent
        if not above.is_dir():
            what = "a dangling symbolic link" if not above.exists() else "a file"
            raise ScenarioError(field, f"{shown}: {_shown(above)} is {what}, not a folder")
        why = _not_writable(above)
        if why:
            raise ScenarioError(field, f"cannot make {shown}: cannot write in "
                                       f"{_shown(above)}: {why}")
    except OSError as exc:  # e.g. a name too long, a folder that cannot be listed
        raise ScenarioError(field, f"{shown}: {exc.strerror or type(exc).__name__}") from None
    return path


def check_output_file(path, field: str = "--out") -> Path:
    """``path`` if a file can be written there (atomically, in its folder), else a
    :class:`ScenarioError` of ``field`` naming it: a folder is not a file, and its folder
    must pass :func:`check_output_dir`."""
    path = Path(path)
    if path.is_dir():
        raise ScenarioError(field, f"{_shown(path)} is a folder, not a file")
    parent = path.parent if str(path.parent) else Path(".")
    try:
        check_output_dir(parent, field)
    except ScenarioError as exc:
        raise ScenarioError(field, f"{_shown(path)}: {exc.detail}") from None
    return path


# ----------------------------------------------------------------------------- what is ours

_lock = threading.RLock()
_held: Dict[str, int] = {}  # folder -> open descriptor holding its flock


@contextlib.contextmanager
def _locked(folder: Path):
    """Hold ``folder``'s lock (an ``flock`` of the folder itself, shared by every process
    writing there; re-entrant in this process)."""
    key = os.path.realpath(folder)
    with _lock:
        if key in _held or fcntl is None:
            yield
            return
        try:
            fd = os.open(key, os.O_RDONLY)
        except OSError:  # a folder this process may write but not read: no lock to take
            yield
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            _held[key] = fd
            try:
                yield
            finally:
                del _held[key]
        finally:
            os.close(fd)  # releases the lock


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def _read_manifest(folder: Path, force: bool):
    """``(entries, exists)`` of ``folder``'s manifest; a file under its name that is not
    one is a :class:`ScenarioError` (unless ``force``: then no entries)."""
    path = folder / MANIFEST
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return {}, False
    except OSError as exc:
        raise ScenarioError(str(path), f"cannot be read: {exc.strerror}") from None
    if stat.S_ISDIR(st.st_mode):  # not replaced even with force: a folder is not a list
        raise ScenarioError(str(path), "is a folder, where manipulator-diagrams keeps the "
                                       "list of what it wrote in this folder; rename it, or "
                                       "choose another --out")
    entries = None
    if stat.S_ISREG(st.st_mode):
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            data = None
        if isinstance(data, dict) and data.get("manifest") == _MANIFEST_TAG \
                and isinstance(data.get("entries"), dict) \
                and all(isinstance(e, dict) for e in data["entries"].values()):
            entries = data["entries"]
    if entries is None:
        if force:
            return {}, True
        raise ScenarioError(str(path), "is not the list of what manipulator-diagrams wrote "
                                       "in this folder; remove or rename it, choose another "
                                       "--out, or pass --force")
    return entries, True


def _json_of(path: Path):
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _regular(path: Path) -> bool:
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def _legacy_result(path: Path) -> bool:
    """A result folder of a version before manifests: a real folder holding only what a
    run writes, whose ``metrics.json`` names the folder."""
    try:
        with os.scandir(path) as items:
            for item in items:
                if not item.is_file(follow_symlinks=False):
                    return False
                if item.name not in RESULT_FILES and not item.name.endswith(".png"):
                    return False
    except OSError:
        return False
    record = _json_of(path / "metrics.json")
    return isinstance(record, dict) and record.get("scenario") == path.name


def _legacy_entries(folder: Path) -> Dict[str, dict]:
    """What the project wrote in ``folder`` before manifests existed, by content."""
    out: Dict[str, dict] = {}
    if not folder.is_dir():
        return out

    def add(name, kind, type_="file"):
        out[name] = {"type": type_, "kind": kind, "written": None, "legacy": True}

    summary = _json_of(folder / "summary.json")
    if isinstance(summary, dict) and "scenarios" in summary and "claims" in summary:
        add("summary.json", "report")
        for name in summary.get("figures") or ():
            if isinstance(name, str) and _FIGURE.fullmatch(name) and _regular(folder / name):
                add(name, "figure")
    if _regular(folder / "index.html"):
        try:
            with open(folder / "index.html", "rb") as f:
                head = f.read(4096)
        except OSError:
            head = b""
        if _REPORT_TITLE in head:
            add("index.html", "report")
    falsify = _json_of(folder / "falsify.json")
    if isinstance(falsify, dict) and set(falsify) == {"rows", "claims"}:
        add("falsify.json", "falsify")
    if _regular(folder / "falsify.csv"):
        try:
            with open(folder / "falsify.csv", encoding="utf-8") as f:
                if f.readline().rstrip("\r\n") == _FALSIFY_HEADER:
                    add("falsify.csv", "falsify")
        except (OSError, ValueError):
            pass
    try:
        with os.scandir(folder) as items:
            for item in items:
                if not item.name.startswith(".") and item.is_dir(follow_symlinks=False) \
                        and _legacy_result(Path(item.path)):
                    add(item.name, "result", "folder")
    except OSError:
        pass
    return out


def owned(folder, force: bool = False) -> Dict[str, dict]:
    """``{name: entry}`` of what the project wrote in ``folder``: its manifest, or, in a
    folder without one, what is recognised as the project's by its content (see the module
    docstring). ``entry``: ``type`` (``folder`` or ``file``), ``kind`` (``result``,
    ``report``, ``figure``, ``falsify``), ``written`` (UTC, ISO 8601, or ``None``)."""
    folder = Path(folder)
    entries, exists = _read_manifest(folder, force)
    return dict(entries) if exists else _legacy_entries(folder)


def _foreign(folder: Path, name: str, entries: Dict[str, dict]) -> str:
    """Why ``folder/name`` is not the project's to replace (``""``: it is, or is absent)."""
    path = folder / name
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return ""
    except OSError as exc:
        return f"cannot be inspected ({exc.strerror})"
    if stat.S_ISLNK(st.st_mode):
        return "a symbolic link (never followed)"
    actual = "folder" if stat.S_ISDIR(st.st_mode) else "file"
    entry = entries.get(name)
    if entry is None:
        return f"a {actual} that manipulator-diagrams did not write (not in {MANIFEST})"
    if entry.get("type") != actual:
        return f"a {actual} where manipulator-diagrams wrote a {entry.get('type')}"
    return ""


def _refusal(folder: Path, name: str, reason: str) -> ScenarioError:
    return ScenarioError(str(folder / name), f"{reason}; remove or rename it, choose another "
                                             "--out, or pass --force to replace it")


def refuse_foreign(folder, names: Iterable[str], force: bool = False) -> None:
    """A :class:`ScenarioError` naming the first of ``names`` that ``folder`` holds and the
    project did not write (see the module docstring), unless ``force``. Writes nothing:
    call it before anything runs."""
    folder = Path(folder)
    if not folder.is_dir():
        return
    entries = owned(folder, force)
    if force:
        return
    for name in names:
        reason = _foreign(folder, name, entries)
        if reason:
            raise _refusal(folder, name, reason)


def _write_manifest(folder: Path, entries: Dict[str, dict], keep: str = "") -> None:
    present = {n: e for n, e in sorted(entries.items())
               if n == keep or os.path.lexists(folder / n)}
    write_json(folder / MANIFEST, {"manifest": _MANIFEST_TAG, "format": 1,
                                   "note": _MANIFEST_NOTE, "entries": present})


@contextlib.contextmanager
def owning(folder, name: str, kind: str, type_: str = "file", force: bool = False,
           stamp: bool = True):
    """Write ``folder/name`` as the project's, inside the block: under ``folder``'s lock,
    refuse it if foreign (:class:`ScenarioError`, unless ``force``), record it in the
    manifest (``stamp``: with the time now) and yield its path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with _locked(folder):
        entries, exists = _read_manifest(folder, force)
        if not exists:
            entries = _legacy_entries(folder)
        reason = _foreign(folder, name, entries)
        if reason and not force:
            raise _refusal(folder, name, reason)
        path = folder / name
        if type_ == "file" and os.path.isdir(path) and not os.path.islink(path):
            _set_aside(path)  # forced: a folder where a file goes (a file over one fails)
        old = entries.get(name)
        entry = {k: v for k, v in (old or {}).items() if k != "legacy"}
        entry.update(type=type_, kind=kind)
        if stamp or "written" not in entry or entry["written"] is None:
            entry["written"] = _now()
        if entry != old or not exists:
            entries[name] = entry
            _write_manifest(folder, entries, keep=name)
        yield folder / name


def publish_owned(tmp: Path, final: Path, kind: str = "result", force: bool = False) -> None:
    """:func:`publish_dir` of a folder the project owns (:func:`owning`)."""
    final = Path(final)
    with owning(final.parent, final.name, kind, "folder", force):
        publish_dir(tmp, final)


def write_owned(path, write, kind: str, force: bool = False, stamp: bool = False) -> Path:
    """``write(path)`` (an atomic writer of this module) for a file the project owns
    (:func:`owning`); returns ``path``."""
    path = Path(path)
    with owning(path.parent, path.name, kind, "file", force, stamp):
        write(path)
    return path


def remove_owned(folder, name: str) -> bool:
    """Delete ``folder/name`` if the manifest records it as the project's and it still is
    (never following a link), and forget it; returns whether it was deleted. A name that
    is no longer the project's (replaced by a link, say) is forgotten and left alone."""
    folder = Path(folder)
    if not folder.is_dir():
        return False
    with _locked(folder):
        entries, exists = _read_manifest(folder, False)
        if not exists:
            entries = _legacy_entries(folder)
        if name not in entries:
            return False
        deleted = False
        if not _foreign(folder, name, entries):
            _remove(folder / name)
            deleted = True
        del entries[name]
        _write_manifest(folder, entries)
        return deleted
