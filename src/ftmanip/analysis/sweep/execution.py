"""Running a sweep: its samples on a Dask cluster, one full co-simulation each by our master, the
rows into the table as they arrive (ftmanip.analysis.sweep.storage), resumable.

Each worker process unpacks an SSP once and runs its samples on copies of the loaded system.
"""

from __future__ import annotations

import time

from ftmanip.analysis.cluster import cluster
from ftmanip.core.progress import SampleProgress
from ftmanip.systems.signals import SIGNALS
from ftmanip.analysis.sweep.evaluation import evaluate
from ftmanip.analysis.sweep.sampling import samples
from ftmanip.analysis.sweep.spec import Spec, check_systems, system_name
from ftmanip.analysis.sweep.storage import build_ids, check_outputs, finished, inputs, write_table

# --- on the workers --------------------------------------------------------------------------------

_LOADED: dict = {}  # per worker process: SSP path -> the loaded (unpacked) system


def _system(ssp: str, tmpdir: str | None = None):
    system = _LOADED.get(ssp)
    if system is None:
        import atexit

        from ftmanip.master import load_ssp

        system = _LOADED[ssp] = load_ssp(ssp, tmpdir=tmpdir)
        atexit.register(system.close)
    return system


def release() -> int:
    """Close the systems this process loaded (their unpacked FMUs go); returns how many."""
    n = len(_LOADED)
    for s in _LOADED.values():
        s.close()
    _LOADED.clear()
    return n


def run_sample(sample: dict, ssp: str, stop_time, window, tolerance, tmpdir: str | None = None) -> dict:
    """One co-simulation and its metrics, as a flat row; a failure is a row with its reason.
    ``tmpdir``: where the worker unpacks the SSP (the local cluster's scratch folder, which the
    client removes even if the worker is killed)."""
    from ftmanip.master import Override, RunStopped, SystemError_
    from ftmanip.master.run import run_system

    row = {"system": system_name(ssp), "id": sample["id"], **{f"factor: {k}": v for k, v in sample["factors"].items()}}
    t0 = time.perf_counter()
    try:
        overrides = [Override(*k.split(".", 1), repr(v), "sweep") for k, v in sample["set"].items()]
        r = run_system(_system(ssp, tmpdir).copy(), stop_time, sample["step"], None, overrides=overrides, warn=lambda _: None)
    except (RunStopped, SystemError_, ValueError, ArithmeticError) as exc:
        row.update(status="failed", reason=" ".join(str(exc).split())[:500], wall_s=time.perf_counter() - t0)
        return row
    row.update(evaluate(r, window, tolerance, _controller_values(ssp, sample["set"])))
    row["wall_s"] = time.perf_counter() - t0
    return row


def _controller_values(ssp: str, settings: dict) -> dict:
    """beta0, beta1 and t_switch of the sample's controller (the SSP's, or the sample's override)."""
    c = _system(ssp).components.get(SIGNALS.controller)
    out = {}
    for name in ("beta0", "beta1", "t_switch"):
        key = SIGNALS.of(SIGNALS.controller, name)
        if key in settings:
            out[name] = float(settings[key])
        elif c is not None and name in c.parameters:
            out[name] = float(c.parameters[name][1])
    return out


# --- on the client ---------------------------------------------------------------------------------

def sweep(spec: Spec, output, workers: int | None = None, scheduler: str | None = None, csv: bool = False,
          progress: bool = True, flush_every: float = 10.0, security=None) -> list:
    """Run every sample of ``spec`` not already in ``output``; returns all rows.  KeyboardInterrupt
    (and the stopping signals, as ftmanip.core.interrupt raises them) keep the finished rows.

    Everything is checked first (the outputs, the spec against its SSPs, a table to resume).
    Without ``scheduler`` the samples run on a local cluster that admits only this user
    (ftmanip.analysis.cluster.local_cluster); ``security`` (a ``distributed.Security``) is for a scheduler that
    uses TLS.  A scheduler and its workers can run code in this process: use trusted ones only."""
    check_outputs(spec, output, csv)
    base = check_systems(spec)
    sources = inputs(spec, build_ids)
    rows = finished(output, spec, sources)
    first = system_name(spec.systems[0])
    done = {(r.get("system") or first, r["id"]) for r in rows}  # tables from before ``systems``: one system
    every = samples(spec, base)
    todo = [(s, str(p)) for p in spec.systems for s in every if (system_name(p), s["id"]) not in done]
    bar = SampleProgress(len(done) + len(todo), len(done)) if progress else None
    if not todo:
        write_table(rows, output, spec, csv, sources)
        return rows
    with cluster(workers, scheduler, security, release) as (client, scratch):
        futures = client.map(run_sample, [s for s, _ in todo], [p for _, p in todo], stop_time=spec.stop_time,
                             window=spec.window, tolerance=spec.tolerance, tmpdir=scratch, pure=False)
        last = time.perf_counter()
        from dask.distributed import wait

        from ftmanip.core.interrupt import Deferred

        pending = set(futures)
        try:
            # a signal raised inside Dask's blocking calls can leave its event loop logging a
            # traceback: signals set a flag here, taken between short waits
            with Deferred() as stop:
                while pending and stop.signum is None:
                    try:
                        done, pending = wait(pending, timeout=0.25, return_when="FIRST_COMPLETED")
                    except TimeoutError:
                        continue
                    for fut in done:
                        row = fut.result()
                        rows.append(row)
                        if bar:
                            bar(row)
                    if time.perf_counter() - last > flush_every:
                        write_table(rows, output, spec, csv, sources)
                        last = time.perf_counter()
            stop.raise_pending()
        finally:
            with Deferred():  # every finished row, also when interrupted (a second signal waits)
                write_table(rows, output, spec, csv, sources)
            if bar:
                bar.close()
    return rows
