"""Tables across the runs of a report: the record a family's ``summary_tables(runs)`` returns.

A family may declare ``summary_tables(runs) -> {name: SummaryTable}`` (optional, like
``summary_figures``; ``runs`` is a :class:`diagrams.claims.Runs`): one row per run of an
experiment, say, with the quantities that vary across them. The report
(:mod:`diagrams.report`) prints each table on the family's page, under "Tables across
runs", and writes it to ``summary.json`` under ``summary_tables`` (``{section: {name:
record}}``, :meth:`SummaryTable.record`).

The record lives here, below the families and the report (it imports only the
argument checks of systems.common.validation), so that a family builds its tables without
importing the report.

A cell is a number (``int`` or ``float``; a non-finite float, or ``None``, is a missing
value), a ``bool`` or a ``str`` (a label, e.g. a regime named from the numbers).
:func:`cell_text` is how the report writes it: a float to ``digits`` significant digits
(the column's), an integer as it is, ``None`` and NaN as "—", a bool as "yes"/"no".
"""

from __future__ import annotations

import dataclasses as dc
import math
import numbers
from typing import Tuple

from systems.common.validation import ParameterError

__all__ = ["Column", "SummaryTable", "cell_text"]

#: The text of a missing value (``None`` or NaN).
MISSING = "—"


@dc.dataclass(frozen=True)
class Column:
    """One column: its ``name``, its ``unit`` (``""``: none, a label or a count;
    ``"1"``: a dimensionless number) and the significant ``digits`` of its floats."""

    name: str
    unit: str = ""
    digits: int = 4

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("name", f"expected a non-empty column name, got {self.name!r}")
        if not isinstance(self.unit, str):
            raise ParameterError("unit", f"expected a string (\"\": none), got {self.unit!r}")
        if isinstance(self.digits, bool) or not isinstance(self.digits, int) \
                or not 1 <= self.digits <= 17:
            raise ParameterError("digits", f"expected an integer in [1, 17], got "
                                           f"{self.digits!r}")

    def heading(self) -> str:
        """``name (unit)``, or the name alone when the column has no unit."""
        return f"{self.name} ({self.unit})" if self.unit else self.name


def _cell(value, where: str):
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    raise ParameterError("rows", f"{where}: expected a number, a bool, a string or None, "
                                 f"got {value!r}")


@dc.dataclass(frozen=True)
class SummaryTable:
    """A table across runs: ``caption`` (what the rows are and what the columns rest on),
    ``columns`` (:class:`Column`), ``rows`` (each one value per column), ``note`` (text
    under the table, e.g. how a derived column is computed; may be empty). Numpy scalars
    are stored as Python numbers; a row of the wrong length or a cell of another type is
    a :class:`~systems.common.validation.ParameterError`."""

    caption: str
    columns: Tuple[Column, ...]
    rows: Tuple[tuple, ...]
    note: str = ""

    def __post_init__(self):
        if not isinstance(self.caption, str) or not self.caption:
            raise ParameterError("caption", f"expected a non-empty caption, got "
                                            f"{self.caption!r}")
        columns = tuple(self.columns)
        if not columns or not all(isinstance(c, Column) for c in columns):
            raise ParameterError("columns", f"expected one Column or more, got {columns!r}")
        names = [c.name for c in columns]
        if len(set(names)) != len(names):
            raise ParameterError("columns", f"duplicate column names in {names}")
        rows = []
        for i, row in enumerate(self.rows):
            row = tuple(row)
            if len(row) != len(columns):
                raise ParameterError("rows", f"row {i}: expected {len(columns)} values (one "
                                             f"per column), got {len(row)}")
            rows.append(tuple(_cell(v, f"row {i}, column {names[j]!r}")
                              for j, v in enumerate(row)))
        if not isinstance(self.note, str):
            raise ParameterError("note", f"expected a string, got {self.note!r}")
        object.__setattr__(self, "columns", columns)
        object.__setattr__(self, "rows", tuple(rows))

    def record(self) -> dict:
        """The table as JSON data: ``caption``, ``columns`` (``{"name", "unit"}`` each),
        ``rows`` (lists of values; a non-finite float is ``None``) and ``note``."""
        def plain(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v

        return {"caption": self.caption,
                "columns": [{"name": c.name, "unit": c.unit} for c in self.columns],
                "rows": [[plain(v) for v in row] for row in self.rows],
                "note": self.note}

    def column(self, name: str) -> list:
        """The values of column ``name``, one per row."""
        names = [c.name for c in self.columns]
        if name not in names:
            raise ParameterError("name", f"unknown column {name!r}; known: {names}")
        j = names.index(name)
        return [row[j] for row in self.rows]


def cell_text(value, digits: int = 4) -> str:
    """The text of one cell (module docstring): ``None``/NaN "—", a bool "yes"/"no", an
    integer as written, a float to ``digits`` significant digits (``"inf"``, ``"-inf"``),
    a string as it is (the caller escapes it for HTML)."""
    if value is None:
        return MISSING
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        x = float(value)
        if math.isnan(x):
            return MISSING
        return f"{x:.{digits}g}"
    return str(value)

