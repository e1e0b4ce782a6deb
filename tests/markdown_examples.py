"""The code blocks of the project's Markdown, and the shell commands in them.

Used by ``tests/test_markdown_examples.py``: :func:`markdown_files` is README.md and every
``docs/*.md`` present, :func:`code_blocks` the fenced blocks of one file (with the
``<!-- example: KIND: reason -->`` line written just above a fence, if any),
:func:`shell_commands` the commands of a shell block (continuation lines joined, ``&&``
split, each with its trailing comment and the comment lines just above it), and
:data:`SESSION_DRIVER`, the script that runs Python blocks one after the other.
"""

from __future__ import annotations

import dataclasses as dc
import re
import shlex
from pathlib import Path
from typing import List, Optional

ROOT = Path(__file__).resolve().parent.parent

#: What a directive may ask: ``parse`` (a shell block's commands are checked, not run:
#: they take too long), ``slow`` (checked, and run only with
#: ``MANIPULATOR_DIAGRAMS_SLOW_EXAMPLES=1``), ``prose`` (a block without a language that
#: is text, not a file tree), each with a reason; and ``continues`` (a Python block run
#: after the one before it on the page, in the same interpreter and namespace).
DIRECTIVES = ("parse", "slow", "prose", "continues")

#: Runs Python blocks in order in one namespace, as a reader would paste them
#: (``python DRIVER BLOCKS.json REPORT.jsonl``): each block compiled under its id (a
#: traceback names ``README.md:L123``), its stdout after a ``##### <id>`` line, one JSON
#: line per finished block in the report (``ok``, ``seconds``, the traceback); it stops at
#: the first block that raises.
SESSION_DRIVER = r"""
import json, sys, time, traceback
blocks = json.load(open(sys.argv[1], encoding="utf-8"))
namespace = {"__name__": "__main__", "__builtins__": __builtins__}
with open(sys.argv[2], "w", encoding="utf-8") as report:
    for block in blocks:
        print("##### " + block["id"], flush=True)
        start = time.perf_counter()
        try:
            exec(compile(block["source"], block["id"], "exec"), namespace)
            error = ""
        except BaseException:
            error = traceback.format_exc()
        sys.stdout.flush()
        report.write(json.dumps({"id": block["id"], "ok": not error, "error": error,
                                 "seconds": time.perf_counter() - start}) + "\n")
        report.flush()
        if error:
            sys.exit(1)
"""

_FENCE = re.compile(r"^ {0,3}(?P<fence>`{3,}|~{3,})\s*(?P<info>[^`]*)$")
_DIRECTIVE = re.compile(r"^<!--\s*example:\s*(?P<kind>[\w-]+)\s*(?::\s*(?P<reason>.*?))?\s*-->\s*$")


@dc.dataclass
class Block:
    """One fenced block: its file, the 1-based line of its opening fence, its language
    (the first word of the info string, lower case; ``""`` for none), its text (every
    line inside the fences, each ending in a newline) and its directive."""

    path: Path
    line: int
    language: str
    text: str
    directive: str = ""
    reason: str = ""

    @property
    def id(self) -> str:
        return f"{self.path.relative_to(ROOT).as_posix()}:L{self.line}"


def markdown_files() -> List[Path]:
    """README.md and every ``docs/*.md`` (whatever pages exist when the tests run)."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def code_blocks(path: Path) -> List[Block]:
    """Every fenced block of the Markdown file ``path``, in order.

    Raises ``ValueError`` for a fence left open, or a directive of an unknown kind."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: List[Block] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, info = m.group("fence"), m.group("info").strip()
        start = i
        body = []
        i += 1
        while i < len(lines):
            close = _FENCE.match(lines[i])
            if close and close.group("fence")[0] == fence[0] \
                    and len(close.group("fence")) >= len(fence) and not close.group("info").strip():
                break
            body.append(lines[i])
            i += 1
        else:
            raise ValueError(f"{path.name}:{start + 1}: the fence is never closed")
        directive = reason = ""
        k = start - 1
        while k >= 0 and not lines[k].strip():
            k -= 1
        if k >= 0:
            d = _DIRECTIVE.match(lines[k].strip())
            if d:
                directive, reason = d.group("kind"), (d.group("reason") or "").strip()
                if directive not in DIRECTIVES:
                    raise ValueError(f"{path.name}:{k + 1}: example directive {directive!r}; "
                                     f"expected one of {list(DIRECTIVES)}")
        language = info.split()[0].lower() if info else ""
        blocks.append(Block(path, start + 1, language, "".join(f"{b}\n" for b in body),
                            directive, reason))
        i += 1
    return blocks


def fence_lines(path: Path) -> int:
    """How many lines of ``path`` look like a fence (two per block when every block is
    closed and none nests another)."""
    return sum(1 for line in path.read_text(encoding="utf-8").splitlines()
               if _FENCE.match(line))


@dc.dataclass
class Command:
    """One command of a shell block: its words, its trailing comment (without ``#``),
    the comment lines just above it and the block line it starts on (1-based)."""

    words: List[str]
    comment: str
    heading: str
    line: int

    @property
    def text(self) -> str:
        return shlex.join(self.words)


def _split_comment(line: str) -> tuple:
    """``(code, comment)``: the comment starts at a ``#`` outside quotes, at the start of
    the line or after a blank."""
    quote: Optional[str] = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i], line[i + 1:].strip()
    return line, ""


def shell_commands(text: str) -> List[Command]:
    """The commands of a shell block's ``text``."""
    commands: List[Command] = []
    heading: List[str] = []
    pending, pending_comments, first = "", [], 0
    for number, raw in enumerate(text.splitlines(), start=1):
        code, comment = _split_comment(raw)
        if not pending and not code.strip():
            if comment:
                heading.append(comment)
            continue
        if not pending:
            first = number
        if comment:
            pending_comments.append(comment)
        if code.rstrip().endswith("\\"):
            pending += code.rstrip()[:-1] + " "
            continue
        words = shlex.split(pending + code)
        pending = ""
        parts: List[List[str]] = [[]]
        for w in words:
            if w == "&&":
                parts.append([])
            elif w in (";", "||", "|", "&"):
                raise ValueError(f"line {first}: {w!r} between commands; write one command "
                                 "a line, or join them with &&")
            else:
                parts[-1].append(w)
        if any(not p for p in parts):
            raise ValueError(f"line {first}: an empty command")
        for j, part in enumerate(parts):
            last = j == len(parts) - 1
            commands.append(Command(part, " ".join(pending_comments) if last else "",
                                    " ".join(heading), first))
        heading, pending_comments = [], []
    if pending:
        raise ValueError("the block ends in a continuation line")
    return commands


def expand_braces(pattern: str) -> List[str]:
    """Shell brace expansion of one ``{a,b}`` group at a time: ``x.{csv,json}`` -> two."""
    m = re.search(r"\{([^{}]*,[^{}]*)\}", pattern)
    if not m:
        return [pattern]
    out = []
    for choice in m.group(1).split(","):
        out += expand_braces(pattern[:m.start()] + choice + pattern[m.end():])
    return out
