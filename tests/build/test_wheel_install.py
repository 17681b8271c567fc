"""ftmanip installed like any Python package: the wheel (built once, platform-tagged, holding the
native code and the FMU and SSP sources) in a fresh venv on a PATH with no C compiler, run from an
empty folder, gives the checkout's results bit for bit; its exported FMUs run in the reference
importer; an sdist on a machine with no compiler fails at install time in one line."""

from __future__ import annotations

import os
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

from ftmanip.fmi.handover import NATIVE_CONTRACT
from hosts import CLEAN, host

ROOT = Path(__file__).resolve().parents[2]


def _pip(*args, cwd=None, timeout=600):
    r = subprocess.run([sys.executable, "-m", "pip", *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    d = tmp_path_factory.mktemp("wheel")
    _pip("wheel", "--no-deps", "-q", "-w", str(d), str(ROOT))
    (whl,) = d.glob("ftmanip-*.whl")
    return whl


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory):
    """A fresh venv with the wheel and its core dependencies only (no extras)."""
    d = tmp_path_factory.mktemp("venv")
    subprocess.run([sys.executable, "-m", "venv", str(d / "venv")], check=True, timeout=300)
    r = subprocess.run([str(d / "venv" / "bin" / "pip"), "install", "-q", str(wheel)], capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return d / "venv"


def no_compiler_env(venv, home):
    """The venv's bin alone on PATH (no cc, gcc, ...), CC unset, no PYTHON* or LD_PRELOAD, a home of its own."""
    env = {k: v for k, v in CLEAN.items() if not k.startswith(("PYTHON", "CC", "XDG_", "FTMANIP_"))}
    env.update(PATH=str(venv / "bin"), HOME=str(home))
    return env


def ftmanip(venv, home, cwd, *args):
    cwd.mkdir(parents=True, exist_ok=True)
    return subprocess.run([str(venv / "bin" / "ftmanip"), *map(str, args)], cwd=cwd, env=no_compiler_env(venv, home),
                          capture_output=True, text=True, timeout=600)


def test_the_wheel_is_platform_tagged_and_carries_native_code_and_sources(wheel):
    assert wheel.name.endswith("-linux_x86_64.whl") and "-none-any" not in wheel.name
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"ftmanip/fmi/_shim/fmi2_status_shim.so", "ftmanip/fmi/_shim/shim.h", "ftmanip/fmi/_shim/fmi2_fast_path.c",
            "ftmanip/fmi/_shim/fmi3_front.so", "ftmanip/fmi/_shim/fmi3_front.c", "ftmanip/fmi/_shim/fmi3_front.h",
            "ftmanip/master/_kernel.so", "ftmanip/native.json", "ftmanip/native/toolchain.py",
            "ftmanip/sources/fmus/Manipulator3DOF/Manipulator3DOF.py",
            "ftmanip/sources/ssp/Manipulator_corrected/SystemStructure.ssd"} <= names
    assert not [n for n in names if n.endswith((".fmu", ".ssp"))]  # sources, not builds


def test_installed_runs_from_an_empty_folder_with_no_compiler_and_equals_the_checkout(venv, tmp_path):
    for tool in ("cc", "gcc", "clang"):
        assert not (venv / "bin" / tool).exists()
    home = tmp_path / "home"
    r = ftmanip(venv, home, tmp_path / "empty", "--version")
    want = f"native contract {NATIVE_CONTRACT}, native libraries built with contract {NATIVE_CONTRACT}"
    assert r.returncode == 0 and want in r.stdout, r.stdout
    r = ftmanip(venv, home, tmp_path / "empty", "run", "--stop-time", "0.5", "--output", "out.csv")
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # no warning: the C loop and the shim are the package's
    assert sorted(p.name for p in (tmp_path / "empty").iterdir()) == ["out.csv", "out.csv.json"]
    workspace = [p for p in (home / ".cache" / "ftmanip").iterdir()]
    assert len(workspace) == 1 and (workspace[0].stat().st_mode & 0o777) == 0o700
    assert (workspace[0] / "ssp" / "Manipulator_corrected.ssp").is_file()
    ref = subprocess.run([sys.executable, "-m", "ftmanip.cli", "run", "--stop-time", "0.5", "--output",
                          str(tmp_path / "checkout.csv")], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert ref.returncode == 0, ref.stderr
    assert (tmp_path / "empty" / "out.csv").read_bytes() == (tmp_path / "checkout.csv").read_bytes()
    r = ftmanip(venv, home, tmp_path / "empty", "run", "--stop-time", "0.5", "--output", "again.csv")
    assert r.returncode == 0 and "built " not in r.stdout, r.stdout   # the workspace's builds are reused
    assert (tmp_path / "empty" / "again.csv").read_bytes() == (tmp_path / "checkout.csv").read_bytes()


def test_the_workspace_is_checked_before_use(venv, tmp_path):
    home = tmp_path / "home"
    assert ftmanip(venv, home, tmp_path / "a", "build").returncode == 0
    (workspace,) = (home / ".cache" / "ftmanip").iterdir()
    script = workspace / "fmus" / "Manipulator3DOF" / "Manipulator3DOF.py"
    original = script.read_bytes()
    script.write_text("raise SystemExit('planted')\n")
    fmu = workspace / "fmus" / "FiniteTimeController.fmu"
    with zipfile.ZipFile(fmu) as z:
        members = {i.filename: z.read(i) for i in z.infolist()}
    members["binaries/linux64/FiniteTimeController.so"] = b"planted"  # another shim than the package's
    with zipfile.ZipFile(fmu, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    r = ftmanip(venv, home, tmp_path / "a", "run", "--stop-time", "0.01", "--output", "o.csv")
    assert r.returncode == 0, r.stderr
    assert script.read_bytes() == original                                  # the source restored
    assert f"built {fmu}" in r.stdout.splitlines() and "Manipulator3DOF.fmu" not in r.stdout  # the FMU rebuilt
    workspace.chmod(0o777)
    r = ftmanip(venv, home, tmp_path / "a", "run", "--stop-time", "0.01", "--output", "o.csv")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1 and "is writable by others (mode 777)" in lines[0], r.stderr
    workspace.chmod(0o700)


def test_a_missing_extra_or_checkout_is_one_line_naming_it(venv, tmp_path):
    home = tmp_path / "home"
    spec = tmp_path / "a" / "s.toml"
    spec.parent.mkdir()
    spec.write_text('systems = ["ssp/Manipulator_corrected.ssp"]\n')
    cases = {("sweep", spec, "--output", "r.parquet"): "the 'sweep' extra is not installed (no module dask): "
                                                        "pip install 'ftmanip[sweep]'",
             ("run", "--stop-time", "0.01", "--plot", "figs"): "--plot: the 'plot' extra is not installed",
             ("validate",): "the 'validate' extra is not installed (no module fmu_manipulation_toolbox)",
             ("docs", "--check"): "has no docs/ folder: ftmanip docs regenerates the documents of a checkout"}
    for args, want in cases.items():
        r = ftmanip(venv, home, tmp_path / "a", *args)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 1 and len(lines) == 1 and want in lines[0], r.stderr
    assert not (tmp_path / "a" / "figs").exists() and not (tmp_path / "a" / "r.parquet").exists()


def test_exported_fmus_run_in_fmusim_like_the_checkouts(venv, tmp_path, built):
    from ftmanip.build.project import FMU_NAMES, fmu_path

    home = tmp_path / "home"
    r = ftmanip(venv, home, tmp_path / "a", "export", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    readme = (tmp_path / "out" / "README.md").read_text()
    for name in FMU_NAMES:
        assert f"`{name}.fmu`" in readme
        runs = []
        for fmu in (tmp_path / "out" / f"{name}.fmu", fmu_path(name)):
            csv = tmp_path / f"{name}-{len(runs)}.csv"
            r = subprocess.run([host("fmusim"), "--interface-type", "cs", "--stop-time", "0.2", "--output-interval",
                                "1e-3", "--output-file", str(csv), str(fmu)], env=CLEAN, capture_output=True,
                               text=True, timeout=300)
            assert r.returncode == 0, r.stdout + r.stderr
            runs.append(csv.read_bytes())
        assert runs[0] == runs[1], name


def test_an_sdist_without_a_compiler_fails_at_install_in_one_line(venv, tmp_path):
    """The failure is at install time, never later: the line says what is missing."""
    code = "import sys; from setuptools import build_meta as b; print(b.build_sdist(sys.argv[1]))"
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path)], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    sdist = tmp_path / r.stdout.split()[-1]
    with tarfile.open(sdist) as tf:
        names = tf.getnames()
    assert any(n.endswith("src/ftmanip/master/_kernel.c") for n in names)
    assert any(n.endswith("fmus/Manipulator3DOF/Manipulator3DOF.py") for n in names)
    env = dict(no_compiler_env(venv, tmp_path / "home"), HOME=os.environ.get("HOME", ""))  # pip's own cache
    r = subprocess.run([str(venv / "bin" / "pip"), "install", "--no-deps", str(sdist)], env=env,
                       capture_output=True, text=True, timeout=600)
    out = r.stdout + r.stderr
    assert r.returncode != 0, out
    lines = [ln.strip() for ln in out.splitlines() if "ftmanip: no C compiler found" in ln]
    assert len(lines) == 1, out
    assert "install gcc (or set CC), or install a prebuilt ftmanip wheel" in lines[0]
    assert os.path.basename(sdist).startswith("ftmanip-")
