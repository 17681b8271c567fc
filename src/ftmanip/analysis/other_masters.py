"""Run an SSP with other co-simulation masters -- fmpy's ``simulate_ssp``, libcosim (libcosimpy) and
Ecos (ecospy) -- and return their results in the ftmanip column convention of
:func:`ftmanip.master.simulate`: a structured array with ``time`` and ``component.variable`` columns
(every Real output of every component, in SSD order, plus ``extra`` variables), one row per
``output_interval`` with the row at ``t_k = start + k*h`` holding the values at t_k.

How each engine labels its samples, and what is converted here:

* fmpy ``simulate_ssp``: its row labelled ``t`` holds the outputs *after* the step to ``t + h``, and
  there is no start row.  Relabelled ``t + h`` (first row: start + output_interval).  It ignores the
  SSV bindings (a ParameterSet of full names is built from them), records only SSD connectors (all
  outputs are read here by wrapping its ``do_step``) and starts every input at 0.0.
* libcosim: the sample at step n is labelled ``n*h`` in integer ns (correct); step 0 holds the
  initial values.  It applies the SSV bindings itself.
* Ecos: ``get_real`` after ``init`` gives the initial values and after ``step(n)`` the values at the
  new time (correct); its clock is a float sum of steps, so labels are recomputed as start + k*h.
  Parameters are applied only with ``init(parameter_set=<SSV ParameterSet name>)``.  Connected
  outputs are read through the inputs they drive (see run_ecos).

All three step Jacobi-style (see docs/other-masters.md).  The engines are optional dependencies,
imported on first use; ``python -m ftmanip.analysis.other_masters`` prints the comparison with our master.
"""

from __future__ import annotations

import ctypes
import importlib
import os
import shutil
import sys
import tempfile
import time as _time
import zipfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ftmanip.core.validation import sampling
from ftmanip.core.results import Recorder
from ftmanip.systems.signals import SIGNALS


def _import(module: str, pip: str):
    try:
        return importlib.import_module(module)
    except (ImportError, OSError) as exc:
        raise ImportError(f"{module} is needed for this engine but cannot be imported ({exc}): "
                          f"pip install {pip}") from None


def ecospy():
    """Import ecospy; first loads libtbb.so.12 (from the ``tbb`` wheel, in <prefix>/lib) globally,
    since libecosc.so needs it and has no rpath."""
    if "ecospy" not in sys.modules:
        for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
            tbb = Path(prefix) / "lib" / "libtbb.so.12"
            if tbb.is_file():
                ctypes.CDLL(str(tbb), mode=ctypes.RTLD_GLOBAL)
                break
    return _import("ecospy", "ecospy tbb")


@contextmanager
def _one_cpu(enabled: bool = True):
    """Pin this thread (and the engine threads it starts) to one CPU: multithreaded engines running
    pythonfmu FMUs otherwise fight over the GIL (3-15x slower on 2 CPUs)."""
    if not enabled or not hasattr(os, "sched_setaffinity"):
        yield
        return
    old = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(old)})
    try:
        yield
    finally:
        os.sched_setaffinity(0, old)


@dataclass
class _Run:
    """What every engine needs: experiment, recorded variables (component -> names), parameters."""

    path: Path
    start: float
    h: float
    n: int              # steps
    every: int          # steps per output row
    record: dict        # component -> [Real variable names], SSD order
    parameters: dict    # component -> {name: (type, python value)} from the SSV bindings
    vrs: dict           # component -> [value references] of record[component]
    drives: dict        # (component, output) -> (component, input) it is connected to (first one)

    def table(self, first_row: bool = True) -> Recorder:
        cols = [f"{c}.{v}" for c, names in self.record.items() for v in names]
        return Recorder(self.n // self.every + first_row, cols)

    def label(self, k: int) -> float:
        return self.start + k * self.h


def _prepare(ssp, stop_time, step, output_interval, extra=()) -> _Run:
    """Experiment and variables as ftmanip.master.simulate would use them (same defaults)."""
    from ftmanip.master import load_ssp

    system = load_ssp(ssp)
    try:
        start = system.start_time
        stop = stop_time if stop_time is not None else system.stop_time
        h = step if step is not None else system.step
        if stop is None or h is None:
            raise ValueError(f"{ssp}: give stop_time and step (not in the SSP)")
        n, every = sampling(stop - start, h, output_interval, "stop_time - start_time")
        record = {name: [v.name for v in c.outputs if v.type == "Real"] for name, c in system.components.items()}
        for full in extra:
            comp, var = full.split(".", 1)
            c = system.components.get(comp)
            if c is None or var not in c.variables or c.variables[var].type != "Real":
                raise ValueError(f"extra variable {full!r}: not a Real variable of a component")
            record[comp].append(var)
        vrs = {c: [system.components[c].variables[v].vr for v in names] for c, names in record.items()}
        params = {name: dict(c.parameters) for name, c in system.components.items()}
        drives = {}
        for c in system.connections:
            drives.setdefault((c.src, c.src_var), (c.dst, c.dst_var))
        return _Run(Path(ssp), start, h, n, every, record, params, vrs, drives)
    finally:
        system.close()


def _recording_copy(run: _Run, dest: Path) -> Path:
    """A copy of the SSP whose components declare every recorded variable as an output connector
    (left unconnected): fmpy's simulate_ssp records connectors only, and reads each output
    connector after every step.  The parameters to read back are declared so too; only fmpy reads
    this copy."""
    from lxml import etree

    from ftmanip.build.ssp import NS

    with zipfile.ZipFile(run.path) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "SystemStructure.ssd":
                root = etree.fromstring(data)
                for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
                    conns = comp.find("ssd:Connectors", NS)
                    have = {c.get("name") for c in conns}
                    for name in run.record.get(comp.get("name"), ()):
                        if name not in have:
                            c = etree.SubElement(conns, f"{{{NS['ssd']}}}Connector", name=name, kind="output")
                            etree.SubElement(c, f"{{{NS['ssc']}}}Real")
                data = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
            zout.writestr(info, data)
    return dest


def run_fmpy_ssp(ssp, stop_time=None, step=None, output_interval=1e-3, extra=()):
    """fmpy.ssp.simulation.simulate_ssp (its public API) with the SSV bindings passed as its
    parameter set; rows relabelled t + h.  fmpy starts every input at 0.0 and records a row after
    each step, labelled with the step's start time."""
    sim = _import("fmpy.ssp.simulation", "fmpy")
    from fmpy.ssp.ssd import Parameter, ParameterSet

    run = _prepare(ssp, stop_time, step, output_interval, extra)
    # Full names "component.var"; typed values: fmpy's set_value turns the SSV string "false" into True.
    pset = ParameterSet(name="default", parameters=[
        Parameter(name=f"{c}.{p}", type=typ, value=val)
        for c, ps in run.parameters.items() for p, (typ, val) in ps.items()])
    with tempfile.TemporaryDirectory(prefix="ftmanip-fmpy-") as tmp:
        copy = _recording_copy(run, Path(tmp) / run.path.name)
        # stop half a step early: fmpy loops "while time < stop" with time += h (float overshoot)
        res = sim.simulate_ssp(str(copy), start_time=run.start, stop_time=run.label(run.n) - run.h / 2,
                               step_size=run.h, parameter_set=pset)
    if len(res) != run.n:
        raise RuntimeError(f"fmpy simulate_ssp returned {len(res)} rows, expected {run.n}")
    names = [f"{c}.{v}" for c, vs in run.record.items() for v in vs]  # fmpy names columns "component.connector"
    table = run.table(first_row=False)
    for k in range(run.every, run.n + 1, run.every):   # fmpy row k-1 (labelled t_{k-1}) is t_k
        row = res[k - 1]
        table.record(run.label(k), [float(row[n]) for n in names])
    return table.result()


def run_libcosim(ssp, stop_time=None, step=None, output_interval=1e-3, extra=(), pin=True):
    """libcosim (libcosimpy): CosimExecution.from_ssp_file; it applies the SSV bindings itself."""
    _import("libcosimpy", "libcosimpy")
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    run = _prepare(ssp, stop_time, step, output_interval, extra)
    h_ns = round(run.h * 1e9)
    if abs(h_ns - run.h * 1e9) > 1e-6:
        raise ValueError(f"step {run.h:g} s is not a whole number of nanoseconds (libcosim's time unit)")
    log_output_level(CosimLogLevel.WARNING)
    table = run.table()
    with _one_cpu(pin):
        ex = CosimExecution.from_ssp_file(str(run.path), step_size=h_ns)
        try:
            index = {s.name.decode(): s.index for s in ex.slave_infos()}
            last, first = CosimObserver.create_last_value(), CosimObserver.create_time_series(buffer_size=2)
            ex.add_observer(last)
            ex.add_observer(first)
            for c, vrs in run.vrs.items():
                for vr in vrs:
                    first.start_time_series(index[c], vr, CosimVariableType.REAL)
            ex.step(1)   # initializes; the last-value observer has nothing before, step 0 is in `first`
            table.record(run.label(0), [first.time_series_real_samples(index[c], vr, from_step=0, sample_count=2)[2][0]
                                        for c, vrs in run.vrs.items() for vr in vrs])
            done = 1
            for k in range(run.every, run.n + 1, run.every):
                if k > done:
                    ex.step(k - done)
                    done = k
                table.record(run.label(k), [x for c, vrs in run.vrs.items()
                                            for x in last.last_real_values(index[c], vrs)])
            t_ns = ex.status().current_time
        finally:
            del ex
    if t_ns != round(run.start * 1e9) + run.n * h_ns:
        raise RuntimeError(f"libcosim stopped at {t_ns} ns, expected {run.n} steps of {h_ns} ns")
    return table.result()


def run_ecos(ssp, stop_time=None, step=None, output_interval=1e-3, extra=(), parameter_set="default", pin=True):
    """Ecos (ecospy): EcosSimulation + init(parameter_set=...) (no set named -> no parameters applied)."""
    eco = ecospy()
    run = _prepare(ssp, stop_time, step, output_interval, extra)
    eco.EcosLib.set_log_level("warn")
    # A connected output is read from the input it drives: ecos transfers the connections right after
    # each step, so get_real("controller::u[1]") is re-evaluated at the new inputs (direct
    # feedthrough), not the command the plant received ("plant::u[1]", applied from t_k on).
    ids = ["::".join(run.drives.get((c, v), (c, v))) for c, names in run.record.items() for v in names]
    table = run.table()
    with _one_cpu(pin), _own_tmpdir():
        sim = eco.EcosSimulation(ssp_path=str(run.path), step_size=run.h)
        try:
            get = sim.get_real
            sim.init(run.start, parameter_set)
            table.record(run.label(0), [get(i) for i in ids])
            for k in range(run.every, run.n + 1, run.every):
                sim.step(run.every)
                table.record(run.label(k), [get(i) for i in ids])
            t_end = sim.get_time()
            sim.terminate()
        finally:
            sim.free()
    if abs(t_end - run.label(run.n)) > 1e-6 * run.h * run.n:
        raise RuntimeError(f"ecos stopped at t = {t_end}, expected {run.label(run.n)}")
    return table.result()


@contextmanager
def _own_tmpdir():
    """TMPDIR pointed at a folder removed afterwards: Ecos unpacks the SSP into an ``ecos_ssp_*``
    folder of the temp dir and leaves it there."""
    old = os.environ.get("TMPDIR")
    with tempfile.TemporaryDirectory(prefix="ftmanip-ecos-") as tmp:
        os.environ["TMPDIR"] = tmp
        try:
            yield tmp
        finally:
            if old is None:
                os.environ.pop("TMPDIR", None)
            else:
                os.environ["TMPDIR"] = old


RUNNERS = {"fmpy": run_fmpy_ssp, "libcosim": run_libcosim, "ecos": run_ecos}
# compare() rows: name -> (runner, keyword arguments)
VARIANTS = {"fmpy": (run_fmpy_ssp, {}),
            "libcosim": (run_libcosim, {}), "ecos": (run_ecos, {})}


def difference(a, b, signals=(SIGNALS.x, SIGNALS.v, SIGNALS.u)):
    """{signal: max |a - b|} over the rows with common times and the columns both have (signal =
    column prefix, e.g. "plant.x" covers plant.x[1..3])."""
    ta, tb = np.round(a["time"], 9), np.round(b["time"], 9)
    common, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    if not len(common):
        raise ValueError("no common times")
    out = {}
    for s in signals:
        cols = [c for c in a.dtype.names if c.startswith(s + "[") or c == s]
        cols = [c for c in cols if c in b.dtype.names]
        out[s] = max(float(np.max(np.abs(a[c][ia] - b[c][ib]))) for c in cols) if cols else float("nan")
    return out


def compare(ssp, stop_time=10.0, step=None, output_interval=1e-3, engines=tuple(VARIANTS), stream=sys.stdout):
    """Run our master (Gauss-Seidel and Jacobi) and each engine; print max |dx|, |dv|, |du| against
    both and the wall time of each run.  Returns {engine: (seconds, {ref: {signal: diff}})}."""
    with tempfile.TemporaryDirectory(prefix="ftmanip-compare-") as tmp:   # the same bytes for every run,
        copy = shutil.copy(ssp, Path(tmp) / Path(ssp).name)               # even if ssp/ is rebuilt meanwhile
        results = _compare(copy, stop_time, step, output_interval, engines, stream)
    return results


def _compare(ssp, stop_time, step, output_interval, engines, stream):
    from ftmanip.master import GAUSS_SEIDEL, JACOBI, simulate

    results, refs = {}, {}
    for algo in (GAUSS_SEIDEL, JACOBI):
        t = _time.perf_counter()
        refs[algo] = simulate(ssp, stop_time, step, output_interval, algorithm=algo)
        results[f"ftmanip {algo}"] = (_time.perf_counter() - t, None)
    for name in engines:
        t = _time.perf_counter()
        runner, kwargs = VARIANTS[name]
        r = runner(ssp, stop_time, step, output_interval, **kwargs)
        results[name] = (_time.perf_counter() - t, {algo: difference(r, ref) for algo, ref in refs.items()})
    sigs, short = (SIGNALS.x, SIGNALS.v, SIGNALS.u), {GAUSS_SEIDEL: "GS", JACOBI: "J"}
    print(f"{Path(ssp).name}: {stop_time:g} s, output every {output_interval:g} s; max abs(engine - ftmanip) "
          "of x, v, u (u: the command applied from t on)\n", file=stream)
    heads = [f"d{s.split('.')[1]} {short[a]}" for a in refs for s in sigs]
    print("| run | wall s | " + " | ".join(heads) + " |\n|" + "---|" * (2 + len(heads)), file=stream)
    for name, (sec, d) in results.items():
        cells = [f"{d[a][s]:.1e}" for a in refs for s in sigs] if d else [""] * len(heads)
        print(f"| {name} | {sec:.1f} | " + " | ".join(cells) + " |", file=stream)
    return results


def main(argv=None):
    import argparse

    from ftmanip.core import layout
    from ftmanip.build.project import build_all

    p = argparse.ArgumentParser(prog="python -m ftmanip.analysis.other_masters", description=compare.__doc__)
    p.add_argument("ssp", nargs="?", help="default: ssp/Manipulator_corrected.ssp (built if needed)")
    p.add_argument("--stop-time", type=float, default=10.0)
    p.add_argument("--step", type=float, default=None, help="default: the SSP's step")
    p.add_argument("--output-interval", type=float, default=1e-3)
    p.add_argument("--engines", default=",".join(VARIANTS), help=f"comma-separated subset of {','.join(VARIANTS)}")
    a = p.parse_args(argv)
    if a.ssp is None:
        list(build_all())
        a.ssp = layout.ssp_dir() / "Manipulator_corrected.ssp"
    compare(a.ssp, a.stop_time, a.step, a.output_interval, [e for e in a.engines.split(",") if e])


if __name__ == "__main__":
    main()
