"""Our FMUs in the C importers of ../shared/hosts (fmusim, the FMI Compliance Checker; fmusim3 for the
FMI 3.0 editions) with no setup: no LD_PRELOAD, PYTHONHOME or PYTHONPATH.  The status shim loads a libpython itself when the
host has none, and never a second one into a host that has a Python."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from ftmanip.build.project import FMU_NAMES, fmu3_path, fmu_path
from hosts import CLEAN, host



@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmusim_runs_each_fmu_and_agrees_with_fmpy(built, tmp_path, name):
    h = "1e-3"  # a multiple of every FMU's internal step (ClosedLoop: the corrected 1 ms)
    r = subprocess.run([host("fmusim"), "--interface-type", "cs", "--stop-time", "0.3", "--output-interval", h,
                        "--output-file", str(tmp_path / "fmusim.csv"), str(fmu_path(name))],
                       env=CLEAN, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    p = subprocess.run([str(Path(sys.executable).parent / "fmpy"), "simulate", str(fmu_path(name)), "--stop-time",
                        "0.3", "--output-interval", h, "--output-file", str(tmp_path / "fmpy.csv")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    a, b = read_csv(str(tmp_path / "fmusim.csv")), read_csv(str(tmp_path / "fmpy.csv"))
    assert len(a) == len(b) == 301
    common = [c for c in b.dtype.names if c in a.dtype.names and c != "time"]
    assert common
    for c in common:  # both hosts step with t_{k+1} = t_k + h here: the same numbers
        assert np.max(np.abs(a[c] - b[c]) / np.maximum(1.0, np.abs(b[c]))) <= 1e-12, c


@pytest.mark.parametrize("name", FMU_NAMES)
def test_compliance_checker_is_clean(built, tmp_path, name):
    r = subprocess.run([host("fmuCheck.linux64"), "-h", "1e-3", "-s", "0.3", "-o", str(tmp_path / "out.csv"),
                        str(fmu_path(name))], env=CLEAN, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "FMU reported:\n\t0 warning(s) and error(s)" in out, out
    assert "Checker reported:\n\t0 Warning(s)\n\t0 Error(s)" in out, out


def test_no_usable_python_is_an_fmi_error_with_the_fix(built, tmp_path):
    env = dict(CLEAN, FTMANIP_LIBPYTHON=str(tmp_path / "libpython3.99.so.1.0"))
    r = subprocess.run([host("fmusim"), "--interface-type", "cs", "--stop-time", "0.01", str(fmu_path("Manipulator3DOF"))],
                       env=env, capture_output=True, text=True, timeout=120)
    out = r.stdout + r.stderr
    assert r.returncode != 0 and r.returncode < 128, out          # an error, not a crash
    assert f"FTMANIP_LIBPYTHON={tmp_path / 'libpython3.99.so.1.0'} cannot be loaded" in out, out


def test_an_unusable_python_installation_is_an_fmi_error_naming_pythonhome(built, tmp_path):
    """The shim starts the interpreter itself (Py_InitializeFromConfig), so a PYTHONHOME pointing
    nowhere is fmi2Instantiate returning NULL with one line saying what to do, where pythonfmu's
    Py_Initialize ended the host (abort, exit status 134)."""
    home = tmp_path / "nonexistent"
    r = subprocess.run([host("fmusim"), "--interface-type", "cs", "--stop-time", "0.01", str(fmu_path("Manipulator3DOF"))],
                       env=dict(CLEAN, PYTHONHOME=str(home)), capture_output=True, text=True, timeout=120)
    out = r.stdout + r.stderr
    assert 0 < r.returncode < 128, out                            # fmusim's error exit: no signal, no abort
    lines = [ln for ln in out.splitlines() if f"cannot start with PYTHONHOME={home} " in ln]
    assert len(lines) == 1, out
    assert "unset PYTHONHOME, or set it to the prefix of a Python installation" in lines[0], lines[0]
    assert "Fatal Python error" not in out, out


def test_an_fmu_missing_pythonfmus_library_is_an_fmi_error(built, tmp_path):
    """The shim has started Python (its thread runs the shim's code until exit) and then cannot load
    pythonfmu's library: an error, and the host exits normally."""
    import zipfile

    broken = tmp_path / "Manipulator3DOF.fmu"
    with zipfile.ZipFile(fmu_path("Manipulator3DOF")) as zin, zipfile.ZipFile(broken, "w") as zout:
        for item in zin.infolist():
            if not item.filename.endswith("/pythonfmu-export.so"):
                zout.writestr(item, zin.read(item.filename))
    r = subprocess.run([host("fmusim"), "--interface-type", "cs", "--stop-time", "0.01", str(broken)],
                       env=CLEAN, capture_output=True, text=True, timeout=120)
    out = r.stdout + r.stderr
    assert 0 < r.returncode < 128, out
    assert "cannot load pythonfmu-export.so next to the FMU binary" in out, out


def test_a_python_host_keeps_its_own_interpreter(built):
    """In a Python process (fmpy) the FMU uses the interpreter that is there: after a run the process
    maps exactly the libpython it started with (or none, for a static interpreter), though another
    CPython of the same version may be installed system-wide."""
    code = ("from fmpy import simulate_fmu\n"
            "def maps():\n"
            "    return sorted({ln.split()[-1] for ln in open('/proc/self/maps') if 'libpython' in ln})\n"
            "before = maps()\n"
            f"simulate_fmu({str(fmu_path('Manipulator3DOF'))!r}, stop_time=0.001)\n"
            "print(before == maps() and len(before) <= 1, before)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("True"), r.stdout


# --- FMI 3.0 editions in fmusim3 --------------------------------------------------------------------

def _read_fmi3_csv(path):
    """fmusim3's and fmpy's CSV of an FMI 3.0 FMU: {column: array}, an array variable's cell holding
    its elements separated by spaces (-> a 2-D array)."""
    lines = Path(path).read_text().splitlines()
    names = [n.strip('"') for n in lines[0].split(",")]
    rows = [ln.split(",") for ln in lines[1:] if ln]
    return {n: np.array([[float(x) for x in r[i].split()] for r in rows]) for i, n in enumerate(names)}


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmusim3_runs_each_fmi3_edition_and_agrees_with_fmpy(built, tmp_path, name):
    h = "1e-3"
    r = subprocess.run([host("fmusim3"), "--interface-type", "cs", "--stop-time", "0.3", "--output-interval", h,
                        "--output-file", str(tmp_path / "fmusim3.csv"), str(fmu3_path(name))],
                       env=CLEAN, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    p = subprocess.run([str(Path(sys.executable).parent / "fmpy"), "simulate", str(fmu3_path(name)), "--stop-time",
                        "0.3", "--output-interval", h, "--output-file", str(tmp_path / "fmpy.csv")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    a, b = _read_fmi3_csv(tmp_path / "fmusim3.csv"), _read_fmi3_csv(tmp_path / "fmpy.csv")
    assert len(a["time"]) == len(b["time"]) == 301
    common = [c for c in b if c in a and c != "time"]
    assert common and any(b[c].shape[1] == 3 for c in common)   # the joint vectors, as arrays
    for c in common:  # both print 16 significant digits of the same numbers
        assert np.max(np.abs(a[c] - b[c]) / np.maximum(1.0, np.abs(b[c]))) <= 1e-12, c


def test_fmusim3_no_usable_python_is_an_fmi_error_with_the_fix(built, tmp_path):
    for env, expected in ((dict(CLEAN, FTMANIP_LIBPYTHON=str(tmp_path / "libpython3.99.so.1.0")),
                           f"FTMANIP_LIBPYTHON={tmp_path / 'libpython3.99.so.1.0'} cannot be loaded"),
                          (dict(CLEAN, PYTHONHOME=str(tmp_path / "nonexistent")),
                           f"cannot start with PYTHONHOME={tmp_path / 'nonexistent'} ")):
        r = subprocess.run([host("fmusim3"), "--interface-type", "cs", "--stop-time", "0.01",
                            str(fmu3_path("Manipulator3DOF"))], env=env, capture_output=True, text=True, timeout=120)
        out = r.stdout + r.stderr
        assert 0 < r.returncode < 128, out          # an error, not a crash
        assert expected in out, out


def test_fmusim3_an_fmi3_edition_missing_its_slave_module_is_an_fmi_error(built, tmp_path):
    """Python has started (its thread runs until exit) and the slave cannot be imported: one line
    naming the module and the Python error, and the host exits normally (no hang at exit)."""
    import zipfile

    broken = tmp_path / "Manipulator3DOF.fmu"
    with zipfile.ZipFile(fmu3_path("Manipulator3DOF")) as zin, zipfile.ZipFile(broken, "w") as zout:
        for item in zin.infolist():
            if item.filename != "resources/Manipulator3DOF.py":
                zout.writestr(item, zin.read(item.filename))
    r = subprocess.run([host("fmusim3"), "--interface-type", "cs", "--stop-time", "0.01", str(broken)],
                       env=CLEAN, capture_output=True, text=True, timeout=120)
    out = r.stdout + r.stderr
    assert 0 < r.returncode < 128, out
    assert "cannot import the FMU's slave module Manipulator3DOF" in out and "ModuleNotFoundError" in out, out
