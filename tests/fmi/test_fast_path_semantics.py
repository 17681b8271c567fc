"""One FMI semantics on both paths: the status shim's fast path (getReal/setReal/doStep straight
into the Python slave) and pythonfmu's wrapper (FTMANIP_FMI_FASTPATH=0) give the same status and
the same values for every co-simulation function, in valid and invalid states."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from ftmanip.build.project import fmu_path

SEQUENCE = r"""
import ctypes, json, math, shutil, sys, tempfile
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
md = read_model_description(path)
d = extract(path, tempfile.mkdtemp())
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="i")
s.instantiate()
c, dll = s.component, s.dll
outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
ins = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
log = []
def rec(name, status, *values):
    log.append([name, int(status), [None if isinstance(x, float) and math.isnan(x) else x for x in values]])
def real_status():
    v = ctypes.c_double(); rec("GetRealStatus", dll.fmi2GetRealStatus(c, 2, ctypes.byref(v)), v.value)
def statuses():
    real_status()
    i = ctypes.c_int(); rec("GetStatus", dll.fmi2GetStatus(c, 0, ctypes.byref(i)))
    b = ctypes.c_int(); rec("GetBooleanStatus", dll.fmi2GetBooleanStatus(c, 3, ctypes.byref(b)), b.value)
    rec("GetIntegerStatus", dll.fmi2GetIntegerStatus(c, 0, ctypes.byref(i)))
    rec("CancelStep", dll.fmi2CancelStep(c))
def get():
    v = (ctypes.c_double * len(outs))(); rec("GetReal", dll.fmi2GetReal(c, (ctypes.c_uint * len(outs))(*outs), len(outs), v), *list(v))
def setin(x):
    if ins:
        rec("SetReal", dll.fmi2SetReal(c, (ctypes.c_uint * len(ins))(*ins), len(ins), (ctypes.c_double * len(ins))(*([x] * len(ins)))))
def step(t, h=1e-3):
    rec("DoStep", dll.fmi2DoStep(c, t, h, 1))
def init():
    rec("Setup", dll.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0))
    rec("Enter", dll.fmi2EnterInitializationMode(c)); rec("Exit", dll.fmi2ExitInitializationMode(c))
real_status(); step(0.0); get(); setin(0.1)
init(); get()
for k in range(5):
    setin(0.01 * k); step(k * 1e-3)
statuses(); get()
st = ctypes.c_void_p(); rec("GetFMUstate", dll.fmi2GetFMUstate(c, ctypes.byref(st)))
step(5e-3); step(6e-3); get(); real_status()
rec("SetFMUstate", dll.fmi2SetFMUstate(c, st)); get(); real_status()
step(5e-3); get(); real_status()
setin(float("nan")); step(6e-3); get(); step(7e-3); statuses()
rec("Reset", dll.fmi2Reset(c)); real_status(); init(); step(0.0); get(); real_status()
rec("Terminate", dll.fmi2Terminate(c)); step(1e-3); statuses()
rec("FreeFMUstate", dll.fmi2FreeFMUstate(c, ctypes.byref(st)))
dll.fmi2FreeInstance(c)
shutil.rmtree(d)
print(json.dumps(log))
"""


def calls(name, fast):
    env = dict(os.environ, FTMANIP_FMI_FASTPATH=fast)
    r = subprocess.run([sys.executable, "-c", SEQUENCE, str(fmu_path(name))], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("name", ["Manipulator3DOF", "FiniteTimeController", "Encoder"])
def test_fast_path_and_wrapper_agree_call_by_call(built, name):
    fast, slow = calls(name, "1"), calls(name, "0")
    assert len(fast) == len(slow) > 40
    for a, b in zip(fast, slow):
        assert a == b, (a, b)
    lst = [x[2] for x in fast if x[0] == "GetRealStatus"]
    assert lst[0] == [None] and lst[1] == [0.005]     # none before a step; after 5 steps of 1 ms
