"""Cost of one communication step of each FMU through fmpy's FMU2Slave (microseconds per step).

    python benchmarks/bench_fmus.py [--steps 2000] [--repeats 5]

Per step the closed-loop-relevant calls are made, as a Gauss-Seidel master does them:
  plant:       setReal(u[1..3]); doStep; getReal(x[1..3])
  controller:  setReal(x, xd, vd, ad: 12 inputs); getReal(u[1..3]); doStep
  trajectory:  doStep; getReal(xd, vd, ad: 9 outputs)
with the corrected scenario's parameters (ftmanip.systems.catalogue.SYSTEMS["Manipulator_corrected"].parameters()) and inputs
taken from a closed loop (plant near the reference). "doStep" is the doStep call alone, "step" the
whole sequence. Median over the repeats of the mean over ``--steps`` steps. Prints a Markdown table.
"""
from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from ftmanip.build.project import build_fmus, fmu_path
from ftmanip.systems.scenarios import CORRECTED
from ftmanip.systems.catalogue import SYSTEMS
from ftmanip.models.trajectory import Trajectory

X = [f"x[{j}]" for j in (1, 2, 3)]
U = [f"u[{j}]" for j in (1, 2, 3)]
REF = [f"{n}[{j}]" for n in ("xd", "vd", "ad") for j in (1, 2, 3)]


def instance(name, unzip, params):
    md = read_model_description(str(fmu_path(name)))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    types = {v.name: v.type for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    for n, v in params.items():
        {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean}[types[n]](
            [vr[n]], [int(v) if types[n] == "Integer" else v])
    s.exitInitializationMode()
    return s, vr


def bench(name, unzip, h, steps, repeats):
    comp = {"Manipulator3DOF": "plant", "FiniteTimeController": "controller", "ReferenceTrajectory": "trajectory"}[name]
    traj = Trajectory(CORRECTED.trajectory)
    # inputs along the reference (plant 1 mm off the reference) so the controller does real work
    inputs = []
    for k in range(steps):
        xd, vd, ad = traj.evaluate(k * h)
        inputs.append(([q + 1e-3 for q in xd] + xd + vd + ad, [5.0 * math.sin(k * h), 1.0, -0.5]))
    t_do, t_all = [], []
    for r in range(repeats):
        s, vr = instance(name, unzip, SYSTEMS["Manipulator_corrected"].parameters()[comp])
        pick = lambda names: [vr[n] for n in names if n in vr]  # noqa: E731
        vx, vu, vref = pick(X), pick(U), pick(REF)
        vin = vx + vref
        do = 0.0
        t = 0.0
        t0 = time.perf_counter()
        for k in range(steps):
            cin, u = inputs[k]
            if comp == "plant":
                s.setReal(vu, u)
                a = time.perf_counter()
                s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                do += time.perf_counter() - a
                s.getReal(vx)
            elif comp == "controller":
                s.setReal(vin, cin)
                s.getReal(vu)
                a = time.perf_counter()
                s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                do += time.perf_counter() - a
            else:
                a = time.perf_counter()
                s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                do += time.perf_counter() - a
                s.getReal(vref)
            t += h
        t_all.append((time.perf_counter() - t0) / steps * 1e6)
        t_do.append(do / steps * 1e6)
        s.terminate()
        s.freeInstance()
    return statistics.median(t_do), statistics.median(t_all)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)
    list(build_fmus())
    cases = [("Manipulator3DOF", 1e-4, "1 RK4 sub-step"), ("Manipulator3DOF", 1e-3, "10 RK4 sub-steps"),
             ("FiniteTimeController", 1e-4, "implicit, super-twisting"),
             ("ReferenceTrajectory", 1e-4, "")]
    rows = []
    with tempfile.TemporaryDirectory() as td:
        unz = {}
        for name, h, note in cases:
            if name not in unz:
                unz[name] = extract(str(fmu_path(name)), str(Path(td) / name))
            d, s = bench(name, unz[name], h, a.steps, a.repeats)
            rows.append(f"| {name} | {h:g} | {d:.1f} | {s:.1f} | {note} |")
    print(f"fmpy FMU2Slave, corrected scenario, median of {a.repeats} x {a.steps} steps, "
          f"Python {sys.version.split()[0]}\n")
    print("| FMU | h (s) | doStep (µs) | step incl. get/set (µs) | note |")
    print("|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
