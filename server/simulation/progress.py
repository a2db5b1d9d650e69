"""A one-line progress bar: configurations done, time elapsed and an estimate of time remaining."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TextIO


def format_duration(seconds: float) -> str:
    """``m:ss`` (or ``h:mm:ss``) for a number of seconds."""
    whole = max(0, round(seconds))
    hours, rest = divmod(whole, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


class ProgressBar:
    """Draws ``label [#####-----] done/total configurations  elapsed m:ss  remaining m:ss``.

    On a terminal the line is redrawn in place; otherwise (a log file, a pipe) a line is written
    each time another tenth of the work is done, so logs stay short.
    """

    def __init__(
        self,
        total: int,
        stream: TextIO,
        *,
        label: str,
        width: int = 30,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = total
        self.stream = stream
        self.label = label
        self.width = width
        self.clock = clock
        self.started = clock()
        self.interactive = stream.isatty()
        self._last_tenth = -1

    def line(self, done: int) -> str:
        """The bar's text after ``done`` configurations."""
        elapsed = self.clock() - self.started
        filled = self.width * done // self.total if self.total else self.width
        remaining = elapsed / done * (self.total - done) if done else None
        eta = format_duration(remaining) if remaining is not None else "?"
        return (
            f"{self.label} [{'#' * filled}{'-' * (self.width - filled)}] {done}/{self.total} configurations"
            f"  elapsed {format_duration(elapsed)}  remaining {eta}"
        )

    def update(self, done: int) -> None:
        """Show that ``done`` configurations are finished."""
        if self.interactive:
            self.stream.write("\r" + self.line(done))
            if done >= self.total:
                self.stream.write("\n")
        else:
            tenth = 10 * done // self.total if self.total else 10
            if tenth == self._last_tenth:
                return
            self._last_tenth = tenth
            self.stream.write(self.line(done) + "\n")
        self.stream.flush()
