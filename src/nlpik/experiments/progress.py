"""Progress of a run: a rich progress bar on a terminal, plain periodic lines otherwise.

Both show cases done of the total, the rate (cases/s of this session) and an ETA, and count
failures.  The bar is refreshed by the caller (no refresh thread), so worker processes are never
forked from a multi-threaded parent.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter


def _eta(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = round(seconds)
    return (
        f"{seconds // 3600}h{seconds // 60 % 60:02d}m"
        if seconds >= 3600
        else f"{seconds // 60}m{seconds % 60:02d}s"
        if seconds >= 60
        else f"{seconds}s"
    )


class Progress:
    """Counts cases; ``show`` picks a bar (TTY), lines (``every`` seconds) or nothing."""

    def __init__(
        self, total: int, done: int = 0, show: bool = True, stream=None, every: float = 10.0
    ) -> None:
        self.total, self.done0, self.done = total, done, done
        self.stream = stream or sys.stderr
        self.show, self.every = show, every
        self.status: Counter = Counter()
        self.t0 = time.monotonic()
        self._last_line = self.t0
        self._last_refresh = 0.0
        self._bar = None
        if show and getattr(self.stream, "isatty", lambda: False)():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
            from rich.progress import Progress as RichProgress

            self._bar = RichProgress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[rate]}"),
                TextColumn("ETA {task.fields[eta]}"),
                TimeElapsedColumn(),
                TextColumn("{task.fields[fails]}"),
                console=Console(file=self.stream),
                auto_refresh=False,
                transient=False,
            )
            self._task = self._bar.add_task(
                "cases", total=total, completed=done, rate="", eta="?", fails=""
            )
            self._bar.start()

    def rate(self) -> float:
        """Cases per second finished in this session."""
        dt = time.monotonic() - self.t0
        return (self.done - self.done0) / dt if dt > 0 else 0.0

    def eta(self) -> float:
        """Seconds left at the current rate."""
        r = self.rate()
        return (self.total - self.done) / r if r > 0 else float("inf")

    def _fails(self) -> str:
        bad = {k: v for k, v in self.status.items() if k in ("error", "timeout")}
        return ", ".join(f"{v} {k}" for k, v in sorted(bad.items()))

    def advance(self, status: str) -> None:
        """One case finished with ``status``."""
        self.done += 1
        self.status[status] += 1
        self.tick()

    def tick(self, force: bool = False) -> None:
        """Refresh the display (the bar at most 10 times a second, lines every ``every`` s)."""
        now = time.monotonic()
        if self._bar is not None:
            if force or now - self._last_refresh > 0.1:
                self._bar.update(
                    self._task,
                    completed=self.done,
                    rate=f"{self.rate():.1f} cases/s",
                    eta=_eta(self.eta()),
                    fails=self._fails(),
                )
                self._bar.refresh()
                self._last_refresh = now
        elif self.show and (force or now - self._last_line >= self.every):
            self._last_line = now
            pct = 100 * self.done / self.total if self.total else 100.0
            fails = self._fails()
            print(
                f"nlpik run: {self.done}/{self.total} cases ({pct:.0f}%), {self.rate():.1f} "
                f"cases/s, ETA {_eta(self.eta())}" + (f", {fails}" if fails else ""),
                file=self.stream,
                flush=True,
            )

    def close(self) -> None:
        """Final refresh; stop the bar."""
        self.tick(force=True)
        if self._bar is not None:
            self._bar.stop()
