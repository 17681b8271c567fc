"""Progress lines on stderr, for the master (``ftmanip run``), the in-process reference
(``ftmanip reference``) and the sweep (``ftmanip sweep``).

Both write one line: redrawn in place on a terminal; the sweep's, which runs for minutes to hours,
also as plain lines every few seconds into a file or pipe (a log), the run's not at all there.
"""

from __future__ import annotations

import sys
import time


class Progress:
    """Simulated time out of ``total`` s, as a bar with the wall time (terminals only), redrawn at
    most every 0.25 s."""

    def __init__(self, total: float, enabled: bool = True, stream=None):
        stream = sys.stderr if stream is None else stream  # the current one (tests swap it)
        self.total = total
        self.enabled = enabled and stream is not None and stream.isatty()
        self.stream = stream
        self.t0 = time.perf_counter()
        self.last = self.t0

    def __call__(self, t: float):
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < 0.25:
            return
        self.last = now
        frac = min(t / self.total, 1.0) if self.total > 0 else 1.0
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r[{bar:<30}] {100 * frac:5.1f}%  t = {t:7.3f} s  {now - self.t0:6.1f} s wall")
        self.stream.flush()

    def close(self):
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


class SampleProgress:
    """Samples done out of ``total`` (``done`` of them from an earlier run), failures and the
    estimated time left; called with each finished row (failed unless its ``status`` is "ok")."""

    LOG_EVERY = 5.0  # s between lines into a file or pipe

    def __init__(self, total: int, done: int, stream=None):
        stream = sys.stderr if stream is None else stream
        self.total, self.done, self.failed, self.stream = total, done, 0, stream
        self.start, self.first, self.last = time.perf_counter(), done, 0.0
        self.tty = stream.isatty()

    def __call__(self, row):
        self.done += 1
        self.failed += row.get("status") != "ok"
        now = time.perf_counter()
        if not self.tty and now - self.last < self.LOG_EVERY and self.done < self.total:
            return
        self.last = now
        rate = (self.done - self.first) / max(now - self.start, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else float("inf")
        line = (f"{self.done}/{self.total} samples, {self.failed} failed, "
                f"{rate * 60:.1f} per minute, about {left:.0f} s left")
        self.stream.write(("\r" + line + " " * 8) if self.tty else line + "\n")
        self.stream.flush()

    def close(self):
        if self.tty:
            self.stream.write("\n")
