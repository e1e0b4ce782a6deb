"""The repository stands alone: no tracked file points outside it.

Every tracked text file (``git ls-files``, notebooks included: their sources, outputs
and metadata, without embedded images) is scanned for

* absolute paths of the development machine (any absolute POSIX path, or a Windows
  drive path), except the few system paths in ``ALLOWED_ABSOLUTE``;
* home-directory paths (``~`` followed by a slash, the HOME variable);
* ``file:`` URLs;
* relative paths with ``..`` segments that leave the repository or point at nothing
  tracked in it;
* citations of Markdown documents (``*.md``) that are not tracked files.

Web URLs (``https://...``) are not paths and are ignored.  The example paths in the
scanner's own tests are assembled at run time so that this file passes its own check.

The Python files of ``bench/``, ``tests/``, ``diagrams/`` and ``systems/`` use public names
only: no module reads a private member (``_x``) of another module's object or imports one
(:func:`private_reads`; the allowed exceptions are in ``ALLOWED_PRIVATE``, each with its
reason).
"""

from __future__ import annotations

import ast
import json
import posixpath
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# The only absolute paths a tracked file may contain: system locations that exist on any
# Linux machine, plus two names that are not filesystem locations of a machine.  An
# entry ending in "/" allows everything below it; any other entry must match exactly.
ALLOWED_ABSOLUTE = (
    "/usr/bin/env",       # shebang lines (.ci/run)
    "/usr/bin/chromium",  # last-resort browser binary (tests/test_browser.py)
    "/dev/null",
    "/dev/stdout",
    "/dev/stderr",
    "/proc/",             # Linux process information
    "/drake/",            # Meshcat scene-tree paths, not files (tests/test_animation.py)
    "/nonexistent/",      # a path that must not exist (loader error tests)
)

# Documents that may always be cited (README.md is tracked; docs/architecture.md is the
# architecture document of the project).  Any other cited ``*.md`` must be tracked.
ALLOWED_DOCS = frozenset({"README.md", "docs/architecture.md"})

_URL = re.compile(r"\b[A-Za-z][A-Za-z0-9+.\-]*://[^\s\"'<>`)\]]*")
# a file URL with a location (the bare scheme, as in 'uri.startswith(...)', is fine)
_FILE_URL = re.compile(r"\bfile:[/\\]+[\w.~$%\-][^\s\"'<>`)\]]*", re.IGNORECASE)
# an absolute path with two components or more (or one and a trailing slash), not inside
# a word, a relative path, a URL or an XML closing tag ("</link>" has one component)
_ABSOLUTE = re.compile(r"(?<![\w.~:/\\%@-])/[A-Za-z_][\w.\-]*/[\w.\-/]*")
# the usual machine roots, also with one component
_MACHINE_ROOT = re.compile(
    r"(?<![\w.~:/\\%@<-])/(?:home|root|Users|tmp|work|mnt|scratch|media|srv)(?![\w.\-])")
_WINDOWS = re.compile(r"(?<![A-Za-z0-9])[A-Za-z]:(?:\\\\?|/)(?=[\w.$%~ -]+[\\/])")
_HOME = re.compile(r"(?<![\w/.\-])~[\w.\-]*[/\\]|\$\{?HOME\b|%USERPROFILE[%]", re.IGNORECASE)
_UP = re.compile(r"(?<![\w.])(?:\.\.[\\/]+)+[\w.\-\\/]*")
_MARKDOWN = re.compile(r"(?<![\w./\\-])(?:[\w.\-]+/)*\w[\w.\-]*\.md\b")


def _allowed_absolute(path: str) -> bool:
    return any(path == entry or (entry.endswith("/") and path.startswith(entry))
               for entry in ALLOWED_ABSOLUTE)


def _notebook_strings(node):
    """All strings of a notebook's JSON, without embedded binary data (images)."""
    if isinstance(node, str):
        yield node
    elif isinstance(node, list):
        if all(isinstance(item, str) for item in node):  # a multi-line source or text
            yield "".join(node)
        else:
            for item in node:
                yield from _notebook_strings(item)
    elif isinstance(node, dict):
        for key, value in node.items():
            if key == "attachments" or key.startswith(("image/", "application/pdf")):
                continue
            yield from _notebook_strings(value)


def _texts(relpath: str, data: bytes):
    """``(label, text)`` pieces of one file to scan; nothing for a binary file."""
    if b"\0" in data:
        return []
    text = data.decode("utf-8", errors="replace")
    if relpath.endswith(".ipynb"):
        notebook = json.loads(text)
        pieces = []
        for i, cell in enumerate(notebook.get("cells", []), start=1):
            pieces.append((f"{relpath} cell {i}", "\n".join(_notebook_strings(cell))))
        rest = {k: v for k, v in notebook.items() if k != "cells"}
        pieces.append((f"{relpath} metadata", "\n".join(_notebook_strings(rest))))
        return pieces
    return [(relpath, text)]


def scan(relpath: str, text: str, tracked: frozenset[str], label: str | None = None):
    """Offences in ``text`` (from the tracked file ``relpath``): ``label:line: what``."""
    label = label or relpath
    directories = {posixpath.dirname(p) for p in tracked}
    directories |= {d for p in directories for d in _parents(p)}
    here = posixpath.dirname(relpath)
    found = []

    def offence(match, why):
        line = text.count("\n", 0, match.start()) + 1
        found.append(f"{label}:{line}: {why}: {match.group(0)!r}")

    for m in _FILE_URL.finditer(text):
        offence(m, "file URL")
    # web URLs are not paths: blank them out (keeping line numbers)
    text = _URL.sub(lambda m: " " * len(m.group(0)), text)

    absolute = list(_ABSOLUTE.finditer(text))
    for m in absolute:
        if not _allowed_absolute(m.group(0)):
            offence(m, "absolute path")
    starts = {m.start() for m in absolute}
    for m in _MACHINE_ROOT.finditer(text):
        if m.start() not in starts:  # a machine root alone ("/" + name, one component)
            offence(m, "absolute path")
    for m in _WINDOWS.finditer(text):
        offence(m, "Windows absolute path")
    for m in _HOME.finditer(text):
        offence(m, "home-directory path")
    for m in _UP.finditer(text):
        target = posixpath.normpath(posixpath.join(here, m.group(0).replace("\\", "/")))
        if target == ".." or target.startswith("../"):
            offence(m, "relative path leaving the repository")
        elif target not in tracked and target not in directories and target != ".":
            offence(m, "relative path to nothing tracked")
    for m in _MARKDOWN.finditer(text):
        name = m.group(0)
        candidates = {name, posixpath.normpath(posixpath.join(here, name))}
        if candidates & (tracked | ALLOWED_DOCS):
            continue
        if "/" not in name and any(posixpath.basename(p) == name for p in tracked):
            continue
        offence(m, "Markdown document not in the repository")
    return found


def _parents(path: str):
    while path:
        path = posixpath.dirname(path)
        yield path


def _tracked_files():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout (or git is not installed)")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True,
                         capture_output=True).stdout
    return [p for p in out.decode("utf-8").split("\0") if p]


def test_tracked_files_do_not_point_outside_the_repository():
    files = _tracked_files()
    tracked = frozenset(files)
    offences = []
    for relpath in files:
        path = ROOT / relpath
        if not path.is_file():  # deleted in the working tree, not yet committed
            continue
        for label, text in _texts(relpath, path.read_bytes()):
            offences += scan(relpath, text, tracked, label)
    assert not offences, (
        "tracked files cite places outside the repository (cite the source document "
        "bibliographically, or add the file to the repository):\n" + "\n".join(offences))


# --------------------------------------------------------------------------
# the scanner itself (example paths are assembled so that this file stays clean)
# --------------------------------------------------------------------------
TRACKED = frozenset({"README.md", "urdf/arm.urdf", "tests/test_x.py", "docs/notes" + ".md"})


def _p(*parts):
    """An absolute POSIX path from its components."""
    return "/".join(("",) + parts)


@pytest.mark.parametrize(
    "text",
    [
        f"see {_p('work', 'shared', 'spec', 'robots.txt')}",
        f"cd {_p('work')} first",
        f"<!-- {_p('home', 'alice', 'notes.txt')} -->",
        f"copied to {_p('tmp', 'run1', 'out.npz')}",
        f"a mount {_p('opt', 'data', 'arm.stl')}",
        f'"{_p("Users", "bob", "x.py")}"',
        "C:" + "\\" + "Users" + "\\bob",
        "D:" + "/" + "data/arm.urdf",
        "~" + "/" + "projects/spec.txt",
        "$" + "HOME/spec.txt",
        "file" + ":" + "///" + "srv/spec/robots.txt",
        ".." + "/" + "shared/spec",
        ".." + "\\" + "shared",
        "urdf/" + ".." + "/" + "missing/arm.urdf",
        "ROBOTS" + ".md",
        "see docs/" + "DESIGN" + ".md",
    ],
)
def test_scanner_flags_places_outside_the_repository(text):
    assert scan("urdf/arm.urdf", text, TRACKED), text


@pytest.mark.parametrize(
    "text",
    [
        "#!" + _p("usr", "bin", "env") + " bash",
        f"cmd >{_p('dev', 'null')} 2>&1",
        f"open('{_p('proc', 'self', 'status')}')",
        f'b"{_p("drake", "visualizer", "arm", "")}"',
        f"{_p('nonexistent', 'arm.urdf')}",
        'candidates = ("' + _p("usr", "bin", "chromium") + '",)',
        "https://github.com/org/repo/blob/main/" + "NOTES" + ".md and http://x.org/a/b",
        "<robot><link/></robot> rad/s, N m/s, 1/2, and/or",
        ".venv/bin/python -m pytest; ./run; .." + "/" + "tests/test_x.py",
        "README" + ".md, docs/architecture" + ".md, notes" + ".md, "
        + ".." + "/" + "docs/notes" + ".md",
        "from ..module import x; a = b[1:] / 2",
        'if uri.startswith("file' + ':' + '//"): a ``file' + ':' + '//`` URI',
    ],
)
def test_scanner_allows_repository_and_listed_system_paths(text):
    assert scan("urdf/arm.urdf", text, TRACKED) == []


def test_scanner_reports_file_and_line():
    text = "line one\n" + f"spec at {_p('home', 'alice', 'x.txt')}\n"
    (offence,) = scan("urdf/arm.urdf", text, TRACKED)
    assert offence.startswith("urdf/arm.urdf:2: absolute path:")


def test_notebook_text_is_scanned_without_images():
    notebook = {
        "cells": [
            {"cell_type": "markdown", "source": ["# Title\n", "no paths here\n"]},
            {"cell_type": "code", "source": ["x = 1\n"], "outputs": [
                {"output_type": "display_data",
                 "data": {"image/png": "iVBORw0KGgo+" + _p("AAAA", "BBBB", "CCCC+", "x"),
                          "text/plain": ["ok"]}},
                {"output_type": "stream", "name": "stderr",
                 "text": [f"warning in {_p('home', 'alice', 'venv', 'x.py')}\n"]},
            ]},
        ],
        "metadata": {"kernelspec": {"name": "python3"}},
    }
    pieces = _texts("notebooks/n.ipynb", json.dumps(notebook).encode())
    found = [offence for label, text in pieces
             for offence in scan("notebooks/n.ipynb", text, TRACKED, label)]
    assert len(found) == 1 and found[0].startswith("notebooks/n.ipynb cell 2:")


# --------------------------------------------------------------------------
# public names only: no module reads another module's private members
# --------------------------------------------------------------------------
#: The folders whose Python files are checked: the bench, the tests and the two packages.
PUBLIC_NAMES_ROOTS = ("bench", "tests", "diagrams", "systems")

#: Private names of other modules that may be used, each with the reason; nothing else.
ALLOWED_PRIVATE = {
    # the worker's watchdog thread ends its process when the parent is gone: ``sys.exit``
    # in a thread ends only that thread, and the documented way to end the process from
    # it at once, without the parent's cleanup handlers, is ``os._exit``
    ("os", "_exit"),
}


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _root_name(node):
    """The name an attribute chain ``a.b.c`` starts from (``a``), or None."""
    while isinstance(node, ast.Attribute):
        node = node.value
    return node.id if isinstance(node, ast.Name) else None


def _literal_name(call):
    """The attribute name a ``getattr``/``setattr``/``hasattr``/``delattr`` call (or a
    ``monkeypatch.setattr(obj, "name", ...)``) spells as a string, or None."""
    func = call.func
    named = (isinstance(func, ast.Name) and func.id in ("getattr", "setattr", "hasattr",
                                                         "delattr")
             or isinstance(func, ast.Attribute) and func.attr in ("setattr", "delattr",
                                                                  "__setattr__"))
    if named and len(call.args) >= 2 and isinstance(call.args[1], ast.Constant) \
            and isinstance(call.args[1].value, str):
        return call.args[1].value
    return None


# Text without any of these cannot hold a flagged use, and is not parsed (parsing every
# file is most of the check's time): ``._x`` not after ``self``/``cls`` (the dot and the
# name may be apart, even on two lines), a call of ``getattr``/``setattr``/... in a file
# with a string starting with "_", and an import statement naming ``_x``.
_PRIVATE = r"_(?!_\w*__(?!\w))\w"
_MAYBE_ATTRIBUTE = re.compile(r"(?<!\bself)(?<!\bcls)\s*\.\s*" + _PRIVATE)
_MAYBE_BY_NAME = re.compile(r"(?:get|set|has|del)attr_{0,2}\s*\(")
_MAYBE_BY_NAME_STRING = re.compile(r"""['"]_""")
_IMPORT = re.compile(r"(?:^|;)[ \t]*(?:from[ \t]+\S+[ \t]+import[ \t]*(?:\([^)]*\)|"
                     r"[^\n]*(?:\\\n[^\n]*)*)|import[ \t][^\n]*(?:\\\n[^\n]*)*)", re.M)
_PRIVATE_WORD = re.compile(r"(?<!\w)" + _PRIVATE)


def _may_read_private(text: str) -> bool:
    return bool(_MAYBE_ATTRIBUTE.search(text)
                or _MAYBE_BY_NAME.search(text) and _MAYBE_BY_NAME_STRING.search(text)
                or any(_PRIVATE_WORD.search(m.group(0)) for m in _IMPORT.finditer(text)))


def private_reads(relpath: str, text: str) -> list[str]:
    """Where the module ``text`` uses a private member of another module's object.

    Flagged: ``from m import _x``, a private module (``m._y``) imported, and ``X._x``
    (also ``getattr(X, "_x")``) where ``X`` is not ``self``/``cls`` and either ``X``
    starts from an imported name (a module or an imported object), or ``_x`` is not
    defined in this module (no function, class or name ``_x`` and no ``self._x``
    assigned): a class's own methods may read the private members of another instance
    of it (``other._p`` in a Drake ``_construct_copy``, ``other._key()`` in ``__eq__``).
    """
    if not _may_read_private(text):
        return []
    tree = ast.parse(text, relpath)
    owned, imported, found, candidates = set(), set(), [], []
    for node in ast.walk(tree):  # one pass: what the module defines, and the candidates
        if isinstance(node, ast.Attribute):
            if isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                if isinstance(node.ctx, ast.Store):
                    owned.add(node.attr)
            elif _private(node.attr):
                candidates.append((node, node.attr, node.value))
        elif isinstance(node, ast.Name):
            if isinstance(node.ctx, ast.Store):
                owned.add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            owned.add(node.name)
        elif isinstance(node, ast.Call):
            name = _literal_name(node)
            if name is None:
                continue
            base = node.args[0]
            if isinstance(base, ast.Name) and base.id in ("self", "cls"):
                owned.add(name)
            elif _private(name):
                candidates.append((node, name, base))
        elif isinstance(node, ast.Import):
            for a in node.names:
                imported.add(a.asname or a.name.split(".")[0])
                if any(_private(part) for part in a.name.split(".")):
                    found.append(f"{relpath}:{node.lineno}: imports the private module "
                                 f"{a.name}")
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if any(_private(part) for part in module.split(".")):
                found.append(f"{relpath}:{node.lineno}: imports the private module {module}")
            for a in node.names:
                imported.add(a.asname or a.name)
                if _private(a.name) and (module, a.name) not in ALLOWED_PRIVATE:
                    found.append(f"{relpath}:{node.lineno}: imports {module}.{a.name}")
    for node, name, base in candidates:
        if _root_name(base) in imported:
            if (ast.unparse(base), name) in ALLOWED_PRIVATE:
                continue
        elif name in owned:
            continue
        found.append(f"{relpath}:{node.lineno}: {ast.unparse(base)}.{name}")
    return sorted(found, key=lambda line: int(line.split(":")[1]))


def _python_files():
    for folder in PUBLIC_NAMES_ROOTS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            if "__pycache__" not in path.parts:
                yield path.relative_to(ROOT).as_posix(), path


def test_no_module_reads_another_modules_private_members():
    offences = []
    for relpath, path in _python_files():
        offences += private_reads(relpath, path.read_text(encoding="utf-8"))
    assert not offences, (
        "private members used across modules (give the owner a documented public name, "
        "or test through its public behaviour):\n" + "\n".join(offences))


@pytest.mark.parametrize("text", [
    "from diagrams.cli import _parser",
    "from diagrams._private import x",
    "import diagrams._private",
    "from diagrams import report\nreport._render('a')",
    "import diagrams.sweep\ndiagrams.sweep._load_yaml('')",
    "from diagrams.robots import Loader\nLoader._cache",
    "block = make()\nblock._plant",                      # another module's object
    "def f(task):\n    return task._tool",
    "getattr(block, '_scratch')",
    "def t(monkeypatch, m):\n    monkeypatch.setattr(m, '_render', None)",
    "from diagrams import report\n_render = 1\nreport._render",  # own name, other module
    "import sys\nsys._getframe()",
    "x = (block .\n     _plant)",                           # the dot and the name apart
    "from diagrams.robots import (\n    RobotSource,\n    _parse_xml)",
    "import os; from diagrams import _p",
    "import diagrams.report as r, \\\n    diagrams._p",
    "myself._x",
    "setattr(block, '__x', 1)",                          # a mangled name
])
def test_private_read_scanner_flags_reads_across_modules(text):
    assert private_reads("x.py", text), text


@pytest.mark.parametrize("text", [
    "class A:\n    def f(self):\n        return self._x + cls._y",
    "class A:\n    def __init__(self):\n        self._p = 1\n"
    "    def copy(self, other):\n        return other._p",      # another instance, own class
    "class T:\n    _tool: int = 0\ndef f(task):\n    return task._tool",
    "def _key(a):\n    return a\ndef eq(a, b):\n    return a._key() == b._key()",
    "import os\nos._exit(1)",                                      # listed, with its reason
    "x.__class__.__name__, x.__dict__",                            # dunders are public
])
def test_private_read_scanner_allows_own_and_listed_names(text):
    assert private_reads("x.py", text) == []
