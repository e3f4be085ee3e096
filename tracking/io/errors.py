"""Errors raised by the dataset readers: each names the file, the line or frame, and the field."""

from __future__ import annotations

from pathlib import Path


class DataFormatError(ValueError):
    """A dataset file that cannot be read as its format says.

    ``str(err)`` reads ``"<path>:<where>: field '<field>': <problem>"``; the parts are kept as
    attributes so callers (and tests) can check them without parsing the message.
    """

    def __init__(
        self,
        path: str | Path,
        problem: str,
        *,
        line: int | None = None,
        frame: str | int | None = None,
        field: str | None = None,
    ) -> None:
        self.path = str(path)
        self.line = line
        self.frame = frame
        self.field = field
        self.problem = problem
        where = ""
        if line is not None:
            where += f":line {line}"
        if frame is not None:
            where += f":frame {frame}"
        what = f" field '{field}':" if field is not None else ""
        super().__init__(f"{self.path}{where}:{what} {problem}")


def require_file(path: str | Path, what: str) -> Path:
    """``path`` as a Path; ``FileNotFoundError`` saying which ``what`` was looked for where."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{what} not found: {p}")
    return p
