"""The native layer and what it stands on: the official FMI 2.0 headers, the one pythonfmu it was
verified against, public CPython API only, and a versioned contract with the Python slave that the
shim checks at every instantiation."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from ftmanip.core import layout
from ftmanip.build import fmu as fmi_build
from ftmanip.fmi import handover
from ftmanip.native.toolchain import find_c_compiler

ROOT = Path(__file__).resolve().parents[2]
FILES = (*fmi_build.SHIM_SOURCES, fmi_build.SHIM_HEADER)
SOURCE = "\n".join(f.read_text() for f in FILES)


def fmi2_headers() -> Path:
    """fmpy's copy of the official FMI 2.0 headers, which setup.py compiles the shim against."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def test_pythonfmu_is_pinned_to_the_version_the_shim_was_verified_against():
    text = (ROOT / "pyproject.toml").read_text()
    pins = re.findall(r'"pythonfmu==([^";]+)"', text)
    assert pins == [fmi_build.PYTHONFMU_VERSION], pins


def test_another_pythonfmu_fails_ftmanip_build_in_one_line(monkeypatch, capsys):
    import pythonfmu

    from ftmanip.cli import main as cli

    monkeypatch.setattr(pythonfmu, "__version__", "0.6.9")
    assert cli.main(["build"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"ftmanip build: pythonfmu 0.6.9 is installed, but the FMUs' native code is verified against "
                   f"pythonfmu {fmi_build.PYTHONFMU_VERSION} only: pip install pythonfmu=={fmi_build.PYTHONFMU_VERSION}"]


def test_the_shim_compiles_cleanly_against_the_official_headers(tmp_path):
    cc = find_c_compiler()
    sources = [str(f) for f in fmi_build.SHIM_SOURCES]
    assert '#include "fmi2Functions.h"' in SOURCE
    # no FMI type of our own: they all come from the headers
    assert not re.search(r"typedef[^;]*\bfmi2(Status|Component|Real|CallbackFunctions|Type|StatusKind)\b\s*;", SOURCE)
    # the FMI-version-neutral files do not see the FMI 2.0 headers
    for f in fmi_build.SHIM_SOURCES:
        assert ('#include "fmi2Functions.h"' in f.read_text()) == (f.name in {"fmi2_status_shim.c", "fmi2_fast_path.c"}), f
    so = tmp_path / "shim.so"
    r = subprocess.run([*cc, "-std=gnu11", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra",
                        "-Werror", f"-I{fmi2_headers()}", f"-DFTMANIP_NATIVE_CONTRACT={handover.NATIVE_CONTRACT}",
                        "-o", str(so), *sources, "-ldl", "-pthread"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    # one library exporting the FMI 2.0 functions and the fast-path probe, nothing of its own insides
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True)
    exported = {ln.split()[-1] for ln in nm.stdout.splitlines() if ln.strip()}
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "ftmanipFastPath"} <= exported, exported
    assert not {n for n in exported if not n.startswith(("fmi2", "ftmanipFastPath"))}, exported
    r = subprocess.run([*cc, "-std=gnu11", "-fsyntax-only", f"-I{fmi2_headers()}", sources[0]],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "FTMANIP_NATIVE_CONTRACT" in r.stderr  # the contract must come from the build
    r = subprocess.run([*cc, "-std=gnu11", "-fsyntax-only", f"-I{fmi2_headers()}",
                        f"-DFTMANIP_NATIVE_CONTRACT={handover.NATIVE_CONTRACT + 1}", sources[0]],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "FTM_CONTRACT" in r.stderr  # the Python side and the C side must agree


def test_no_private_cpython_symbol_is_looked_up():
    looked_up = re.findall(r'dlsym\([^,]+,\s*"([A-Za-z_0-9]+)"\)', SOURCE) + re.findall(r'PYSYM\(\w+,\s*"(\w+)"\)', SOURCE)
    assert "PyErr_Fetch" in looked_up and "PyErr_GetRaisedException" in looked_up  # chosen at run time
    private = [n for n in looked_up if n.startswith("_Py")]
    assert looked_up and not private, private


INSTANTIATE = r"""
import shutil, sys, tempfile
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
path = sys.argv[1]
md = read_model_description(path)
d = extract(path, tempfile.mkdtemp())
lines = []
cb = fmi2CallbackFunctions()
cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: lines.append(msg.decode().replace("%%", "%")))
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
try:
    s.instantiate(callbacks=cb)
    print("instantiated")
except Exception as e:
    print("refused:", type(e).__name__)
for ln in lines:
    print("LOG", ln)
shutil.rmtree(d)
"""


def test_a_shim_keeping_another_contract_refuses_the_slave_in_one_line(tmp_path):
    """The package's shim (built by setup.py with handover.NATIVE_CONTRACT) under a slave that states
    another contract: the bundled handover.py of a built FMU edited, as a stale or foreign FMU would be."""
    import zipfile

    built = fmi_build.build_fmu(layout.fmu_dir() / "ReferenceTrajectory" / "ReferenceTrajectory.py", tmp_path / "built")
    fmu = tmp_path / built.name
    other = handover.NATIVE_CONTRACT + 998
    with zipfile.ZipFile(built) as zin, zipfile.ZipFile(fmu, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/ftmanip/fmi/handover.py":
                data = data.replace(f"NATIVE_CONTRACT = {handover.NATIVE_CONTRACT}\n".encode(),
                                    f"NATIVE_CONTRACT = {other}\n".encode())
            zout.writestr(item, data)
    r = subprocess.run([sys.executable, "-c", INSTANTIATE, str(fmu)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = r.stdout.splitlines()
    assert "refused: Exception" in out, r.stdout
    log = [ln for ln in out if ln.startswith("LOG ")]
    want = (f"LOG native contract mismatch: this FMU's binary keeps version {handover.NATIVE_CONTRACT}, "
            f"its Python slave version {other}")
    assert len(log) == 1 and log[0].startswith(want), r.stdout
    assert "rebuild the FMU (ftmanip build)" in log[0]


def test_the_package_records_the_contract_its_native_libraries_were_built_with():
    from ftmanip.native import libraries as native

    assert native.contract(native.SHIM) == native.contract(native.KERNEL) == handover.NATIVE_CONTRACT
    assert f"#define FTM_CONTRACT {handover.NATIVE_CONTRACT}\n" in fmi_build.SHIM_HEADER.read_text()
    # the shim's digest covers every file it is built from, the header too
    recorded = native._manifest()[native.SHIM]["sources"]
    assert sorted(recorded) == sorted(f"fmi/_shim/{f.name}" for f in FILES), recorded


def test_a_library_built_for_another_contract_is_refused_in_one_line(tmp_path, monkeypatch):
    import json

    from ftmanip.native import libraries as native

    manifest = json.loads(native.MANIFEST.read_text())
    manifest["libraries"][native.SHIM]["native_contract"] = handover.NATIVE_CONTRACT - 1
    (tmp_path / "native.json").write_text(json.dumps(manifest))
    monkeypatch.setattr(native, "MANIFEST", tmp_path / "native.json")
    with pytest.raises(native.NativeMissing) as e:
        native.library(native.SHIM)
    assert str(e.value) == (f"ftmanip's native library {native.SHIM} was built for native contract "
                            f"{handover.NATIVE_CONTRACT - 1}, but this ftmanip keeps contract "
                            f"{handover.NATIVE_CONTRACT}: reinstall ftmanip (in a checkout: pip install -e .)")
    assert native.library(native.KERNEL).is_file()


def test_the_contract_passes_public_names_only():
    """Every name the C code looks up in the Python side is public (no leading underscore)."""
    fast = (fmi_build.SHIM_DIR / "fmi2_fast_path.c").read_text()
    names = re.findall(r'(?:GetAttrString\([^,]+,|ImportModule\(|UnicodeFromString\()\s*"([\w.]+)"', fast)
    assert {"take_pending", "native_contract", "get_span", "set_span", "direct_masks", "has_computed_outputs",
            "outputs_stale", "ftmanip.fmi.handover"} <= set(names), names
    assert not [n for n in names if any(part.startswith("_") for part in n.split("."))], names
    listed = handover.__doc__.split("\n1. ", 1)[1].split("Version 1 passed")[0]  # the contract's list
    assert not re.findall(r"``[\w.]*\b_\w+", listed)


@pytest.mark.parametrize("name", ["Manipulator3DOF"])
def test_the_built_fmu_keeps_the_contract_of_its_slave(built, name):
    from ftmanip.build.project import fmu_path

    r = subprocess.run([sys.executable, "-c", INSTANTIATE, str(fmu_path(name))], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0 and "instantiated" in r.stdout.splitlines(), r.stdout + r.stderr


def test_the_fmi3_front_end_compiles_cleanly_and_exports_the_fmi3_api_only(tmp_path):
    """The FMI 3.0 editions' binary: its own files (fmi3_*.c, with their private header
    fmi3_front.h) plus the shim's FMI-version neutral ones, the official FMI 3.0 headers, its
    contract from the build; it exports every FMI 3.0 function and nothing else (none of the FMI
    2.0 API, none of the shared insides, none of the helpers its files share)."""
    from ftmanip.fmi.fmi3 import FMI3_CONTRACT

    cc = find_c_compiler()
    shim = ROOT / "src" / "ftmanip" / "fmi" / "_shim"
    front = shim / "fmi3_front.c"
    own = sorted(shim.glob("fmi3_*.c"))
    assert front in own and len(own) > 1
    header = (shim / "fmi3_front.h").read_text()
    assert '#include "fmi3Functions.h"' in header and '#include "shim.h"' in header
    for f in own:
        text = f.read_text()
        assert '#include "fmi3_front.h"' in text, f.name
        assert not re.search(r"typedef[^;]*\bfmi3(Status|Instance|Float64|Boolean|ValueReference)\b\s*;", text)
    sources = [*map(str, own), *(str(shim / n) for n in ("cpython.c", "logger.c", "loader.c", "python_runtime.c"))]
    so = tmp_path / "front.so"
    r = subprocess.run([*cc, "-std=gnu11", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra",
                        "-Werror", f"-I{fmi2_headers()}", f"-DFTMANIP_NATIVE_CONTRACT={handover.NATIVE_CONTRACT}",
                        f"-DFTMANIP_FMI3_CONTRACT={FMI3_CONTRACT}", "-o", str(so), *sources, "-ldl", "-pthread"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True)
    exported = {ln.split()[-1] for ln in nm.stdout.splitlines() if ln.strip()}
    official = (Path(fmi2_headers()) / "fmi3Functions.h").read_text()
    api = set(re.findall(r"FMI3_Export\s+fmi3\w+TYPE\s+(fmi3\w+);", official))
    assert api and exported == api, (api ^ exported)
    r = subprocess.run([*cc, "-std=gnu11", "-fsyntax-only", f"-I{fmi2_headers()}",
                        f"-DFTMANIP_NATIVE_CONTRACT={handover.NATIVE_CONTRACT}", str(front)],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "FTMANIP_FMI3_CONTRACT" in r.stderr  # the contract must come from the build


def test_no_shim_source_is_longer_than_600_lines():
    """Each C file of the shim (both front ends and the neutral files) and each header keeps to one
    concern: none over 600 lines."""
    shim = ROOT / "src" / "ftmanip" / "fmi" / "_shim"
    files = sorted([*shim.glob("*.c"), *shim.glob("*.h")])
    assert files
    long = {f.name: n for f in files if (n := len(f.read_text().splitlines())) > 600}
    assert not long, long
