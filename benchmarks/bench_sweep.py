"""Throughput of ``ftmanip sweep`` on this machine: samples per minute with 1 and 2 local worker
processes, and the per-sample overhead (scheduling, instantiation, metrics, writing) against the
co-simulation alone.

    python benchmarks/bench_sweep.py [--samples 6] [--stop-time 10]

Each sample is the corrected scenario (10 s at h = 1e-4 by default) with the plant masses drawn in
+-10 %.  The local cluster is started first and timed apart.  "In the worker" is what a sample
costs where it runs (instantiation, co-simulation, metrics: compare one run alone); the rest of
a sample's share of the sweep's wall time is scheduling, transfer and writing the table.
Prints a Markdown table.
"""

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

from ftmanip.analysis import sweep
from ftmanip.core import layout
from ftmanip.build.project import build_all

SPEC = """samples = {n}
seed = 7
stop_time = {stop}
[[factor]]
name = "plant masses"
variables = ["plant.m1", "plant.m2", "plant.m3"]
uniform = [0.9, 1.1]
relative = true
"""


def main():
    from dask.distributed import LocalCluster

    from ftmanip.master import load_ssp
    from ftmanip.master.run import run_system

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=6, help="samples per worker")
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--profiler-on", dest="profiler_off", action="store_false",
                    help="keep Dask's worker profiler on (ftmanip sweep turns it off)")
    a = ap.parse_args()
    list(build_all())
    system = load_ssp(layout.ssp_dir() / "Manipulator_corrected.ssp")
    run_system(system.copy(), stop_time=0.01)          # warm: imports, first instantiation
    t0 = time.perf_counter()
    run_system(system.copy(), stop_time=a.stop_time)
    alone = time.perf_counter() - t0                   # instantiation + co-simulation, FMUs unpacked
    system.close()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for workers in (1, 2):
            spec_path = Path(d) / f"spec{workers}.toml"
            spec_path.write_text(SPEC.format(n=a.samples * workers, stop=a.stop_time))
            spec = sweep.load_spec(spec_path)
            t0 = time.perf_counter()
            import dask

            dask.config.set({"distributed.worker.profile.enabled": not a.profiler_off})
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                              local_directory=d) as cluster:
                start = time.perf_counter() - t0
                t0 = time.perf_counter()
                out = sweep.sweep(spec, Path(d) / f"out{workers}.parquet", scheduler=cluster.scheduler_address,
                                  progress=False)
                wall = time.perf_counter() - t0
            assert len(out) == a.samples * workers and all(r["status"] == "ok" for r in out)
            in_worker = sum(r["wall_s"] for r in out) / len(out)
            rows.append((workers, len(out), start, wall, 60 * len(out) / wall, wall * workers / len(out), in_worker))
    print(f"vm: {platform.machine()}, {os.cpu_count()} CPUs; {a.stop_time:g} s simulated per sample; one run alone "
          f"(instantiation + co-simulation, FMUs unpacked): {alone:.2f} s\n")
    print("| workers | samples | cluster start (s) | sweep wall (s) | samples per minute | wall x workers per sample (s) "
          "| in the worker per sample (s) | scheduling and writing per sample |")
    print("|---|---|---|---|---|---|---|---|")
    for w, n, start, wall, rate, per, inw in rows:
        print(f"| {w} | {n} | {start:.1f} | {wall:.1f} | {rate:.1f} | {per:.2f} | {inw:.2f} | "
              f"{100 * (per - inw) / inw:.1f} % |")
    print(f"\nspeed-up with 2 workers: {rows[1][4] / rows[0][4]:.2f}x (samples per minute, cluster start excluded)")


if __name__ == "__main__":
    main()
