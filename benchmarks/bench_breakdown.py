"""Where a co-simulation macro step goes (run: python benchmarks/bench_breakdown.py; needs
ftmanip build).  Prints microseconds per step for: the whole Gauss-Seidel step of our master,
the master's own Python (the FMI calls replaced by no-ops), the slaves' Python driven directly
(the same 8 calls as Python method calls, no FMI) and the in-process reference."""

import sys
import time
from pathlib import Path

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
        s._getReal = s._setReal = s._doStepRaw = lambda *a: 0
    master_only = loop(algo)
    slaves_py = python_slaves()
    t0 = time.perf_counter()
    reference.simulate(scenarios.CORRECTED, stop_time=N * H)
    ref = 1e6 * (time.perf_counter() - t0) / N
    print("| part | us per step |\n|---|---|")
    print(f"| whole Gauss-Seidel step, our master and the three FMUs | {whole:.1f} |")
    print(f"| our master's Python alone (FMI calls as no-ops) | {master_only:.1f} |")
    print(f"| the slaves' Python alone (the 8 calls as Python method calls) | {slaves_py:.1f} |")
    print(f"| ... of which the models (the in-process reference) | {ref:.1f} |")
    print(f"| ctypes and pythonfmu's C++ wrapper (the rest) | {whole - master_only - slaves_py:.1f} |")
    system.close()


def python_slaves():
    """The three slave classes instantiated in Python (no FMI) and driven like one GS step."""
    root = Path(__file__).resolve().parents[1] / "fmus"
    for name in ("Manipulator3DOF", "FiniteTimeController", "ReferenceTrajectory"):
        sys.path.insert(0, str(root / name))
    from FiniteTimeController import FiniteTimeController
    from Manipulator3DOF import Manipulator3DOF
    from ReferenceTrajectory import ReferenceTrajectory

    from ftmanip.ssp import scenario_parameters

    params = scenario_parameters(scenarios.CORRECTED)

    def make(cls, comp):
        s = cls(instance_name=comp)
        s.setup_experiment(0.0)
        s.enter_initialization_mode()
        for k, v in params[comp].items():
            s.set(k, v)
        s.exit_initialization_mode()
        return s

    pl, ct, tr = make(Manipulator3DOF, "plant"), make(FiniteTimeController, "controller"), make(ReferenceTrajectory, "trajectory")
    vx = [pl.vr(f"x[{j}]") for j in (1, 2, 3)]
    vr = [tr.vr(f"{q}[{j}]") for q in ("xd", "vd", "ad") for j in (1, 2, 3)]
    vin = [ct.vr(f"{q}[{j}]") for q in ("x", "xd", "vd", "ad") for j in (1, 2, 3)]
    vu, vpu = [ct.vr(f"u[{j}]") for j in (1, 2, 3)], [pl.vr(f"u[{j}]") for j in (1, 2, 3)]
    t0 = time.perf_counter()
    for k in range(N):
        t = k * H
        ct.set_real(vin, pl.get_real(vx) + tr.get_real(vr))
        pl.set_real(vpu, ct.get_real(vu))
        pl.do_step(t, H)
        tr.do_step(t, H)
        ct.do_step(t, H)
    return 1e6 * (time.perf_counter() - t0) / N


if __name__ == "__main__":
    main()
