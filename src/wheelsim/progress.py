"""Progress of long work: a bar on a terminal, a plain line now and then otherwise, nothing when quiet.

The library reports, the application decides how it is shown. Code doing long work opens a
task and advances it::

    with progress.task("bat tuning", total=n_iterations, unit="generation") as t:
        for _ in range(n_iterations):
            ...
            t.update()

Nothing is shown unless a :class:`Reporter` is active (``with progress.use(Reporter("auto")):``),
which the command line does; a library caller sees no output and pays one context-variable
lookup per task. :func:`simulation` is the task the engine opens around each
:meth:`~wheelsim.sim.Simulator.run`: it counts plant steps of every run, and when it ends it
advances the innermost open task that counts simulations (a scenario run, a sweep point).

Modes: ``"bar"`` draws tqdm bars (rate and time left when the total is known) on a terminal;
``"lines"`` prints one line per task every ``interval`` seconds and one when it ends, for logs
and pipes (``| cat``); ``"off"`` shows nothing. ``"auto"`` is ``"bar"`` when the stream is a
terminal, else ``"lines"``.
"""

from __future__ import annotations

import contextlib
import contextvars
import sys
import time
from collections.abc import Iterator
from typing import IO, Any

__all__ = ["Reporter", "Task", "use", "task", "simulation", "active"]

_ACTIVE: contextvars.ContextVar[Reporter | None] = contextvars.ContextVar("wheelsim_progress", default=None)


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f} s"
    minutes, sec = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes} min {sec:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


class Task:
    """One piece of work being counted; use as a context manager, advance with :meth:`update`.

    ``total`` (optional) gives the rate a goal, so a bar shows the time left. ``counts_simulations``
    makes the task advance by one each time a :func:`simulation` inside it ends.
    """

    def __init__(self, reporter: Reporter | None, desc: str, total: float | None = None, unit: str = "it",
                 leave: bool = True, counts_simulations: bool = False) -> None:
        self.reporter = reporter
        self.desc = desc
        self.total = total
        self.unit = unit
        self.leave = leave
        self.counts_simulations = counts_simulations
        self.n = 0.0
        self.note = ""
        self.start = time.monotonic()
        self._last_line = self.start
        self._bar: Any = None
        if reporter is not None and reporter.mode == "bar":
            from tqdm import tqdm  # only an application showing progress needs it

            self._bar = tqdm(total=total, desc=desc, unit=unit if total else f" {unit}",  # "3 simulation", not "3simulation"
                             leave=leave, file=reporter.stream,
                             dynamic_ncols=True, delay=0.0 if leave else 0.5, unit_scale=unit == "step",
                             position=len(reporter.stack))

    def update(self, n: float = 1) -> None:
        """Count ``n`` more units of work done."""
        self.n += n
        if self.reporter is None:
            return
        if self._bar is not None:
            self._bar.update(n)
            return
        now = time.monotonic()
        if now - self._last_line >= self.reporter.interval:
            self._last_line = now
            self.reporter.write(self._line(now))

    def status(self, text: str) -> None:
        """Show ``text`` beside the count (a bar's postfix; in line mode, at the end of the next line)."""
        self.note = text
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def _line(self, now: float, done: bool = False) -> str:
        elapsed = now - self.start
        count = f"{self.n:g}/{self.total:g}" if self.total else f"{self.n:g}"
        text = f"{self.desc}: {count} {self.unit}{'s' if self.n != 1 and not self.unit.endswith('s') else ''}"
        if self.note:
            text += f" [{self.note}]"
        if done:
            return f"{text} in {_duration(elapsed)}"
        if elapsed > 0 and self.n > 0:
            rate = self.n / elapsed
            text += f", {rate:.3g}/s"
            if self.total:
                text += f", about {_duration((self.total - self.n) / rate)} left"
        return f"{text} ({_duration(elapsed)} so far)"

    def close(self, failed: bool = False) -> None:
        """End the task: the bar is closed, a line-mode task says it is done (unless it ``failed``)."""
        if self.reporter is None:
            return
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.leave and not failed and (self._last_line > self.start or time.monotonic() - self.start >= 1.0):
            self.reporter.write(self._line(time.monotonic(), done=True))
        self.reporter._pop(self)
        self.reporter = None

    def __enter__(self) -> Task:
        return self

    def __exit__(self, kind, value, tb) -> None:
        self.close(failed=kind is not None)


class Reporter:
    """How progress is shown: ``"bar"``, ``"lines"``, ``"off"`` or ``"auto"`` (see the module docstring).

    Parameters
    ----------
    mode
        One of the four modes.
    stream
        Where progress is written (default ``sys.stderr``, so ``| head`` on stdout never sees it).
    interval
        Seconds between two lines of one task in ``"lines"`` mode.
    """

    def __init__(self, mode: str = "auto", stream: IO[str] | None = None, interval: float = 5.0) -> None:
        if mode not in ("auto", "bar", "lines", "off"):
            raise ValueError(f"mode must be auto, bar, lines or off, got {mode!r}")
        self.stream = stream if stream is not None else sys.stderr
        if mode == "auto":
            isatty = getattr(self.stream, "isatty", None)
            mode = "bar" if isatty is not None and isatty() else "lines"
        self.mode = mode
        self.interval = float(interval)
        self.stack: list[Task] = []

    def write(self, line: str) -> None:
        try:
            print(line, file=self.stream, flush=True)
        except (BrokenPipeError, ValueError):  # a closed stream: progress is never worth an error
            pass

    def task(self, desc: str, total: float | None = None, unit: str = "it", leave: bool = True,
             counts_simulations: bool = False) -> Task:
        if self.mode == "off":
            return Task(None, desc, total, unit, leave, counts_simulations)
        t = Task(self, desc, total, unit, leave, counts_simulations)
        self.stack.append(t)
        return t

    def _pop(self, t: Task) -> None:
        if t in self.stack:
            self.stack.remove(t)


def active() -> Reporter | None:
    """The reporter in use here, or None."""
    return _ACTIVE.get()


@contextlib.contextmanager
def use(reporter: Reporter | None) -> Iterator[Reporter | None]:
    """Show the progress of the work inside the ``with`` block through ``reporter``."""
    token = _ACTIVE.set(reporter)
    try:
        yield reporter
    finally:
        for t in list(reporter.stack if reporter is not None else []):
            t.close(failed=True)
        _ACTIVE.reset(token)


def task(desc: str, total: float | None = None, unit: str = "it", leave: bool = True,
         counts_simulations: bool = False) -> Task:
    """A task of the active reporter (a silent one when none is active)."""
    reporter = _ACTIVE.get()
    if reporter is None:
        return Task(None, desc, total, unit, leave, counts_simulations)
    return reporter.task(desc, total, unit, leave, counts_simulations)


class _Simulation(Task):
    """The engine's task: plant steps of every run; its end counts one simulation upward."""

    def close(self, failed: bool = False) -> None:
        reporter = self.reporter
        super().close(failed)
        if reporter is not None and not failed:
            for outer in reversed(reporter.stack):
                if outer.counts_simulations:
                    outer.update(1)
                    break


def simulation(batch: int, n_steps: int) -> Task:
    """The task around one :meth:`~wheelsim.sim.Simulator.run` of ``batch`` runs of ``n_steps`` steps."""
    reporter = _ACTIVE.get()
    desc = f"simulating {batch} run{'s' if batch != 1 else ''} x {n_steps} steps"
    if reporter is None or reporter.mode == "off":
        return Task(None, desc)
    t = _Simulation(reporter, desc, total=batch * n_steps, unit="step", leave=False)
    reporter.stack.append(t)
    return t
