"""A progress bar on stderr (rich) for the command-line tools, off where it would be noise.

    with progress_bar(len(frames), "seq-0", "frames", enabled=not args.no_progress) as advance:
        for frame in frames:
            ...
            advance()

The bar is drawn only when ``enabled`` and stderr is a terminal: piped or captured output (logs,
CI, pytest) never gets control codes. Disabled, ``advance`` does nothing. The bar shows done /
total, the rate (``unit`` per second: frames per second for a tracker run) and the time left.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text


def progress_wanted(enabled: bool = True) -> bool:
    """True when a bar should be drawn: ``enabled`` and stderr is an interactive terminal."""
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(enabled and isatty is not None and isatty())


class RateColumn(ProgressColumn):
    """Steps per second (rich's moving estimate), e.g. ``14.8 frames/s``."""

    def __init__(self, unit: str) -> None:
        super().__init__()
        self.unit = unit

    def render(self, task: Task) -> Text:
        speed = task.finished_speed or task.speed
        return Text(f"{'-' if speed is None else f'{speed:.1f}'} {self.unit}/s")


@contextmanager
def progress_bar(
    total: int | None, description: str, unit: str = "items", enabled: bool = True
) -> Iterator[Callable[..., None]]:
    """Yields ``advance(*_ignored)``: one step done. A no-op when ``progress_wanted`` is false."""
    if not progress_wanted(enabled):
        yield _nothing
        return
    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        RateColumn(unit),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    original = sys.stderr
    with Progress(*columns, console=Console(stderr=True)) as bar, _logs_above_the_bar(original):
        task = bar.add_task(description, total=total)

        def advance(*_ignored) -> None:
            bar.advance(task)

        yield advance


@contextmanager
def _logs_above_the_bar(stderr) -> Iterator[None]:
    """While the bar is live, rich replaces ``sys.stderr`` by a proxy that prints above it; the
    logging handlers opened on the real stderr are pointed at that proxy too (and back after),
    so a log line never tears the bar."""
    handlers = [
        h
        for lg in (logging.getLogger(), *_named_loggers())
        for h in lg.handlers
        if isinstance(h, logging.StreamHandler) and h.stream is stderr
    ]
    for h in handlers:
        h.setStream(sys.stderr)
    try:
        yield
    finally:
        for h in handlers:
            h.setStream(stderr)


def _named_loggers() -> list[logging.Logger]:
    return [
        lg for lg in logging.Logger.manager.loggerDict.values() if isinstance(lg, logging.Logger)
    ]


def _nothing(*_ignored) -> None:
    return None
