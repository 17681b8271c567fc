"""A host that calls an FMU wrongly gets an error status and a logged reason, not a crash: the
status shim checks the component and the resource location, the slave checks doStep and
setupExperiment arguments as FMI 2.0 requires.  Each case runs in its own process, so a crash
is a failed test, not a dead test run."""

from __future__ import annotations

import subprocess
import sys

import pytest

from ftmanip.build.project import fmu_path

PRELUDE = """
import ctypes, shutil, sys, tempfile
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
from fmpy.fmi1 import calloc, free
path = sys.argv[1]
md = read_model_description(path)
d = extract(path, tempfile.mkdtemp())
import atexit; atexit.register(shutil.rmtree, d, True)
msgs = []
cb = fmi2CallbackFunctions()
cb.logger = fmi2CallbackLoggerTYPE(lambda e, n, s, c, m: msgs.append((s, m.decode())))
cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="i")
dll = fmu.dll
def ready():
    fmu.instantiate(callbacks=cb)
    c = fmu.component
    assert dll.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == 0
    assert dll.fmi2EnterInitializationMode(c) == 0 and dll.fmi2ExitInitializationMode(c) == 0
    return c
def last():
    return msgs[-1][1] if msgs else ""
"""

CASES = {
    "bad resource uri": """
c = dll.fmi2Instantiate(b"i", 1, md.guid.encode(), b"file:///no/such/folder", ctypes.byref(cb), 0, 0)
assert not c and "no/such/folder: no such folder" in last(), last()
c = dll.fmi2Instantiate(b"i", 1, md.guid.encode(), b"http://example.org/res", ctypes.byref(cb), 0, 0)
assert not c and "is not a file: URI" in last(), last()
""",
    "null component": """
assert dll.fmi2Terminate(None) == 3
vr = (ctypes.c_uint * 1)(0); v = (ctypes.c_double * 1)()
assert dll.fmi2GetReal(None, vr, 1, v) == 3 and dll.fmi2SetReal(None, vr, 1, v) == 3
assert dll.fmi2DoStep(None, 0.0, 1e-3, 1) == 3 and dll.fmi2Reset(None) == 3
dll.fmi2FreeInstance(None)
""",
    "double free": """
c = ready()
dll.fmi2FreeInstance(c)
dll.fmi2FreeInstance(c)                      # detected: the marker was cleared
assert dll.fmi2DoStep(c, 0.0, 1e-3, 1) == 3
""",
    "bad step": """
c = ready()
for h in (0.0, -1e-3, float("nan"), float("inf")):
    assert dll.fmi2DoStep(c, 0.0, h, 1) == 3, h
    assert "communicationStepSize" in last() and "must be finite and > 0" in last(), last()
    dll.fmi2Reset(c); dll.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
    dll.fmi2EnterInitializationMode(c); dll.fmi2ExitInitializationMode(c)
assert dll.fmi2DoStep(c, 0.5, 1e-3, 1) == 3 and "is not the FMU's time 0.0" in last(), last()
""",
    "crafted states restore nothing": """
import json
c = ready()
for k in range(3):
    assert dll.fmi2DoStep(c, k * 1e-3, 1e-3, 1) == 0
st = ctypes.c_void_p()
assert dll.fmi2GetFMUstate(c, ctypes.byref(st)) == 0
size = ctypes.c_size_t()
assert dll.fmi2SerializedFMUstateSize(c, st, ctypes.byref(size)) == 0
buf = (ctypes.c_char * size.value)()
assert dll.fmi2SerializeFMUstate(c, st, buf, size) == 0
good = json.loads(bytes(buf).decode())
names = [v.name for v in md.modelVariables]
vr = {v.name: v.valueReference for v in md.modelVariables}
probe = next(n for n in names if n.startswith("m1") or n.startswith("amplitude") or n.startswith("resolution"))
def crafted(edit):
    bad = json.loads(json.dumps(good)); edit(bad); data = json.dumps(bad).encode()
    s2 = ctypes.c_void_p()
    assert dll.fmi2DeSerializeFMUstate(c, (ctypes.c_char * len(data)).from_buffer_copy(data), len(data), ctypes.byref(s2)) == 0
    return s2
x_before = (ctypes.c_double * 1)(); dll.fmi2GetReal(c, (ctypes.c_uint * 1)(vr[probe]), 1, x_before)
def e1(b): b["values"][vr[probe]] = -1.0
def e2(b): b["values"][vr[probe]] = "poison"
def e3(b): b["phase"] = 99
for edit in (e1, e2, e3):
    assert dll.fmi2SetFMUstate(c, crafted(edit)) == 3, edit
    x = (ctypes.c_double * 1)()
    assert dll.fmi2GetReal(c, (ctypes.c_uint * 1)(vr[probe]), 1, x) == 0 and x[0] == x_before[0], (edit, x[0])
    assert dll.fmi2DoStep(c, 3e-3, 1e-3, 1) == 0, last()
    assert dll.fmi2SetFMUstate(c, st) == 0                 # the good state still restores
""",
    "setup stop before start": """
fmu.instantiate(callbacks=cb)
assert dll.fmi2SetupExperiment(fmu.component, 0, 0.0, 1.0, 1, 0.5) == 3 and "stopTime = 0.5" in last(), last()
""",
}


@pytest.mark.parametrize("name", ["Manipulator3DOF", "FiniteTimeController"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_host_mistake_is_an_error_not_a_crash(built, name, case):
    r = subprocess.run([sys.executable, "-c", PRELUDE + CASES[case] + "\nprint('ok')", str(fmu_path(name))],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), (r.returncode, r.stdout, r.stderr)


def test_a_step_needing_too_many_substeps_is_refused(built):
    code = PRELUDE + """
c = ready()
assert dll.fmi2DoStep(c, 0.0, 1e3, 1) == 3 and "the limit is 1e+06 per step" in last(), last()
print("ok")
"""
    r = subprocess.run([sys.executable, "-c", code, str(fmu_path("Manipulator3DOF"))], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), (r.returncode, r.stdout, r.stderr)


def test_a_package_without_its_shim_fails_the_build_in_one_line(tmp_path, monkeypatch):
    """Without the status shim an FMU would lose its documented statuses, silently: the build fails.
    No compiler is involved (CC pointing at one that always fails changes nothing)."""
    from ftmanip.native import libraries as native
    from ftmanip.core import layout
    from ftmanip.build.fmu import build_fmu

    monkeypatch.setenv("CC", "/bin/false")
    build_fmu(layout.fmu_dir() / "ReferenceTrajectory" / "ReferenceTrajectory.py", tmp_path / "ok")
    monkeypatch.setattr(native, "MANIFEST", tmp_path / "no-native.json")  # as in a broken install
    with pytest.raises(OSError, match=r"^ftmanip's native library fmi/_shim/fmi2_status_shim.so is missing from .*: "
                                      r"reinstall ftmanip \(in a checkout: pip install -e \.\)$"):
        build_fmu(layout.fmu_dir() / "ReferenceTrajectory" / "ReferenceTrajectory.py", tmp_path / "out")
    assert list((tmp_path / "out").iterdir()) == []
