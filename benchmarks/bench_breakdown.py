"""Where a co-simulation macro step goes (run: python benchmarks/bench_breakdown.py; needs
ftmanip build).  Microseconds per step of our master's loop (FixedStepAlgorithm.run, outputs
recorded every 10 steps as ``ftmanip run`` does, no instantiation) over 3 x 30000 steps of the
corrected scenario, best of the three, with the layers switched on and off:

  - the master's loop in C (master/_kernel.c) or in Python (FTMANIP_MASTER_KERNEL=0);
  - the status shim's fast path into the Python slaves or pythonfmu's C++ wrapper
    (FTMANIP_FMI_FASTPATH=0);
  - the models replaced by no-ops (what is left is master, FMI and slave glue);
and the in-process reference over the same 9 s.  Each configuration runs in its own process.
"""

import json
import os
import subprocess
import sys

CHILD = r"""
import gc, json, sys, time
from ftmanip.core import layout
from ftmanip.master.adapters import Slave2
from ftmanip.master.algorithm import FixedStepAlgorithm
from ftmanip.master.recorder import OutputRecorder
from ftmanip.master.system import load_ssp
H, N, EVERY = 1e-4, 30000, 10
system = load_ssp(layout.ssp_dir() / "Manipulator_corrected.ssp")
slaves = {n: Slave2(c, connected={x.src_var for x in system.connections if x.src == n})
          for n, c in system.components.items()}
for s in slaves.values():
    s.initialize(0.0, 10.0)
algo = FixedStepAlgorithm(system, slaves)
if sys.argv[1] == "stub":
    from ftmanip.fmi.slave import FtSlave
    for o in [o for o in gc.get_objects() if isinstance(o, FtSlave)]:
        o.step = lambda t, h: None
        o.compute_outputs = o.compute_lazy_outputs = lambda: None
rec = OutputRecorder(slaves, 3 * N // EVERY + 1, EVERY)
best = 1e9
for i in range(3):
    t0 = time.perf_counter()
    algo.run(i * N, (i + 1) * N, 0.0, H, EVERY, rec)
    best = min(best, (time.perf_counter() - t0) / N * 1e6)
print(json.dumps(best))
"""

REFERENCE = r"""
import json, time
from ftmanip.systems import inprocess, scenarios
t0 = time.perf_counter()
inprocess.simulate(scenarios.CORRECTED, stop_time=9.0)
print(json.dumps((time.perf_counter() - t0) / 90000 * 1e6))
"""

CONFIGS = [
    ("master loop in C, shim fast path (as shipped)", {}, "models"),
    ("master loop in Python, shim fast path", {"FTMANIP_MASTER_KERNEL": "0"}, "models"),
    ("master loop in C, pythonfmu's wrapper", {"FTMANIP_FMI_FASTPATH": "0"}, "models"),
    ("master loop in Python, pythonfmu's wrapper (the design before)",
     {"FTMANIP_MASTER_KERNEL": "0", "FTMANIP_FMI_FASTPATH": "0"}, "models"),
    ("as shipped, models replaced by no-ops (master + FMI + glue)", {}, "stub"),
]


def child(code, env=None, *args):
    p = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                       env=dict(os.environ, **(env or {})))
    if p.returncode != 0:
        raise SystemExit(p.stderr.strip().splitlines()[-1])
    return json.loads(p.stdout.strip().splitlines()[-1])


def main():
    rows = [(name, child(CHILD, env, mode)) for name, env, mode in CONFIGS]
    rows.append(("in-process reference (ftmanip reference, same mathematics)", child(REFERENCE)))
    ref = rows[-1][1]
    print("| configuration | us per step | ratio to the reference |\n|---|---|---|")
    for name, us in rows:
        print(f"| {name} | {us:.1f} | {us / ref:.2f} |")


if __name__ == "__main__":
    main()
