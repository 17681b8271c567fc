"""Run an SSP with the ftmanip master: load (system.py), instantiate (adapters), step
(algorithm.py), record (recorder.py)."""

from __future__ import annotations

from pathlib import Path

from ftmanip.core.interrupt import Deferred, name as signal_name
from ftmanip.core.progress import Progress
from ftmanip.core.validation import check_recording, positive, sampling
from ftmanip.master.adapters import FMUError, slave_for
from ftmanip.master.algorithm import GAUSS_SEIDEL, FixedStepAlgorithm, dependency_order
from ftmanip.master.recorder import OutputRecorder
from ftmanip.master.system import load_ssp


_CHUNK = 1000  # points between progress updates (signals are checked at every point)


class RunStopped(Exception):
    """The run stopped early (FMU error or a signal); ``result`` holds the rows up to then (None
    before the first), ``signum`` the signal that stopped it (None for an FMU error)."""

    def __init__(self, message: str, result, signum: int | None = None):
        super().__init__(message)
        self.result = result
        self.signum = signum

    @property
    def interrupted(self) -> bool:
        return self.signum is not None


def simulate(ssp, stop_time=None, step=None, output_interval=None, algorithm=GAUSS_SEIDEL,
             progress=False, logging_on=True, replace=None, overrides=(), no_feedthrough=(), warn=None,
             provenance=None):
    """Co-simulate ``ssp``; returns a structured array (``time`` + ``component.variable``).

    stop_time and step default to the SSP's DefaultExperiment and OSP FixedStepAlgorithm step;
    output_interval to 1 ms (ftmanip.validation.sampling).  Raises SystemError_ for a bad SSP,
    ValueError for bad options or a run over the size limits, RunStopped on an FMU error or a
    stopping signal (SIGINT, SIGTERM, SIGHUP; with the results so far).  Signals only set a flag
    while the FMUs are loaded, instantiated and stepped (ftmanip.interrupt).

    Before it runs, the loaded system can be changed (ftmanip.master.overrides): ``replace``
    {component: FMU path}, ``overrides`` (Override list, applied in order after the SSP's
    bindings), ``no_feedthrough`` (component names).  ``warn(line)`` gets the warnings;
    ``provenance``, a dict, is filled with what ran."""
    with Deferred() as signals:
        system = load_ssp(ssp)
        try:
            result = run_system(system, stop_time, step, output_interval, algorithm, progress, logging_on, replace,
                                overrides, no_feedthrough, warn, provenance, signals)
        finally:
            system.close()
        _stopped_after(signals, result)  # during the teardown
        return result


def _stopped_after(signals, result):
    """RunStopped if a signal came after the last step (the run is stopped all the same)."""
    if signals.signum is not None:
        raise RunStopped(f"interrupted by {signal_name(signals.signum)} after the last step; results kept",
                         result, signals.signum)


def run_system(system, stop_time=None, step=None, output_interval=None, algorithm=GAUSS_SEIDEL,
               progress=False, logging_on=True, replace=None, overrides=(), no_feedthrough=(), warn=None,
               provenance=None, signals=None):
    """:func:`simulate` of a loaded system (``load_ssp``), which the changes edit in place: pass
    ``system.copy()`` to keep the loaded one (a sweep worker loads once and runs many).
    ``signals``: the ftmanip.interrupt.Deferred in effect (default: one for this run)."""
    if signals is None:
        with Deferred() as signals:
            return run_system(system, stop_time, step, output_interval, algorithm, progress, logging_on, replace,
                              overrides, no_feedthrough, warn, provenance, signals)
    from ftmanip.master import overrides as edits

    ssp = system.path
    slaves = {}
    rec = None

    def check_signal(t=None):
        if signals.signum is not None:
            when = "before the first step" if t is None else f"at t = {t:.6g} s"
            kept = "; results up to then kept" if rec is not None and rec.n else ""
            raise RunStopped(f"interrupted by {signal_name(signals.signum)} {when}{kept}",
                             rec.result() if rec is not None else None, signals.signum)

    try:
        for line in edits.edit(system, replace, overrides, no_feedthrough):
            (warn or _warn)(line)
        if provenance is not None:
            provenance.update(edits.provenance(system))
        t0 = system.start_time
        stop = stop_time if stop_time is not None else system.stop_time
        h = step if step is not None else system.step
        if stop is None:
            raise ValueError(f"{ssp}: no stop time (no DefaultExperiment stopTime): give --stop-time")
        if h is None:
            raise ValueError(f"{ssp}: no communication step in the SSP: give --step")
        positive("step", h)
        n, every = sampling(stop - t0, h, output_interval, "stop_time - start_time")
        if provenance is not None:
            provenance.update(start_time=t0, stop_time=stop, step=h, output_interval=every * h,
                              algorithm=algorithm)
        if algorithm == GAUSS_SEIDEL:
            dependency_order(system)  # an algebraic loop fails here, before any FMU is instantiated
        columns = sum(1 for c in system.components.values() for v in c.outputs if v.type == "Real")
        check_recording(n // every + 1, columns)
        for name, comp in system.components.items():
            check_signal()
            connected = {c.src_var for c in system.connections if c.src == name}
            slaves[name] = slave_for(comp, logging_on=logging_on, connected=connected)
        for s in slaves.values():
            check_signal()
            s.initialize(t0, stop)
        check_signal()
        algo = FixedStepAlgorithm(system, slaves, algorithm)
        rec = OutputRecorder(slaves, n // every + 1, every)
        bar = Progress(stop - t0, enabled=progress)
        t = t0
        try:
            k = 0
            while k < n:
                k = algo.run(k, min(k + _CHUNK, n), t0, h, every, rec, stop=signals.flag)
                bar(k * h)
                check_signal(t0 + k * h)
            t = t0 + n * h  # the last point: outputs only
            full = n % every == 0
            algo.communicate(t, full)
            if full:
                rec.observe(n, t)
        except FMUError as exc:
            raise RunStopped(f"stopped: {exc}", rec.result()) from None
        finally:
            bar.close()
        check_signal(t)
        result = rec.result()
    except FMUError as exc:
        raise RunStopped(f"stopped: {exc}", None) from None
    finally:
        for s in slaves.values():
            s.free()
    _stopped_after(signals, result)  # during the FMUs' teardown
    return result


def _warn(line: str):
    import warnings

    warnings.warn(line, RuntimeWarning, stacklevel=3)


def describe(ssp, replace=None, overrides=(), no_feedthrough=()) -> str:
    """The system of ``ssp`` after the same changes :func:`simulate` takes, as Markdown tables
    (ftmanip.master.overrides.describe), with the warnings first."""
    from ftmanip.master import overrides as edits

    system = load_ssp(ssp)
    try:
        notes = edits.edit(system, replace, overrides, no_feedthrough)
        return "\n".join([*(f"warning: {n}" for n in notes), *([""] if notes else []), edits.describe(system)])
    finally:
        system.close()


def default_ssp() -> Path:
    from ftmanip.core.layout import ssp_dir

    return ssp_dir() / "Manipulator_corrected.ssp"
