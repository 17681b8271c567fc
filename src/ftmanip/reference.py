"""Reference simulation of a system of ftmanip.systems in one process, with no FMI in between:
the models of its components (ftmanip.kinds) wired by its connections and stepped in the master's
dependency order (ftmanip.loop), so that ``ftmanip run`` reproduces it bit for bit.
"""

from __future__ import annotations

import sys
import time

from . import kinds, loop
from .results import Recorder
from .scenarios import Scenario
from .systems import SystemDescription, closed_loop
from .validation import check_recording, positive, sampling


class Progress:
    """A one-line progress indication on stderr for runs longer than a second or two."""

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


class Diverged(ArithmeticError):
    """The closed loop left the floating-point range; ``result`` holds the rows up to then."""

    def __init__(self, t: float, cause: str, result):
        super().__init__(f"the closed loop diverged at t = {t:.6g} s ({cause}); results up to then kept")
        self.t = t
        self.result = result


def _system(system) -> SystemDescription:
    return closed_loop(system) if isinstance(system, Scenario) else system


def signals(system) -> tuple:
    """(component, output) recorded by :func:`simulate` for ``system`` (a SystemDescription or a
    Scenario): every output of every component's kind (ftmanip.kinds), in component order."""
    return tuple((c.name, s.name) for c in _system(system).components for s in kinds.get(c.fmu).outputs)


def columns(system) -> tuple:
    """The columns :func:`simulate` records besides ``time``: ``component.output[j]``."""
    return loop.columns(_system(system))


def simulate(system, stop_time: float | None = None, step: float | None = None,
             output_interval: float | None = None, progress: bool = False, c32_as_printed: bool = False,
             algorithm: str = "gauss-seidel"):
    """Run ``system`` (a ftmanip.systems.SystemDescription, or a Scenario for its closed loop with
    the finite-time controller) in one process (:class:`ftmanip.loop.Loop`); returns a structured
    array with ``time`` and :func:`columns`.

    ``c32_as_printed``: E1's printed sign of C[3,2] in the plant and the controller's model.
    ``algorithm="jacobi"`` reproduces a Jacobi master: every component gets the outputs of the
    previous step (the FMU start values, zero, at t = 0).
    Raises :class:`Diverged` (carrying the rows so far) if a state becomes non-finite."""
    system = _system(system)
    stop_time = system.stop_time if stop_time is None else positive("stop_time", stop_time)
    h = system.step if step is None else positive("step", step)
    n_steps, every = sampling(stop_time, h, output_interval)
    cols = columns(system)
    check_recording(n_steps // every + 1, len(cols))
    lp = loop.Loop(system, algorithm, c32_as_printed=c32_as_printed)
    rec = Recorder(n_steps // every + 1, cols)
    bar = Progress(stop_time, enabled=progress)
    t = 0.0
    try:
        for k in range(n_steps + 1):
            t = k * h
            # an FMU knows t_k as t_{k-1} + h (the end of its last doStep), not k h: use the
            # same float so that the co-simulation reproduces this loop bit for bit
            tf = t if k == 0 else (k - 1) * h + h
            full = k % every == 0
            lp.point(tf, full)
            if not lp.finite():
                raise FloatingPointError("an output became non-finite")
            if full:
                rec.record(t, lp.row())
                bar(t)
            if k == n_steps:
                break
            lp.advance(t, h)
    except (ArithmeticError, ValueError) as exc:  # OverflowError, FloatingPointError, math domain
        raise Diverged(t, f"{type(exc).__name__}: {exc}", rec.result()) from None
    finally:
        bar.close()
    return rec.result()
