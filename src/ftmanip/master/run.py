"""Run an SSP with the ftmanip master: load (system.py), step (algorithm.py), record
(recorder.py)."""

from __future__ import annotations

import signal
import threading
from pathlib import Path

from ..reference import Progress, steps_between
from ..validation import positive
from .algorithm import GAUSS_SEIDEL, FixedStepAlgorithm, FMUError, Slave
from .recorder import OutputRecorder
from .system import load_ssp


_CHUNK = 1000  # points between progress updates and Ctrl-C checks


class RunStopped(Exception):
    """The run stopped early (FMU error or Ctrl-C); ``result`` holds the rows up to then."""

    def __init__(self, message: str, result, interrupted: bool = False):
        super().__init__(message)
        self.result = result
        self.interrupted = interrupted


class _Interrupt:
    """Ctrl-C sets a flag checked between communication steps, instead of raising
    KeyboardInterrupt inside an FMU's Python code (pythonfmu turns that into fmi2Fatal and frees
    the instance under the importer's feet)."""

    def __enter__(self):
        self.hit = False
        self._old = None
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame):
        self.hit = True

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
        return False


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
            connected = {c.src_var for c in system.connections if c.src == name}
            slaves[name] = Slave(comp, logging_on=logging_on, connected=connected)
        for s in slaves.values():
            s.initialize(t0, stop)
        algo = FixedStepAlgorithm(system, slaves, algorithm)
        rec = OutputRecorder(slaves, n // every + 1, every)
        bar = Progress(stop - t0, enabled=progress)
        t = t0
        with _Interrupt() as interrupt:
            try:
                k = 0
                while k < n:
                    stop = min(k + _CHUNK, n)
                    algo.run(k, stop, t0, h, every, rec)
                    k = stop
                    bar(k * h)
                    if interrupt.hit and k < n:
                        t = t0 + k * h
                        raise RunStopped(f"interrupted at t = {t:.6g} s; results up to then kept",
                                         rec.result(), interrupted=True)
                t = t0 + n * h  # the last point: outputs only
                full = n % every == 0
                algo.communicate(t, full)
                if full:
                    rec.observe(n, t)
            except FMUError as exc:
                raise RunStopped(f"stopped: {exc}", rec.result()) from None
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
