"""Progress of a long task on stderr: a bar with an ETA on a terminal, one line per finished step otherwise.

A task has ``total`` units of work (steps of an integration, runs, charts, rounds of a
loop). Its owner reports work with two calls:

- :meth:`Progress.update` ``(done)``: units done so far (within a step too); on a terminal
  it redraws the bar (at most every ``refresh`` seconds), elsewhere it prints nothing;
- :meth:`Progress.advance` ``(units, note)``: a step of the task finished; on a terminal
  it redraws the bar, elsewhere it prints one line (what finished, elapsed time, ETA).

:meth:`Progress.close` ends the task with one line saying how long it took (unless the line of its
last step, off a terminal, already did). A disabled
``Progress`` (``enabled=False``, the ``--quiet`` of the command line) prints nothing, so
callers never test a flag themselves. The ETA extrapolates the mean rate so far:
``elapsed * (total - done) / done``.

Usage::

    with Progress("simulating the paper's runs", total=9, enabled=not quiet) as bar:
        for run in runs:
            simulate(run)
            bar.advance(note=run.name)
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from controllers.validation import InvalidParameterError

__all__ = ["Progress", "duration"]

BAR_WIDTH = 24


def duration(seconds: float) -> str:
    """``"42 s"``, ``"3 min 05 s"``: a duration for people."""
    seconds = max(0.0, float(seconds))
    if seconds < 60:
        return f"{seconds:.0f} s" if seconds >= 10 else f"{seconds:.1f} s"
    minutes, rest = divmod(round(seconds), 60)
    return f"{minutes} min {rest:02d} s"


class Progress:
    """The progress of one task of ``total`` units (see the module docstring).

    **Arguments:**

    - ``label``: what the task does, e.g. ``"simulating the paper's runs"``;
    - ``total``: the units of work of the whole task (> 0);
    - ``enabled``: ``False`` prints nothing at all;
    - ``stream``: where to write (default ``sys.stderr``);
    - ``interactive``: draw a bar (default: when ``stream`` is a terminal);
    - ``refresh``: the least interval between two redraws of the bar, in seconds;
    - ``summary``: :meth:`close` prints the task's duration (``False``: a terminal's bar is only erased);
    - ``estimate``: show an ETA (``False`` when ``total`` is only a bound, e.g. a maximum number of rounds);
    - ``clock``: a monotonic clock in seconds (tests pass a fake one).
    """

    def __init__(
        self,
        label: str,
        total: float,
        *,
        enabled: bool = True,
        stream: TextIO | None = None,
        interactive: bool | None = None,
        refresh: float = 0.5,
        summary: bool = True,
        estimate: bool = True,
        clock=time.monotonic,
    ):
        if not total > 0:
            raise InvalidParameterError(f"`total` must be positive, got {total!r}.")
        self.label, self.total, self.enabled = label, float(total), bool(enabled)
        self.stream = sys.stderr if stream is None else stream
        if interactive is None:
            interactive = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interactive, self.refresh, self.summary, self.clock = interactive, refresh, summary, clock
        self.estimate = estimate
        self.done, self._finished, self.start, self._drawn, self._closed = 0.0, 0.0, clock(), None, False
        self._ended = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def elapsed(self) -> float:
        return self.clock() - self.start

    def eta(self) -> float | None:
        """Seconds left at the mean rate so far, or ``None`` before any work is done (or without ``estimate``)."""
        if self.done <= 0 or not self.estimate:
            return None
        return self.elapsed * max(self.total - self.done, 0.0) / self.done

    def update(self, done: float) -> None:
        """``done`` units of the task are done (a terminal's bar moves; no line elsewhere)."""
        self.done = min(max(float(done), 0.0), self.total)
        now = self.clock()
        if self.enabled and self.interactive and (self._drawn is None or now - self._drawn >= self.refresh):
            self._draw(now)

    def advance(self, units: float = 1, note: str = "") -> None:
        """A step of ``units`` units finished; ``note`` says which (printed with it). The work done is then
        the sum of the finished steps, whatever :meth:`update` said within them."""
        self._finished += float(units)
        self.done = min(self._finished, self.total)
        if not self.enabled:
            return
        if self.interactive:
            self._draw(self.clock(), note)
            return
        eta = self.eta()
        left = f", about {duration(eta)} left" if eta is not None and self.done < self.total else ""
        self._write(f"{self.label}: {self._count()}{f' ({note})' if note else ''}, {duration(self.elapsed)}{left}\n")
        self._ended = self.done >= self.total  # that line said all there is to say

    def close(self, note: str = "") -> None:
        """End the task: one line with its duration (and ``note``). A second call does nothing."""
        if self._closed:
            return
        self._closed = True
        if not self.enabled:
            return
        clear = "\r\033[K" if self.interactive and self._drawn is not None else ""
        if self.summary and not (self._ended and not note):
            self._write(f"{clear}{self.label}: done in {duration(self.elapsed)}{f' ({note})' if note else ''}\n")
        elif clear:
            self._write(clear)

    def _count(self) -> str:
        if self.total.is_integer() and self.done.is_integer():
            return f"{int(self.done)}/{int(self.total)}"
        return f"{100 * self.done / self.total:.0f}%"

    def _draw(self, now: float, note: str = "") -> None:
        filled = int(BAR_WIDTH * self.done / self.total)
        eta = self.eta()
        left = f"ETA {duration(eta)}" if eta is not None else "ETA --" if self.estimate else ""
        bar = "#" * filled + "-" * (BAR_WIDTH - filled)
        note = f" ({note})" if note else ""
        self._write(f"\r\033[K{self.label} [{bar}] {100 * self.done / self.total:3.0f}% {left}{note}")
        self._drawn = now

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()
