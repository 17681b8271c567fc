"""A non-Python host: a small C program (tests/data/native_host.c) loads ClosedLoop.fmu (the
corrected system in one FMU), with libpython preloaded (tests/build/test_c_hosts.py runs the FMUs with
no preload).  It must compute exactly what fmpy computes in-process, with the status shim's fast
path on (which hands each slave over by OS thread: a non-Python host gets a fresh Python thread
state per call) and off, and exit cleanly."""

import os
import subprocess
import sysconfig
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from ftmanip.core import layout
from ftmanip.native.toolchain import CompilerMissing, find_c_compiler

SRC = (Path(__file__).resolve().parents[1] / "data") / "native_host.c"
STEPS, H = 50, 0.01
OUTPUTS = ("plant.x[1]", "plant.x[2]", "plant.x[3]", "controller.u[1]", "controller.u[3]")


def _libpython():
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    for d in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        if d and name and (Path(d) / name).is_file() and ".so" in name:
            return Path(d) / name
    return None


@pytest.fixture(scope="module")
def host(tmp_path_factory, built):
    try:
        cc = find_c_compiler()
    except CompilerMissing:
        cc = None
    lib = _libpython()
    if cc is None or lib is None:
        pytest.skip("needs a C compiler and a shared libpython")
    d = tmp_path_factory.mktemp("native")
    exe = d / "native_host"
    subprocess.run([*cc, "-O1", "-o", str(exe), str(SRC), "-ldl"], check=True)
    fmu = layout.fmu_dir() / "ClosedLoop.fmu"
    md = read_model_description(str(fmu))
    unz = extract(str(fmu), str(d / "cl"))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    return exe, lib, md, unz, [vrs[n] for n in OUTPUTS]


def _in_fmpy(md, unz, vrs):
    s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="fmpy")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for k in range(STEPS):
        s.doStep(k * H, H)
    out = s.getReal(vrs)
    s.terminate()
    s.freeInstance()
    return out


@pytest.mark.parametrize("fast_path", ["1", "0"])
def test_c_host_computes_what_fmpy_computes(host, fast_path):
    exe, lib, md, unz, vrs = host
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "LD_PRELOAD": str(lib),
           "FTMANIP_FMI_FASTPATH": fast_path}
    p = subprocess.run([str(exe), unz, md.coSimulation.modelIdentifier, md.guid, str(STEPS), str(H),
                        *map(str, vrs)], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    first, *values = p.stdout.split()
    assert first == f"fast={fast_path}"
    assert [float(x) for x in values] == _in_fmpy(md, unz, vrs)  # %.17g round-trips doubles


@pytest.mark.parametrize("fast_path", ["1", "0"])
def test_c_host_gets_the_fast_path(host, fast_path, tmp_path):
    """An FMU loaded directly by the C host: the shim finds its Python slave (or not, when off)."""
    exe, lib, _, _, _ = host
    fmu = layout.fmu_dir() / "Manipulator3DOF.fmu"
    md = read_model_description(str(fmu))
    unz = extract(str(fmu), str(tmp_path / "plant"))
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "LD_PRELOAD": str(lib),
           "FTMANIP_FMI_FASTPATH": fast_path}
    x1 = next(v.valueReference for v in md.modelVariables if v.name == "x[1]")
    p = subprocess.run([str(exe), unz, md.coSimulation.modelIdentifier, md.guid, "10", "1e-3", str(x1)],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.split()[0] == f"fast={fast_path}"
