"""Reference closed-loop simulation in one process, with no FMI in between.

At every t_k = k h: the controller reads x(t_k) and the reference at t_k and returns u_k
(:meth:`FiniteTimeController.output`); the plant is integrated over [t_k, t_k + h] with u_k held;
the controller's states advance by h.  This is exactly the order the co-simulation master uses
(Gauss-Seidel, controller first), so both agree to rounding.
"""

from __future__ import annotations

import math
import sys
import time

from .controller import FiniteTimeController
from .plant import Plant
from .results import COLUMNS, Recorder
from .scenarios import Scenario
from .trajectory import Trajectory
from .validation import check_recording, positive, sampling


class Progress:
    """A one-line progress indication on stderr for runs longer than a second or two."""

    def __init__(self, total: float, enabled: bool = True, stream=sys.stderr):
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


def simulate(scenario: Scenario, stop_time: float | None = None, step: float | None = None,
             output_interval: float | None = None, progress: bool = False, c32_as_printed: bool = False,
             algorithm: str = "gauss-seidel"):
    """Run the closed loop; returns a structured array with ``time`` and results.COLUMNS.

    ``algorithm="jacobi"`` reproduces a Jacobi master: the plant gets the command the controller
    computed from the previous step's inputs (the FMU start values, zero, at t = 0).
    Raises :class:`Diverged` (carrying the rows so far) if a state becomes non-finite."""
    stop_time = scenario.stop_time if stop_time is None else positive("stop_time", stop_time)
    h = scenario.step if step is None else positive("step", step)
    n_steps, every = sampling(stop_time, h, output_interval)
    check_recording(n_steps // every + 1, len(COLUMNS))

    plant = Plant(scenario.plant, c32_as_printed=c32_as_printed)
    ctrl = FiniteTimeController(scenario.controller)
    traj = Trajectory(scenario.trajectory)
    rec = Recorder(n_steps // every + 1)
    bar = Progress(stop_time, enabled=progress)
    zero = (0.0, 0.0, 0.0)
    jacobi = algorithm == "jacobi"
    if algorithm not in ("gauss-seidel", "jacobi"):
        raise ValueError(f"algorithm = {algorithm!r} is not allowed: must be 'gauss-seidel' or 'jacobi'")
    held = [zero, zero, zero, zero]  # the controller's inputs as last set (Jacobi)
    t = 0.0
    try:
        for k in range(n_steps + 1):
            t = k * h
            # an FMU knows t_k as t_{k-1} + h (the end of its last doStep), not k h: use the
            # same float so that the co-simulation reproduces this loop bit for bit
            tf = t if k == 0 else (k - 1) * h + h
            x = plant.y[0:3]
            xd, vd, ad = traj.evaluate(tf)
            u = ctrl.output(tf, *held) if jacobi else ctrl.output(tf, x, xd, vd, ad)
            if k % every == 0:
                rec.record(t, x + plant.y[3:6] + plant.tau_d(tf) + xd + vd + ad + u + ctrl.tau
                           + ctrl.x_hat + ctrl.v_hat + ctrl.taud_hat + ctrl.s + ctrl.omega)
                bar(t)
            if k == n_steps:
                break
            if jacobi:
                held = [x, xd, vd, ad]
                u = list(u)
                ctrl.output(tf, x, xd, vd, ad)  # what the controller steps with
            plant.step(t, h, u, zero)
            ctrl.advance(h)
            if not math.isfinite(sum(plant.y)):
                raise FloatingPointError("the plant state became non-finite")
    except (ArithmeticError, ValueError) as exc:  # OverflowError, FloatingPointError, math domain
        raise Diverged(t, f"{type(exc).__name__}: {exc}", rec.result()) from None
    finally:
        bar.close()
    return rec.result()
