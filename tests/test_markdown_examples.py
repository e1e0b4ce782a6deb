"""Every code block of README.md and docs/*.md is executed or checked, one test id per block.

By language (``tests/markdown_examples.py`` finds the blocks):

``python``
    Run by a fresh interpreter in a scratch folder laid out as the clone (its top-level
    entries linked in; ``results/`` and the rest are written there). A block marked
    ``<!-- example: continues -->`` runs after the block before it on the page, in the same
    interpreter, namespace and folder, as a reader pastes them one after the other. A
    block passes when it runs to its end; one after a block that raised fails as not
    reached.
``yaml``
    A scenario file: byte-identical to the shipped file of its ``name`` when there is one
    (the README's example *is* a shipped file), and read by the project's loader.
``bash``
    Each command, in order, in the scratch folder:

    - ``.venv/bin/python -m diagrams ...`` runs as written (the interpreter running the
      tests stands for ``.venv/bin/python``), with ``DISPLAY`` unset; where the command's
      own comment says ``add ARGS for a quick look`` those ARGS are added. It must exit 0,
      write the files its comment names under ``results/``, and do what it says (``list``:
      one line per shipped scenario; ``run``: an ``ok`` result folder; ``reproduce``: the
      report and a folder per selected scenario; ``falsify``: its table; ``sweep``: one
      row per planned variant, the map). Before it runs, the command is parsed by the CLI's
      own parser, its names checked (a scenario, an ``--only`` that selects something) and
      a sweep planned (every variant read by the loader; a comment's "N runs" must be the
      variants' count).
    - ``cp``/``mkdir`` run as written.
    - ``python3 -m venv .venv``, ``.venv/bin/python -m pytest ...`` must be commands of
      ``.ci/run``; ``.venv/bin/pip install -e SPEC`` the form ``.ci/run`` uses with extras
      the pyproject defines (not run again); ``.venv/bin/jupyter lab DIR`` needs an extra
      of the block that installs ``jupyterlab``, and DIR.
    - ``.venv/bin/python -m bench ...`` is parsed by the harness's parser.

    A block marked ``<!-- example: parse: REASON -->`` (too long to run: the full
    ``reproduce``, the benchmarks) gets every check except the runs. A block marked
    ``<!-- example: slow: REASON -->`` is checked so too, and run only when
    ``MANIPULATOR_DIAGRAMS_SLOW_EXAMPLES=1`` (the README's sweeps, 1-2 minutes).
    Any other command fails the test: a block is never skipped silently.
``json``
    Parsed.
no language, ``text``
    A file tree: every path it names exists in the checkout (or is an output the project
    ignores in git, listed in ``.gitignore``), at least one; or a block marked
    ``<!-- example: prose: REASON -->``.

Each block's wall time is printed (``-s`` or ``-rP`` shows it; ``--durations`` too).
"""

from __future__ import annotations

import argparse
import csv
import glob
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from unittest import mock

import pytest
import yaml

from markdown_examples import (ROOT, SESSION_DRIVER, Block, Command, code_blocks,
                               expand_braces, fence_lines, markdown_files, shell_commands)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = None

SLOW_ENV = "MANIPULATOR_DIAGRAMS_SLOW_EXAMPLES"
VENV_PYTHON = ".venv/bin/python"
SHELL = ("bash", "sh", "shell")
#: Entries of the checkout not linked into the scratch folder (outputs, caches).
NOT_LINKED = {"results", "out", "build", "dist"}


def _all_blocks():
    return [b for path in markdown_files() for b in code_blocks(path)]


BLOCKS = _all_blocks()


# ------------------------------------------------------------------------ the collector

def test_collector_finds_every_block_of_every_page():
    """Two fence lines per block in every page (none missed, none left open), README.md
    and every docs/*.md present (a page added later is collected with no change here)."""
    pages = markdown_files()
    assert ROOT / "README.md" in pages
    assert set(pages[1:]) == set((ROOT / "docs").glob("*.md"))
    for page in pages:
        assert fence_lines(page) == 2 * len(code_blocks(page)), page.name
    assert {b.path for b in BLOCKS} >= {ROOT / "README.md"}
    langs = {b.language for b in BLOCKS}
    assert {"bash", "python", "yaml"} <= langs


def test_shell_commands_split_as_the_shell_does(tmp_path):
    text = ("# heading (2 runs)\n"
            "a 'x # y' \\\n"
            "    --flag  # trailing\n"
            "b && c d   # last\n")
    cmds = shell_commands(text)
    assert [c.words for c in cmds] == [["a", "x # y", "--flag"], ["b"], ["c", "d"]]
    assert cmds[0].comment == "trailing" and cmds[0].heading == "heading (2 runs)"
    assert cmds[1].comment == "" and cmds[2].comment == "last"
    assert expand_braces("r/{a,b}.{c,d}") == ["r/a.c", "r/a.d", "r/b.c", "r/b.d"]
    page = tmp_path / ("page" + ".md")  # split: not a citation of a document
    page.write_text("<!-- example: parse: too long -->\n```bash\nls\n```\n\n```\nx/\n```\n")
    blocks = code_blocks(page)
    assert [(b.line, b.language, b.directive, b.reason) for b in blocks] == \
        [(2, "bash", "parse", "too long"), (6, "", "", "")]
    page.write_text("<!-- example: skip -->\n```bash\nls\n```\n")
    with pytest.raises(ValueError, match="skip"):
        code_blocks(page)


# ------------------------------------------------------------------------ helpers

@contextmanager
def _clone_folder():
    """A scratch folder laid out as the clone: its top-level entries linked in."""
    with tempfile.TemporaryDirectory(prefix="md-example-") as tmp:
        folder = Path(tmp)
        for entry in ROOT.iterdir():
            if not entry.name.startswith(".") and entry.name not in NOT_LINKED:
                (folder / entry.name).symlink_to(entry, target_is_directory=entry.is_dir())
        yield folder


def _env():
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")}
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _tail(text: str, n: int = 12) -> str:
    return "\n".join(text.strip().splitlines()[-n:])


def _ci_commands():
    """The set-up commands of ``.ci/run`` (its lines that name ``.venv``), as word lists."""
    out = []
    text = (ROOT / ".ci" / "run").read_text().replace("\\\n", " ")
    for raw in text.splitlines():
        line = raw.strip()
        if line.startswith("#") or ".venv" not in line or line.startswith("rm "):
            continue
        part = []
        for w in shlex.split(line, comments=True) + ["&&"]:
            if w == "&&":
                if part:
                    out.append(part)
                part = []
            else:
                part.append(w)
    return out


def _extras():
    assert tomllib is not None, "Python 3.11+ reads pyproject.toml"
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return data["project"].get("optional-dependencies", {})


def _pip_extras(words):
    """The extras of ``.venv/bin/pip install -e SPEC`` (checked against .ci/run's form)."""
    ci_pip = [c for c in _ci_commands() if c[0].endswith("/pip")]
    assert ci_pip, ".ci/run installs nothing with pip"
    assert any(words[:3] == c[:3] for c in ci_pip), \
        f"{shlex.join(words)}: .ci/run installs with {shlex.join(ci_pip[0][:3])}"
    assert len(words) == 4, f"{shlex.join(words)}: expected one SPEC after -e"
    m = re.fullmatch(r"\.(?:\[([\w,-]+)\])?", words[3])
    assert m, f"{words[3]}: expected . or .[extra,...]"
    extras = m.group(1).split(",") if m.group(1) else []
    known = _extras()
    for e in extras:
        assert e in known, f"{shlex.join(words)}: pyproject.toml has no extra {e!r} " \
                           f"(it has {sorted(known)})"
    return extras


def _parse_cli(argv):
    from diagrams.cli import build_parser

    try:
        return build_parser().parse_args(argv)
    except SystemExit as exc:
        pytest.fail(f"python -m diagrams {shlex.join(argv)}: the CLI's parser refuses it "
                    f"(exit {exc.code})")


class _Parsed(Exception):
    pass


def _parse_bench(argv):
    """``argv`` through the benchmark harness's own parser (which ``main`` builds)."""
    root = str(Path(__file__).resolve().parents[1])  # bench/ is a folder of the checkout,
    if root not in sys.path:                          # not an installed package
        sys.path.insert(0, root)
    import bench.__main__ as harness

    original = argparse.ArgumentParser.parse_args

    def parse_only(self, args=None, namespace=None):
        raise _Parsed(original(self, args, namespace))

    with mock.patch.object(argparse.ArgumentParser, "parse_args", parse_only):
        try:
            harness.main(argv)
        except _Parsed as parsed:
            return parsed.args[0]
        except SystemExit as exc:
            pytest.fail(f"python -m bench {shlex.join(argv)}: the harness refuses it "
                        f"(exit {exc.code})")
    pytest.fail("python -m bench: main() did not parse its arguments")


def _quick_look(cmd: Command):
    m = re.search(r"\badd (.+?) for a quick look", cmd.comment)
    return shlex.split(m.group(1)) if m else []


def _count_runs(cmd: Command):
    m = re.search(r"\b(\d+) runs\b", f"{cmd.heading} {cmd.comment}")
    return int(m.group(1)) if m else None


def _check_diagrams_names(args, cmd: Command, folder: Path):
    """What the parser cannot see: the scenario exists, ``--only`` selects, a sweep plans."""
    from diagrams.scenario import shipped_scenarios

    shipped = shipped_scenarios()
    if args.command in ("run", "sweep"):
        source = args.scenario
        assert source in shipped or (folder / source).is_file() or (ROOT / source).is_file(), \
            f"{cmd.text}: {source} is neither a shipped scenario nor a file"
    if args.command == "reproduce" and args.only:
        assert any(args.only in name for name in shipped), f"{cmd.text}: selects nothing"
    if args.command == "falsify" and args.only:
        from diagrams.claims import declared
        from diagrams.experiments import families

        assert any(args.only in f"{c.key} {c.section} {c.statement}"
                   for c in declared(families())), f"{cmd.text}: selects no claim"
    if args.command == "sweep":
        from diagrams.sweep import plan_sweep

        source = args.scenario if args.scenario in shipped else str(folder / args.scenario)
        plan = plan_sweep(source, args.param)
        rejected = [v.error for v in plan.variants if v.error]
        assert not rejected, f"{cmd.text}: variants the loader rejects: {rejected[:3]}"
        runs = _count_runs(cmd)
        if runs is not None:
            assert len(plan.variants) == runs, \
                f"{cmd.text}: its comment says {runs} runs, the sweep plans {len(plan.variants)}"
        return plan
    return None


def _expected_outputs(cmd: Command, out: str):
    """The paths the command's comment names under its output folder, braces expanded."""
    found = []
    for token in re.findall(r"(?:^|\s)(" + re.escape(out.rstrip("/"))
                            + r"/(?:\{[^}\s]*\}|[^\s,;)])+)", cmd.comment):
        if "<" in token:  # a placeholder, e.g. results/<its name>/
            continue
        found += expand_braces(token)
    return found


def _png_size(path: Path):
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def _run_diagrams(cmd: Command, folder: Path):
    argv = cmd.words[3:] + _quick_look(cmd)
    args = _parse_cli(argv)
    plan = _check_diagrams_names(args, cmd, folder)
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "diagrams", *argv], cwd=folder, env=_env(),
                          capture_output=True, text=True, timeout=900)
    took = time.perf_counter() - start
    print(f"  {shlex.join(cmd.words[:3] + argv)}: {took:.1f} s")
    assert done.returncode == 0, (f"{shlex.join(argv)}: exit {done.returncode}\n"
                                  f"{_tail(done.stderr)}")
    out = folder / (getattr(args, "out", None) or "results")
    for pattern in _expected_outputs(cmd, "results"):
        assert glob.glob(str(folder / pattern)), f"{cmd.text}: wrote no {pattern}"
    from diagrams.scenario import load_scenario, shipped_scenarios

    if args.command == "list":
        lines = done.stdout.strip().splitlines()
        shipped = shipped_scenarios()
        assert len(lines) == len(shipped), f"list: {len(lines)} lines, {len(shipped)} scenarios"
        assert [line.split()[0] for line in lines] == list(shipped)
    elif args.command == "run":
        source = args.scenario if args.scenario in shipped_scenarios() \
            else str(folder / args.scenario)
        from diagrams.cli import EDITED_SUFFIX

        edits = list(getattr(args, "edits", None) or [])
        name = load_scenario(source).name + (EDITED_SUFFIX if edits else "")
        metrics = json.loads((out / name / "metrics.json").read_text())
        assert metrics["status"] == "ok", f"{cmd.text}: status {metrics['status']}"
        assert metrics.get("edits", []) == edits, f"{cmd.text}: edits {metrics.get('edits')}"
        pngs = list((out / name).glob("*.png"))
        assert pngs and all(min(_png_size(p)) > 100 for p in pngs), \
            f"{cmd.text}: no figure drawn (DISPLAY unset)"
    elif args.command == "reproduce":
        assert (out / "index.html").is_file() and (out / "summary.json").is_file()
        for name in shipped_scenarios():
            if args.only is None or args.only in name:
                assert (out / name / "metrics.json").is_file(), f"{cmd.text}: no {name}/"
    elif args.command == "falsify":
        with open(out / "falsify.csv", newline="") as f:
            assert list(csv.DictReader(f)), f"{cmd.text}: an empty falsify.csv"
    elif args.command == "sweep":
        rows_file = folder / (args.out or f"results/{plan.name}_sweep.csv")
        with open(rows_file, newline="") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == len(plan.variants), f"{cmd.text}: {len(rows)} rows"
        assert all(r["status"] == "ok" for r in rows), [r["status"] for r in rows]
        if args.map:
            assert min(_png_size(folder / args.map)) > 100


def _check_shell_block(block: Block, folder: Path, run: bool):
    commands = shell_commands(block.text)
    assert commands, f"{block.id}: a shell block without a command"
    ci = _ci_commands()
    installed = []
    for cmd in commands:
        w = cmd.words
        if w[:1] == [VENV_PYTHON] and w[1:3] == ["-m", "diagrams"]:
            if run:
                _run_diagrams(cmd, folder)
            else:
                _check_diagrams_names(_parse_cli(w[3:]), cmd, folder)
        elif w[:1] == [VENV_PYTHON] and w[1:3] == ["-m", "bench"]:
            assert not run, f"{cmd.text}: the benchmarks take tens of minutes; mark the " \
                            "block <!-- example: parse: ... -->"
            _parse_bench(w[3:])
        elif w[:3] == ["python3", "-m", "venv"] or w[1:3] == ["-m", "pytest"]:
            assert w in ci, f"{cmd.text}: not a command of .ci/run ({ci})"
        elif w[0] == ".venv/bin/pip":
            installed += _pip_extras(w)
        elif w[0] == ".venv/bin/jupyter":
            assert w[1:2] == ["lab"] and len(w) == 3, f"{cmd.text}: expected jupyter lab DIR"
            assert (ROOT / w[2]).is_dir(), f"{cmd.text}: no folder {w[2]}"
            extras = _extras()
            assert any(req.startswith("jupyterlab") for e in installed for req in extras[e]), \
                f"{cmd.text}: no extra installed before it provides jupyterlab"
        elif w[0] in ("cp", "mkdir"):
            if run:
                done = subprocess.run(w, cwd=folder, capture_output=True, text=True)
                assert done.returncode == 0, f"{cmd.text}: {done.stderr}"
        elif w[0] in ("python", "python3") or w[0].endswith("/python"):
            pytest.fail(f"{block.id}: {cmd.text}: call {VENV_PYTHON}, the interpreter the "
                        "set-up lines install into")
        else:
            pytest.fail(f"{block.id}: {cmd.text}: no rule to run or check this command "
                        "(tests/test_markdown_examples.py)")


_TREE_TOKEN = re.compile(r"[A-Za-z0-9_.\-/]+")
_TREE_FILE = re.compile(r".+\.(py|toml|md|xml|json|yaml|urdf|sdf|svg|ipynb|csv|png|html)$")


def _ignored(rel: str) -> bool:
    lines = [line.strip() for line in (ROOT / ".gitignore").read_text().splitlines()]
    return rel in lines or rel.rstrip("/") + "/" in lines


def _check_tree(block: Block):
    """Every folder (``name/``) and file (``name.ext``) the tree names exists: paths with a
    slash from the checkout's root, bare names in the folder of the entry they belong to."""
    named, missing = [], []
    folder = ""
    for line in block.text.splitlines():
        line = re.sub(r"\S+://\S+", " ", line)
        line = re.sub(r"`[^`]*`", lambda m: m.group(0) if "/" in m.group(0) else " ", line)
        first = re.match(r"(\S+)", line)
        if first and not line[0].isspace() and "/" in first.group(1):
            folder = first.group(1) if first.group(1).endswith("/") \
                else first.group(1).rsplit("/", 1)[0] + "/"
        for raw in _TREE_TOKEN.findall(line.replace("`", " ")):
            token = raw.rstrip(".,;:")
            if "/" in token and token.strip("/"):
                rel = token
            elif _TREE_FILE.match(token):
                rel = (token if (ROOT / token).exists() or not folder else folder + token)
            else:
                continue
            named.append(rel)
            if not (ROOT / rel).exists() and not _ignored(rel):
                missing.append(rel)
    assert named, f"{block.id}: names no path; mark a text block <!-- example: prose: ... -->"
    assert not missing, f"{block.id}: names paths that do not exist: {missing}"


_SESSIONS = {}


def _chains(page: Path):
    """The page's Python blocks in runs of one session: a block marked ``continues`` joins
    the session of the block before it, any other starts a new one."""
    chains = []
    for b in (b for b in code_blocks(page) if b.language == "python"):
        if b.directive == "continues":
            assert chains, f"{b.id}: continues, but no Python block comes before it"
            chains[-1].append(b)
        else:
            chains.append([b])
    return chains


def _run_session(blocks) -> dict:
    with _clone_folder() as folder:
        (folder / ".session.json").write_text(json.dumps(
            [{"id": b.id, "source": b.text} for b in blocks]))
        (folder / ".session.py").write_text(SESSION_DRIVER)
        done = subprocess.run([sys.executable, ".session.py", ".session.json",
                               ".session.jsonl"], cwd=folder, env=_env(),
                              capture_output=True, text=True, timeout=900)
        report = folder / ".session.jsonl"
        lines = report.read_text().splitlines() if report.exists() else []
    results = {r["id"]: r for r in map(json.loads, lines)}
    for chunk in done.stdout.split("##### ")[1:]:
        block_id, _, text = chunk.partition("\n")
        if block_id in results:
            results[block_id]["stdout"] = text
    if done.returncode != 0 and all(r["ok"] for r in results.values()):
        for b in blocks:  # the interpreter itself failed
            results.setdefault(b.id, {"ok": False, "error": _tail(done.stderr)})
    for b in blocks:
        if b.id not in results:
            failed = next(k for k, r in results.items() if not r["ok"])
            results[b.id] = {"ok": False, "error": f"not reached: {failed} failed before it"}
    return results


def _python_outcome(block: Block) -> dict:
    """What running ``block`` did (its page's sessions run once per test process)."""
    if block.path not in _SESSIONS:
        _SESSIONS[block.path] = {}
        for chain in _chains(block.path):
            _SESSIONS[block.path].update(_run_session(chain))
    return _SESSIONS[block.path][block.id]


@pytest.mark.parametrize("block", BLOCKS, ids=[b.id for b in BLOCKS])
def test_markdown_block(block: Block):
    start = time.perf_counter()
    lang = block.language
    if block.directive in ("parse", "slow", "prose"):
        assert block.reason, f"{block.id}: the {block.directive} directive needs a reason"
    if block.directive in ("parse", "slow"):
        assert lang in SHELL, f"{block.id}: {block.directive} is for shell blocks"
    if block.directive == "continues":
        assert lang == "python", f"{block.id}: continues is for Python blocks"
    if lang == "python":
        outcome = _python_outcome(block)
        assert outcome["ok"], f"{block.id}: {_tail(outcome['error'], 20)}"
        if outcome.get("stdout", "").strip():
            print(_tail(outcome["stdout"], 5))
        print(f"{block.id} (python): ran in {outcome['seconds']:.1f} s")
        return
    elif lang in SHELL:
        run = block.directive == "" or (block.directive == "slow"
                                        and os.environ.get(SLOW_ENV) == "1")
        with _clone_folder() as folder:
            _check_shell_block(block, folder, run)
        if not run:
            print(f"{block.id}: {block.directive}: {block.reason}"
                  + (f" (set {SLOW_ENV}=1 to run it)" if block.directive == "slow" else ""))
    elif lang == "yaml":
        from diagrams.scenario import load_scenario, shipped_scenarios

        data = yaml.load(block.text, Loader=yaml.BaseLoader)  # tags are the loader's business
        assert isinstance(data, dict) and "name" in data, f"{block.id}: not a scenario file"
        shipped = shipped_scenarios()
        if data["name"] in shipped:
            path = shipped[data["name"]]
            assert block.text == path.read_text(encoding="utf-8"), \
                f"{block.id}: differs from {path.relative_to(ROOT)}; include the file as it is"
            scenario = load_scenario(str(path))
        else:
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / f"{data['name']}.yaml"
                path.write_text(block.text)
                scenario = load_scenario(str(path))
        assert scenario.name == data["name"] and scenario.duration > 0
    elif lang == "json":
        json.loads(block.text)
    elif lang in ("", "text"):
        if block.directive == "prose":
            assert block.text.strip()
        else:
            _check_tree(block)
    else:
        pytest.fail(f"{block.id}: no rule for a ```{lang} block "
                    "(tests/test_markdown_examples.py)")
    print(f"{block.id} ({lang or 'no language'}): {time.perf_counter() - start:.1f} s")
