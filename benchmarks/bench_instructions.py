"""Instructions per macro step (valgrind's callgrind), our master against the in-process
reference: a measure that, unlike wall time, does not drift with the machine.

    python benchmarks/bench_instructions.py [--from 0.3] [--to 1.3] [--before DIR]

Each side runs twice under callgrind, to --from and to --to seconds of the corrected scenario;
the difference of the two totals over the steps between them is the cost per step without
start-up.  Needs valgrind; takes about a minute.  ``--before DIR`` adds our master as another
checkout has it (e.g. ``git worktree add ../before <commit>``, its FMUs built there with
``python -m ftmanip.cli.main build``), run from DIR's sources on DIR's SSP in the same run.
"""

import argparse
import re
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

SSP = Path(__file__).resolve().parents[1] / "ssp" / "Manipulator_corrected.ssp"
RUNS = {
    "ftmanip run (our master, 3 FMUs)":
        f"import sys; from ftmanip.master import simulate; simulate({str(SSP)!r}, stop_time=float(sys.argv[1]), step=float(sys.argv[2]))",
    "ftmanip run, FMI 3.0 editions (ssp/3.0/)":
        f"import sys; from ftmanip.master import simulate; simulate({str(SSP.parent / '3.0' / SSP.name)!r}, "
        "stop_time=float(sys.argv[1]), step=float(sys.argv[2]))",
    "ftmanip reference (in-process, no FMI)":
        "import sys; from ftmanip.systems import inprocess, scenarios; "
        "inprocess.simulate(scenarios.CORRECTED, stop_time=float(sys.argv[1]), step=float(sys.argv[2]))",
}


def instructions(code: str, stop: float, step: float, checkout: Path | None = None) -> int:
    env = {"PYTHONHASHSEED": "0", "PATH": "/usr/bin:/bin"}
    if checkout is not None:
        env["PYTHONPATH"] = str(checkout / "src")
    with tempfile.TemporaryDirectory() as d:
        p = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={d}/cg.out",
                            sys.executable, "-c", code, repr(stop), repr(step)],
                           capture_output=True, text=True, env=env, cwd=checkout)
    m = re.search(r"Collected : (\d+)", p.stderr)
    if p.returncode != 0 or not m:
        raise SystemExit(f"valgrind failed: {p.stderr.strip().splitlines()[-1:]}")
    return int(m.group(1))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="t0", type=float, default=0.3)
    ap.add_argument("--to", dest="t1", type=float, default=1.3)
    ap.add_argument("--step", type=float, default=1e-4)
    ap.add_argument("--before", type=Path, help="another checkout whose master to count too")
    a = ap.parse_args()
    steps = round((a.t1 - a.t0) / a.step)
    runs = dict(RUNS)
    where = {}
    if a.before is not None:
        before = a.before.resolve()
        name = f"ftmanip run at {a.before}"
        runs[name] = RUNS["ftmanip run (our master, 3 FMUs)"].replace(repr(str(SSP)), repr(str(before / SSP.relative_to(SSP.parents[1]))))
        where[name] = before
    jobs = [(name, code, t) for name, code in runs.items() for t in (a.t0, a.t1)]
    with ThreadPoolExecutor(2) as ex:
        counts = list(ex.map(lambda j: instructions(j[1], j[2], a.step, where.get(j[0])), jobs))
    per = {}
    for i, name in enumerate(runs):
        per[name] = (counts[2 * i + 1] - counts[2 * i]) / steps
    ref = per["ftmanip reference (in-process, no FMI)"]
    print(f"instructions per macro step, t in [{a.t0:g}, {a.t1:g}] s ({steps} steps)\n")
    print("| run | instructions per step | ratio to the reference |\n|---|---|---|")
    for name, n in per.items():
        print(f"| {name} | {n:,.0f} | {n / ref:.2f} |")


if __name__ == "__main__":
    main()
