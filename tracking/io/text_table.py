"""Whitespace/CSV tables read row by row, so a bad value is reported with its file, line and field."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from tracking.io.errors import DataFormatError, require_file


@dataclass(frozen=True)
class TextTable:
    """The rows of a text table as strings: ``cells (N, C)``, ``lines (N,)`` 1-based line numbers.

    Blank lines and lines starting with ``#`` are skipped. ``path`` and ``fields`` name the
    source and the columns in errors; ``n_present`` is how many columns the file really has
    (optional trailing columns that are absent read as ``"nan"``).
    """

    path: str
    fields: tuple[str, ...]
    cells: NDArray[np.str_]
    lines: NDArray[np.int64]
    n_present: int

    def __len__(self) -> int:
        return len(self.lines)

    def column(self, index: int) -> NDArray[np.str_]:
        return self.cells[:, index]

    def floats(self, index: int, *, finite: bool = True) -> NDArray[np.float64]:
        """Column ``index`` as float64; ``DataFormatError`` on the first unparsable/non-finite cell."""
        col = self.cells[:, index]
        try:
            out = col.astype(np.float64)
        except ValueError:
            out = None
        if out is None:
            for row, cell in enumerate(col):
                try:
                    float(cell)
                except ValueError:
                    self.fail(row, index, f"expected a number, got '{cell}'")
        assert out is not None
        if finite:
            bad = np.flatnonzero(~np.isfinite(out))
            if len(bad):
                self.fail(int(bad[0]), index, f"expected a finite number, got '{col[bad[0]]}'")
        return out

    def ints(self, index: int) -> NDArray[np.int64]:
        """Column ``index`` as int64 (``"3"`` or ``"3.0"``); errors on fractions and junk."""
        values = self.floats(index)
        frac = np.flatnonzero(values != np.round(values))
        if len(frac):
            self.fail(
                int(frac[0]), index, f"expected an integer, got '{self.cells[frac[0], index]}'"
            )
        return values.astype(np.int64)

    def fail(self, row: int, index: int, problem: str) -> None:
        raise DataFormatError(
            self.path, problem, line=int(self.lines[row]), field=self.fields[index]
        )


def read_text_table(
    path: str | Path,
    fields: Sequence[str],
    *,
    what: str,
    delimiter: str | None = None,
    optional_fields: int = 0,
    exclude_lines: frozenset[int] = frozenset(),
) -> TextTable:
    """Read ``path`` into a ``TextTable`` with ``len(fields)`` columns.

    The last ``optional_fields`` of ``fields`` may be missing on every row (all rows must then
    agree); missing cells read as ``"nan"``. ``delimiter=None`` splits on whitespace.
    ``exclude_lines``: 1-based lines to leave out (bad lines a caller chose to skip, see
    ``read_skipping_bad_lines``).
    """
    p = require_file(path, what)
    fields = tuple(fields)
    n_max = len(fields)
    n_min = n_max - optional_fields
    rows: list[list[str]] = []
    lines: list[int] = []
    width = None
    text = p.read_text(encoding="utf-8-sig", errors="replace")  # -sig: tolerate a BOM
    for number, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#") or number in exclude_lines:
            continue
        cells = [c.strip() for c in stripped.split(delimiter)]
        if not n_min <= len(cells) <= n_max:
            expect = f"{n_max}" if n_min == n_max else f"{n_min} to {n_max}"
            raise DataFormatError(
                p, f"expected {expect} columns ({' '.join(fields)}), got {len(cells)}", line=number
            )
        if width is None:
            width = len(cells)
        elif len(cells) != width:
            raise DataFormatError(
                p,
                f"rows disagree on the column count: {len(cells)} here, {width} above",
                line=number,
            )
        rows.append(cells + ["nan"] * (n_max - len(cells)))
        lines.append(number)
    cells_arr = np.array(rows, dtype=np.str_).reshape(len(rows), n_max)
    n_present = n_max if width is None else width
    return TextTable(str(p), fields, cells_arr, np.array(lines, dtype=np.int64), n_present)


T = TypeVar("T")


def read_skipping_bad_lines(
    read: Callable[[frozenset[int]], T], on_bad_line: str, skipped: list[DataFormatError] | None
) -> T:
    """``read(exclude_lines)``, leaving out each line it reports bad when ``on_bad_line`` is
    ``"skip"`` (the errors go to ``skipped``, in order); ``"raise"``: the first error is raised.

    An error that names no line (a file-level problem) is always raised. Each bad line costs one
    more pass over the file, which is fine for the few bad lines a file has.
    """
    if on_bad_line not in ("skip", "raise"):
        raise ValueError(f"on_bad_line must be 'skip' or 'raise', got {on_bad_line!r}")
    bad: list[DataFormatError] = []
    while True:
        try:
            out = read(frozenset(int(e.line) for e in bad if e.line is not None))
        except DataFormatError as err:
            if on_bad_line == "raise" or err.line is None or any(e.line == err.line for e in bad):
                raise
            bad.append(err)
            continue
        if skipped is not None:
            skipped.extend(bad)
        return out
