"""Reference simulation of a system of ftmanip.systems.catalogue in one process, with no FMI in between:
the models of its components (ftmanip.models.kind) wired by its connections and stepped in the master's
dependency order (ftmanip.systems.loop), so that ``ftmanip run`` reproduces it bit for bit.
"""

from __future__ import annotations

from ftmanip.systems import loop
from ftmanip.core.progress import Progress
from ftmanip.core.results import Recorder
from ftmanip.systems.scenarios import Scenario
from ftmanip.systems.description import SystemDescription, closed_loop
from ftmanip.core.validation import check_recording, positive, sampling


class Diverged(ArithmeticError):
    """The closed loop left the floating-point range; ``result`` holds the rows up to then."""

    def __init__(self, t: float, cause: str, result):
        super().__init__(f"the closed loop diverged at t = {t:.6g} s ({cause}); results up to then kept")
        self.t = t
        self.result = result


def _system(system) -> SystemDescription:
    return closed_loop(system) if isinstance(system, Scenario) else system


def outputs(system) -> tuple:
    """(component, output) recorded by :func:`simulate` for ``system`` (a SystemDescription or a
    Scenario): every output of every component's kind (ftmanip.models.kind), in component order."""
    return tuple((c.name, s.name) for c in _system(system).components for s in c.kind.outputs)


def columns(system) -> tuple:
    """The columns :func:`simulate` records besides ``time``: ``component.output[j]``."""
    return loop.columns(_system(system))


def simulate(system, stop_time: float | None = None, step: float | None = None,
             output_interval: float | None = None, progress: bool = False, c32_as_printed: bool = False,
             algorithm: str = "gauss-seidel"):
    """Run ``system`` (a ftmanip.systems.description.SystemDescription, or a Scenario for its closed loop with
    the finite-time controller) in one process (:class:`ftmanip.systems.loop.Loop`); returns a structured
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
