"""Robustness at scale: ``ftmanip sweep SPEC --output OUT.parquet``.

A sample is a set of overrides (ftmanip.master.overrides) of an SSP's parameters, and each
sample is a full co-simulation of the FMUs by our master, run on a Dask cluster: a
``dask.distributed.LocalCluster`` of worker processes (one per core) by default, or the scheduler
at ``--scheduler ADDRESS``.  Each worker unpacks the SSP once and runs its samples on copies of the
loaded system.  One row per sample (metrics, or the reason it failed) goes into a Parquet table
(pyarrow) with the spec and the FMUs' build ids as metadata, written atomically as rows arrive; a
rerun with the same output skips the finished samples.

The spec is a small TOML file::

    ssp = "ssp/Manipulator_corrected.ssp"   # default: the corrected system
    samples = 50                            # random draws (per grid point); default 1
    seed = 1
    stop_time = 10.0                        # default: the SSP's
    window = [8.5, 10.0]                    # tracking-error window (default [8.5, stop_time])
    tolerance = 1e-2                        # success: max |x - xd| on the window <= tolerance

    [[factor]]                              # one column per factor
    name = "plant masses"                   # default: the first variable
    variables = ["plant.m1", "plant.m2", "plant.m3"]   # one draw, applied to each
    uniform = [0.9, 1.1]                    # or normal = [mean, sd], or grid = [v1, v2, ...]
    relative = true                         # multiply the SSP's value (else: the value itself)

``step`` as a variable is the communication step.  Grid factors span a cartesian product; the
random factors are drawn ``samples`` times per grid point, from a generator seeded by the seed and
the grid point and the draw, so every sample is reproducible on its own, and a rerun with more
draws adds samples to the same sweep.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import logging
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

KINDS = ("grid", "uniform", "normal")
COMMAND_FROM = 0.25  # s: command statistics after the start-up hold of (16)


@dataclass(frozen=True)
class Factor:
    label: str
    variables: tuple
    kind: str
    values: tuple
    relative: bool = False


@dataclass(frozen=True)
class Spec:
    ssp: Path
    factors: tuple
    samples: int = 1
    seed: int = 0
    stop_time: float | None = None
    window: tuple | None = None
    tolerance: float = 1e-2
    text: str = field(default="", repr=False)

    @property
    def digest(self) -> str:
        """What identifies the sweep: everything but the number of draws (a rerun with more draws
        extends the same sweep)."""
        what = [str(self.ssp), [vars(f) for f in self.factors], self.seed, self.stop_time, self.window, self.tolerance]
        return hashlib.sha256(json.dumps(what, default=str).encode()).hexdigest()[:16]


def _toml(text: str) -> dict:
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    return tomllib.loads(text)


def load_spec(path, samples: int | None = None, stop_time: float | None = None, root: Path | None = None) -> Spec:
    """Read and check a spec; ``samples``/``stop_time`` override it.  ValueError with one line
    naming the key."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    text = path.read_text()
    try:
        d = _toml(text)
    except Exception as exc:  # tomllib.TOMLDecodeError
        raise ValueError(f"{path}: not valid TOML ({exc})") from None
    where = f"{path}"
    known = {"ssp", "samples", "seed", "stop_time", "window", "tolerance", "factor"}
    unknown = set(d) - known
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}; known: {', '.join(sorted(known))}")
    from . import layout

    ssp = Path(d.get("ssp", "ssp/Manipulator_corrected.ssp"))
    if not ssp.is_absolute():
        ssp = (root or layout.root()) / ssp
    factors = []
    for i, f in enumerate(d.get("factor", []), 1):
        fw = f"{where}: factor {i}"
        extra = set(f) - {"name", "variable", "variables", "relative", *KINDS}
        if extra:
            raise ValueError(f"{fw}: unknown key(s) {', '.join(sorted(extra))}")
        variables = f.get("variables") or ([f["variable"]] if "variable" in f else None)
        if not variables or not all(isinstance(v, str) and ("." in v or v == "step") for v in variables):
            raise ValueError(f"{fw}: give variable = \"component.variable\" (or variables = [...], or \"step\")")
        kinds = [k for k in KINDS if k in f]
        if len(kinds) != 1:
            raise ValueError(f"{fw}: give exactly one of {', '.join(KINDS)}")
        values = tuple(float(v) for v in f[kinds[0]])
        if kinds[0] in ("uniform", "normal") and len(values) != 2:
            raise ValueError(f"{fw}: {kinds[0]} takes two numbers")
        if not values or not all(math.isfinite(v) for v in values):
            raise ValueError(f"{fw}: {kinds[0]} needs finite numbers")
        if kinds[0] == "uniform" and not values[0] < values[1]:
            raise ValueError(f"{fw}: uniform = [low, high] needs low < high")
        factors.append(Factor(str(f.get("name", variables[0])), tuple(variables), kinds[0], values,
                              bool(f.get("relative", False))))
    if len({f.label for f in factors}) != len(factors):
        raise ValueError(f"{where}: two factors have the same name")
    n = int(samples if samples is not None else d.get("samples", 1))
    if n < 1:
        raise ValueError(f"{where}: samples = {n} is out of range: must be >= 1")
    st = stop_time if stop_time is not None else d.get("stop_time")
    window = d.get("window")
    return Spec(ssp, tuple(factors), n, int(d.get("seed", 0)), None if st is None else float(st),
                None if window is None else (float(window[0]), float(window[1])), float(d.get("tolerance", 1e-2)),
                text)


def base_values(spec) -> dict:
    """The SSP's value of every variable a relative factor scales ({"comp.var": value})."""
    from .master import load_ssp

    wanted = {v for f in spec.factors if f.relative for v in f.variables}
    if not wanted:
        return {}
    system = load_ssp(spec.ssp)
    try:
        out = {}
        for v in wanted:
            if v == "step":
                out[v] = system.step
                continue
            comp, _, name = v.partition(".")
            c = system.components.get(comp)
            if c is None or name not in c.variables:
                raise ValueError(f"factor variable {v}: not a variable of the system")
            out[v] = c.parameters[name][1] if name in c.parameters else float(c.variables[name].start)
        return out
    finally:
        system.close()


def samples(spec, base: dict | None = None) -> list[dict]:
    """Every sample: {"id", "factors": {label: value}, "set": {"comp.var": value}, "step"}."""
    base = base_values(spec) if base is None else base
    grid = [f for f in spec.factors if f.kind == "grid"]
    random = [f for f in spec.factors if f.kind != "grid"]
    out = []
    points = list(itertools.product(*[f.values for f in grid])) or [()]
    # id = point + n_points draw: the samples of a sweep with fewer draws keep their ids and values
    for draw in range(spec.samples if random else 1):
        for p, point in enumerate(points):
            i = p + len(points) * draw
            rng = np.random.default_rng([spec.seed, p, draw])
            values = dict(zip((f.label for f in grid), point))
            for f in random:
                a, b = f.values
                values[f.label] = float(rng.uniform(a, b) if f.kind == "uniform" else rng.normal(a, b))
            settings, step = {}, None
            for f in spec.factors:
                for v in f.variables:
                    x = values[f.label] * base[v] if f.relative else values[f.label]
                    if v == "step":
                        step = x
                    else:
                        settings[v] = x
            out.append({"id": i, "factors": values, "set": settings, "step": step})
    return out


# --- on the workers --------------------------------------------------------------------------------

_LOADED: dict = {}  # per worker process: SSP path -> the loaded (unpacked) system


def _system(ssp: str):
    system = _LOADED.get(ssp)
    if system is None:
        import atexit

        from .master import load_ssp

        system = _LOADED[ssp] = load_ssp(ssp)
        atexit.register(system.close)
    return system


def release() -> int:
    """Close the systems this process loaded (their unpacked FMUs go); returns how many."""
    n = len(_LOADED)
    for s in _LOADED.values():
        s.close()
    _LOADED.clear()
    return n


def run_sample(sample: dict, ssp: str, stop_time, window, tolerance) -> dict:
    """One co-simulation and its metrics, as a flat row; a failure is a row with its reason."""
    from . import metrics
    from .master import Override, RunStopped, SystemError_
    from .master.run import run_system

    row = {"id": sample["id"], **{f"factor: {k}": v for k, v in sample["factors"].items()}}
    t0 = time.perf_counter()
    try:
        overrides = [Override(*k.split(".", 1), repr(v), "sweep") for k, v in sample["set"].items()]
        r = run_system(_system(ssp).copy(), stop_time, sample["step"], None, overrides=overrides, warn=lambda _: None)
    except (RunStopped, SystemError_, ValueError, ArithmeticError) as exc:
        row.update(status="failed", reason=" ".join(str(exc).split())[:500], wall_s=time.perf_counter() - t0)
        return row
    t = r["time"]
    lo, hi = window if window else (min(8.5, float(t[-1])), float(t[-1]))
    e = metrics.errors(r)
    m = (t >= lo) & (t <= hi)
    track = e["tracking"][m].max(axis=0)
    finite = bool(np.all(np.isfinite(track)))
    row.update(status="ok" if finite else "failed", reason="" if finite else "non-finite tracking error",
               tracking_max=float(track.max()), success=bool(finite and track.max() <= tolerance))
    for j in range(3):
        row[f"tracking_max[{j + 1}]"] = float(track[j])
    for name, key in (("Ttol", "tracking"), ("Tc", "velocity"), ("Ta", "disturbance")):
        thr = metrics.THRESHOLDS[name]
        row[name] = metrics.converged_time(t, e[key], thr) if key in e else None
    row["velocity_err_max"] = float(e["velocity"][t >= min(5.0, t[-1])].max())
    row["disturbance_err_mean"] = float(e["disturbance"][t >= min(2.0, t[-1])].mean()) if "disturbance" in e else None
    c = metrics.command_stats(r, COMMAND_FROM if t[-1] > COMMAND_FROM else 0.0)
    for j in range(3):
        row[f"peak_u[{j + 1}]"] = c["peak"][j]
        row[f"tv_u_per_s[{j + 1}]"] = c["tv_per_s"][j]
    row["wall_s"] = time.perf_counter() - t0
    return row


# --- the table ------------------------------------------------------------------------------------

def build_ids(ssp) -> dict:
    """{FMU in the SSP: the ftmanip build id it bundles (or its GUID)}; read once per SSP file."""
    st = os.stat(ssp)
    return _build_ids(str(ssp), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=8)
def _build_ids(ssp: str, mtime_ns: int, size: int) -> dict:
    import io
    import zipfile

    from fmpy import read_model_description

    out = {}
    with zipfile.ZipFile(ssp) as z:
        for n in z.namelist():
            if n.endswith(".fmu"):
                data = io.BytesIO(z.read(n))
                with zipfile.ZipFile(data) as f:
                    try:
                        out[n] = f.read("resources/ftmanip/_fmu_build_id.txt").decode().strip()
                    except KeyError:
                        out[n] = read_model_description(data).guid
    return out


def write_table(rows: list, path, spec, csv: bool = False) -> None:
    """All rows so far, sorted by id, as Parquet (atomically; metadata: the spec and build ids)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from . import __version__
    from .files import atomic_path

    rows = sorted(rows, key=lambda r: r["id"])
    names = list(dict.fromkeys(k for r in rows for k in r))
    table = pa.Table.from_pylist([{k: r.get(k) for k in names} for r in rows])
    meta = {b"ftmanip.sweep.spec": spec.text.encode(), b"ftmanip.sweep.digest": spec.digest.encode(),
            b"ftmanip.sweep.samples": str(spec.samples).encode(), b"ftmanip.version": __version__.encode(),
            b"ftmanip.fmu_build_ids": json.dumps(build_ids(spec.ssp)).encode()}
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), **meta})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    if csv:
        import pyarrow.csv as pc

        with atomic_path(Path(path).with_suffix(".csv")) as tmp:
            pc.write_csv(table, tmp)


def finished(path, spec) -> list:
    """The rows of an earlier run of the same sweep at ``path`` (empty if none); ValueError if the
    file holds another sweep."""
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        return []
    t = pq.read_table(path)
    digest = (t.schema.metadata or {}).get(b"ftmanip.sweep.digest", b"").decode()
    if digest != spec.digest:
        raise ValueError(f"{path} holds the results of another sweep (spec digest {digest or 'none'}, this one "
                         f"{spec.digest}): give another --output, or remove it")
    return t.to_pylist()


class _Progress:
    """Samples done, failures, estimated time left: one line on stderr (redrawn on a terminal)."""

    def __init__(self, total: int, done: int, stream=sys.stderr):
        self.total, self.done, self.failed, self.stream = total, done, 0, stream
        self.start, self.first, self.last = time.perf_counter(), done, 0.0
        self.tty = stream.isatty()

    def __call__(self, row):
        self.done += 1
        self.failed += row.get("status") != "ok"
        now = time.perf_counter()
        if not self.tty and now - self.last < 5.0 and self.done < self.total:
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


def sweep(spec: Spec, output, workers: int | None = None, scheduler: str | None = None, csv: bool = False,
          progress: bool = True, flush_every: float = 10.0) -> list:
    """Run every sample of ``spec`` not already in ``output``; returns all rows.  KeyboardInterrupt
    (and the stopping signals, as ftmanip.interrupt raises them) keep the finished rows."""
    from dask.distributed import Client, LocalCluster, as_completed

    from .files import check_output_file

    check_output_file(output, inputs=[spec.ssp])
    rows = finished(output, spec)
    done = {r["id"] for r in rows}
    todo = [s for s in samples(spec) if s["id"] not in done]
    bar = _Progress(len(done) + len(todo), len(done)) if progress else None
    if not todo:
        write_table(rows, output, spec, csv)
        return rows
    import tempfile

    import dask

    cluster = None
    scratch = tempfile.TemporaryDirectory(prefix="ftmanip-sweep-")  # the local cluster's scratch space
    # the workers' statistical profiler samples every thread's stack every 10 ms, under the GIL the
    # FMUs' Python code needs: off (bench_sweep.py measures the difference)
    dask.config.set({"temporary-directory": scratch.name, "distributed.worker.profile.enabled": False})
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR, local_directory=scratch.name)
    client = Client(cluster if cluster is not None else scheduler)
    try:
        futures = client.map(run_sample, todo, ssp=str(spec.ssp), stop_time=spec.stop_time, window=spec.window,
                             tolerance=spec.tolerance, pure=False)
        last = time.perf_counter()
        try:
            for fut in as_completed(futures):
                row = fut.result()
                rows.append(row)
                if bar:
                    bar(row)
                if time.perf_counter() - last > flush_every:
                    write_table(rows, output, spec, csv)
                    last = time.perf_counter()
        finally:
            write_table(rows, output, spec, csv)  # every finished row, also when interrupted
            if bar:
                bar.close()
    finally:
        try:
            client.run(release)  # the workers' unpacked FMUs
        except Exception:  # noqa: BLE001 - workers already gone
            pass
        client.close()
        if cluster is not None:
            cluster.close()
        scratch.cleanup()
    return rows


def summary(rows: list, tolerance: float) -> str:
    """A Markdown table of a sweep: samples, failures, the success rate (max |x - xd| on the window
    <= tolerance) and the tracking error's median, 90th percentile and maximum; then the failure
    reasons, counted."""
    ok = [r for r in rows if r.get("status") == "ok"]
    err = np.array([r["tracking_max"] for r in ok]) if ok else np.array([np.nan])
    good = sum(bool(r.get("success")) for r in ok)
    lines = ["| samples | failed | success (<= %g) | median error | 90 %% | max |" % tolerance, "|---|---|---|---|---|---|",
             f"| {len(rows)} | {len(rows) - len(ok)} | {good}/{len(rows)} ({100 * good / max(len(rows), 1):.0f} %) | "
             f"{np.median(err):.2e} | {np.quantile(err, 0.9):.2e} | {np.max(err):.2e} |"]
    reasons = {}
    for r in rows:
        if r.get("status") != "ok":
            reasons[r.get("reason", "")] = reasons.get(r.get("reason", ""), 0) + 1
    for reason, n in sorted(reasons.items(), key=lambda kv: -kv[1]):
        lines.append(f"\n{n} failed: {reason}")
    return "\n".join(lines)
