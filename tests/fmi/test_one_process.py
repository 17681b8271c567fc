"""Several of our FMUs in one process, one after the other and interleaved, as fmpy's
simulate_fmu runs them (it deletes each FMU's unpacked folder after the run)."""

from __future__ import annotations

import subprocess
import sys

from ftmanip.build.project import fmu_path
from ftmanip.systems.catalogue import FMU_NAMES

NAMES = [*FMU_NAMES, "ClosedLoop"]

SEQUENCE = """
import sys
from fmpy import simulate_fmu
paths = sys.argv[1:]
for a in paths:
    for b in paths:
        for p in (a, b):
            r = simulate_fmu(p, stop_time=0.002)
            assert len(r) > 1, p
print("ok", len(paths) ** 2)
"""

INTERLEAVED = """
import shutil, sys, tempfile
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
a, b = sys.argv[1:3]
md = read_model_description(a)
d = extract(a, tempfile.mkdtemp())
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="alive")
s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
for k in range(5):
    s.doStep(k * 1e-3, 1e-3)
simulate_fmu(b, stop_time=0.002)      # another FMU runs, and its folder goes, while "alive" lives
simulate_fmu(a, stop_time=0.002)      # the same FMU unpacked again elsewhere
for k in range(5, 10):
    s.doStep(k * 1e-3, 1e-3)
vr = [v.valueReference for v in md.modelVariables if v.causality == "output"][:1]
x = s.getReal(vr)
s.terminate(); s.freeInstance(); shutil.rmtree(d)
print("ok", x)
"""


def _run(code, *args):
    r = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, timeout=600)
    last = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else ""
    assert r.returncode == 0 and last.startswith("ok"), r.stdout + r.stderr  # (the container logs to stdout)
    return last


def test_every_ordered_pair_runs_in_one_process(built):
    assert _run(SEQUENCE, *[fmu_path(n) for n in NAMES]).split() == ["ok", str(len(NAMES) ** 2)]


def test_an_instance_stays_usable_while_other_fmus_come_and_go(built):
    _run(INTERLEAVED, fmu_path("FiniteTimeController"), fmu_path("Manipulator3DOF"))
    _run(INTERLEAVED, fmu_path("Manipulator3DOF"), fmu_path("ClosedLoop"))
