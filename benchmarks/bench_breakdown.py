"""Where a co-simulation macro step goes (run: python benchmarks/bench_breakdown.py; needs
ftmanip build).  Prints microseconds per step for: the whole Gauss-Seidel step of our master,
the master's own Python (the FMI calls replaced by no-ops), and the in-process reference."""

import time

from ftmanip import reference, scenarios
from ftmanip.build import SSP_DIR
from ftmanip.master.algorithm import FixedStepAlgorithm, Slave
from ftmanip.master.system import load_ssp

N, H = 20000, 1e-4


def loop(algo):
    t0 = time.perf_counter()
    for k in range(N):
        t = k * H
        algo.communicate(t, k % 10 == 0)
        algo.step(t, H)
    return 1e6 * (time.perf_counter() - t0) / N


def main():
    system = load_ssp(SSP_DIR / "Manipulator_corrected.ssp")
    slaves = {n: Slave(c, connected={x.src_var for x in system.connections if x.src == n})
              for n, c in system.components.items()}
    for s in slaves.values():
        s.initialize(0.0, 10.0)
    algo = FixedStepAlgorithm(system, slaves)
    whole = loop(algo)
    for s in slaves.values():
        s._getReal = s._setReal = s._doStep = lambda *a: 0
    master_only = loop(algo)
    t0 = time.perf_counter()
    reference.simulate(scenarios.CORRECTED, stop_time=N * H)
    ref = 1e6 * (time.perf_counter() - t0) / N
    print("| part | us per step |\n|---|---|")
    print(f"| whole Gauss-Seidel step, our master and the three FMUs | {whole:.1f} |")
    print(f"| our master's Python alone (FMI calls as no-ops) | {master_only:.1f} |")
    print(f"| in-process reference (the models' Python) | {ref:.1f} |")
    print(f"| the rest: FMI calls (ctypes, pythonfmu's wrapper) and the slaves' glue | {whole - master_only - ref:.1f} |")
    system.close()


if __name__ == "__main__":
    main()
