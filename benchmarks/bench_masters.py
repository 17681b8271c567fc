"""Wall time of the corrected scenario (10 s at h = 1e-4 s, 1e5 macro steps: ten times the
controller's default rate, the workload the cost per step is measured on) in every master, each
in a fresh subprocess of this one run: our master (``ftmanip run``) on the FMI 2.0 editions and on
the FMI 3.0 editions (``ssp/3.0/``, the same system), the in-process reference
(``ftmanip reference``), libcosim, fmpy's ``simulate_ssp`` and Ecos on the same .ssp.

    python benchmarks/bench_masters.py [--stop-time 10] [--step 1e-4] [--repeat 1] [--only]

Prints a Markdown table (wall seconds of the run itself, without process start and imports;
microseconds per macro step; ratios to our master and to the reference).  Builds what is stale first.
"""

import argparse
import json
import os
import platform
import subprocess
import sys

RUN = {
    "ftmanip run (our master, 3 FMUs)": "from ftmanip.master import simulate as f; f(SSP, stop_time=T, step=H)",
    "ftmanip reference (in-process, no FMI)":
        "from ftmanip.systems import inprocess, scenarios; f = lambda: inprocess.simulate(scenarios.CORRECTED, stop_time=T, step=H)",
    "ftmanip run, FMI 3.0 editions (ssp/3.0/)": "from ftmanip.master import simulate as f; f(SSP3, stop_time=T, step=H)",
    "libcosim (libcosimpy, pinned to one CPU)": "from ftmanip.analysis.other_masters import run_libcosim as f; f(SSP, stop_time=T, step=H)",
    "fmpy simulate_ssp": "from ftmanip.analysis.other_masters import run_fmpy_ssp as f; f(SSP, stop_time=T, step=H)",
    "Ecos (ecospy, pinned to one CPU)": "from ftmanip.analysis.other_masters import run_ecos as f; f(SSP, stop_time=T, step=H)",
}

CHILD = """
import json, sys, time
SSP, T, H = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
SSP3 = "/".join([*SSP.split("/")[:-1], "3.0", SSP.split("/")[-1]])  # the same system, FMI 3.0 editions
{setup}
t0 = time.perf_counter()
{call}
print(json.dumps(time.perf_counter() - t0))
"""


def child_source(stmt):
    # "from X import f; f(args)" or "...; f = lambda: ...": import outside the timed part
    setup, call = stmt.rsplit(";", 1)
    call = call.strip()
    if call.startswith("f = lambda:"):
        setup, call = stmt, "f()"
    return CHILD.format(setup=setup.strip(), call=call)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=10.0)
    ap.add_argument("--step", type=float, default=1e-4, help="communication step of every master")
    ap.add_argument("--repeat", type=int, default=1, help="best of N runs per master")
    ap.add_argument("--ssp", default="ssp/Manipulator_corrected.ssp")
    ap.add_argument("--only", action="store_true",
                    help="only our master (FMI 2.0 and FMI 3.0 editions) and the reference (the first three "
                         "rows), runs interleaved")
    a = ap.parse_args()
    steps = round(a.stop_time / a.step)
    from ftmanip.build.project import build_all

    list(build_all())  # rebuild what is stale (a no-op otherwise)
    masters = list(RUN.items())[:3] if a.only else list(RUN.items())
    best = {name: None for name, _ in masters}
    # interleaved (each master once per round) so that drifts of the machine hit all alike
    for _ in range(a.repeat):
        for name, stmt in masters:
            if isinstance(best[name], str):
                continue
            p = subprocess.run([sys.executable, "-c", child_source(stmt), a.ssp, str(a.stop_time), str(a.step)],
                               capture_output=True, text=True)
            if p.returncode != 0:
                best[name] = (p.stderr.strip().splitlines() or ["failed"])[-1]
                continue
            wall = json.loads(p.stdout.strip().splitlines()[-1])
            best[name] = wall if best[name] is None else min(best[name], wall)
    rows = list(best.items())
    ours, ref = rows[0][1], rows[1][1]
    print(f"{platform.node()}: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}; {a.stop_time:g} s simulated, {steps} macro steps, best of {a.repeat}\n")
    print("| master | wall (s) | us per macro step | ratio to our master | ratio to the reference |\n"
          "|---|---|---|---|---|")

    def ratio(x, y):
        return f"{x / y:.2f}" if isinstance(y, float) else ""

    for name, wall in rows:
        if isinstance(wall, str):
            print(f"| {name} | failed: {wall} | | | |")
        else:
            print(f"| {name} | {wall:.2f} | {1e6 * wall / steps:.1f} | {ratio(wall, ours)} | {ratio(wall, ref)} |")


if __name__ == "__main__":
    main()
