"""The error a scenario raises when a value is wrong: the field travels with it as data.

:class:`ScenarioError` carries ``field`` (the dotted path of the offending scenario field,
e.g. ``controller.K_P`` or ``robot.end_effector``) and ``detail`` (what was expected);
``str(error)`` is the one-line message ``"<field>: <detail>"`` that the command line
prints. Family code maps a block's :class:`systems.common.validation.ParameterError` to a
scenario field by its ``parameter`` attribute (:func:`from_parameter`), never by parsing
message text.
"""

from __future__ import annotations

import contextlib
from typing import Mapping, Optional


#: The longest quotation of a bad value in a message (:func:`excerpt`).
EXCERPT_CHARS = 60


def excerpt(value) -> str:
    """A short quotation of ``value`` for a one-line message (never the whole of a long
    value)."""
    text = repr(value)
    return text if len(text) <= EXCERPT_CHARS else text[:EXCERPT_CHARS - 3] + "..."


def one_line(exc: BaseException, limit: int = 300) -> str:
    """The first line of ``exc``'s message, at most ``limit`` characters. Bad values
    (``ValueError``: a ``ScenarioError``, a block's ``ParameterError``) speak for
    themselves; any other exception is prefixed with its type, so an unexpected failure
    says what it was."""
    text = str(exc).strip()
    line = text.splitlines()[0] if text else ""
    if not isinstance(exc, ValueError) or not line:
        line = f"{type(exc).__name__}: {line}" if line else type(exc).__name__
    return line if len(line) <= limit else line[:limit - 3] + "..."


class ScenarioError(ValueError):
    """A scenario file or value is invalid.

    Parameters
    ----------
    field
        Dotted path of the field (``""`` when the problem is the whole scenario).
    detail
        What is wrong and what was expected.
    """

    def __init__(self, field: str, detail: Optional[str] = None):
        if detail is None:  # one-argument form: a message that names no single field
            field, detail = "", field
        self.field = field
        self.detail = detail
        super().__init__(f"{field}: {detail}" if field else detail)


def from_parameter(exc, prefix: str, fields: Optional[Mapping[str, str]] = None) -> ScenarioError:
    """A :class:`ScenarioError` for a block's ``ParameterError`` ``exc``.

    The block's parameter name is looked up in ``fields`` (block parameter → scenario
    field, relative to ``prefix``); unmapped names are used as they are. A plain
    ``ValueError`` without a ``parameter`` attribute becomes an error of ``prefix`` itself.
    """
    parameter = getattr(exc, "parameter", None)
    if parameter is None:
        return ScenarioError(prefix, str(exc).splitlines()[0] if str(exc) else repr(exc))
    name = (fields or {}).get(parameter, parameter)
    return ScenarioError(f"{prefix}.{name}" if prefix else name, exc.detail)


@contextlib.contextmanager
def fields_of(prefix: str, fields: Optional[Mapping[str, str]] = None):
    """Within the block, a block's ``ValueError`` (a ``ParameterError``, or a plain one)
    becomes the :class:`ScenarioError` of a field under ``prefix`` (see
    :func:`from_parameter`); a :class:`ScenarioError` passes unchanged."""
    try:
        yield
    except ScenarioError:
        raise
    except ValueError as exc:
        raise from_parameter(exc, prefix, fields) from None
