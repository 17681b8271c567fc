"""Run an SSP with the ftmanip master: load (system.py), step (algorithm.py), record
(recorder.py)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..reference import Progress, steps_between
from ..validation import positive
from .algorithm import GAUSS_SEIDEL, FixedStepAlgorithm, FMUError, Slave
from .recorder import OutputRecorder
from .system import SystemError_, load_ssp


class RunStopped(Exception):
    """The run stopped early (FMU error or Ctrl-C); ``result`` holds the rows up to then."""

    def __init__(self, message: str, result, interrupted: bool = False):
        super().__init__(message)
        self.result = result
        self.interrupted = interrupted


def simulate(ssp, stop_time=None, step=None, output_interval=1e-3, algorithm=GAUSS_SEIDEL,
             progress=False, logging_on=True):
    """Co-simulate ``ssp``; returns a structured array (``time`` + ``component.variable``).

    stop_time and step default to the SSP's DefaultExperiment and OSP FixedStepAlgorithm step.
    Raises SystemError_ for a bad SSP, ValueError for bad options, RunStopped on an FMU error or
    Ctrl-C (with the results so far)."""
    system = load_ssp(ssp)
    slaves = {}
    try:
        t0 = system.start_time
        stop = stop_time if stop_time is not None else system.stop_time
        h = step if step is not None else system.step
        if stop is None:
            raise ValueError(f"{ssp}: no stop time (no DefaultExperiment stopTime): give --stop-time")
        if h is None:
            raise ValueError(f"{ssp}: no communication step in the SSP: give --step")
        positive("step", h)
        n = steps_between(stop - t0, h, "stop_time - start_time")
        every = steps_between(max(output_interval, h), h)
        for name, comp in system.components.items():
            slaves[name] = Slave(comp, logging_on=logging_on)
        for s in slaves.values():
            s.initialize(t0, stop)
        algo = FixedStepAlgorithm(system, slaves, algorithm)
        rec = OutputRecorder(slaves, n // every + 1, every)
        bar = Progress(stop - t0, enabled=progress)
        t = t0
        try:
            communicate, advance, observe = algo.communicate, algo.step, rec.observe
            for k in range(n + 1):
                t = t0 + k * h
                communicate(t)
                observe(k, t)
                if k % 1000 == 0:
                    bar(t - t0)
                if k < n:
                    advance(t, h)
        except FMUError as exc:
            raise RunStopped(f"stopped: {exc}", rec.result()) from None
        except KeyboardInterrupt:
            raise RunStopped(f"interrupted at t = {t:.6g} s", rec.result(), interrupted=True) from None
        finally:
            bar.close()
        return rec.result()
    except FMUError as exc:
        raise RunStopped(f"stopped: {exc}", None) from None
    finally:
        for s in slaves.values():
            s.free()
        system.close()


def default_ssp() -> Path:
    from ..build import SSP_DIR

    return SSP_DIR / "Manipulator_corrected.ssp"


def run_cli(a):
    """``ftmanip run``: build what is missing, co-simulate, write CSV (and figures)."""
    from ..cli import CliError, _write

    if a.ssp is None:
        from ..build import build_all

        for path, built in build_all():
            if built:
                print(f"built {path}")
        ssp = default_ssp()
    else:
        ssp = Path(a.ssp)
    try:
        result = simulate(ssp, a.stop_time, a.step, a.output_interval, a.algorithm, progress=True)
    except SystemError_ as exc:
        raise CliError(str(exc)) from None
    except RunStopped as exc:
        if exc.result is not None and len(exc.result):
            _write(exc.result, a.output, None)
        raise CliError(str(exc)) from None
    _write(result, a.output, a.plot)
    if {"plant.x[1]", "trajectory.xd[1]"} <= set(result.dtype.names):
        from ..metrics import summarize

        s = summarize(result)
        print(f"Ta = {s.Ta} s, Tc = {s.Tc} s, Ttol = {s.Ttol} s; max |x - xd| on t >= 8.5 s: "
              + ", ".join(f"{e:.2e}" for e in s.tracking_max), file=sys.stdout)
