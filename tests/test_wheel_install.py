"""The package works installed from a wheel, not only as an editable checkout: run from a folder
holding the sources (fmus/, ssp/), it builds the FMUs and SSPs there and co-simulates; the
library runs without any checkout."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel_site(tmp_path_factory):
    """The project's wheel unpacked into a folder put first on PYTHONPATH (its dependencies are
    this interpreter's)."""
    d = tmp_path_factory.mktemp("wheel")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
                        "-w", str(d / "dist"), str(ROOT)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    (whl,) = (d / "dist").glob("ftmanip-*.whl")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(d / "site"),
                        str(whl)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return d / "site"


def _run(site, cwd, *args):
    env = dict(os.environ, PYTHONPATH=str(site))
    env.pop("FTMANIP_ROOT", None)
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def test_library_runs_from_the_wheel_without_a_checkout(wheel_site, tmp_path):
    r = _run(wheel_site, tmp_path, "-c",
             "import ftmanip, ftmanip.reference as R, ftmanip.systems as S; print(ftmanip.__file__); "
             "print(len(R.simulate(S.get('corrected'), stop_time=0.01)))")
    assert r.returncode == 0, r.stderr
    where, rows = r.stdout.split()
    assert Path(where).is_relative_to(wheel_site) and rows == "11"


def test_cli_builds_and_runs_from_a_source_folder(wheel_site, tmp_path):
    src = tmp_path / "sources"
    ignore = shutil.ignore_patterns("*.fmu", "*.ssp", "__pycache__")
    shutil.copytree(ROOT / "fmus", src / "fmus", ignore=ignore)
    shutil.copytree(ROOT / "ssp", src / "ssp", ignore=ignore)
    r = _run(wheel_site, src, "-m", "ftmanip", "run", "--stop-time", "0.05", "--output", "out.csv")
    assert r.returncode == 0, r.stderr
    assert (src / "ssp" / "Manipulator_corrected.ssp").is_file()
    assert len((src / "out.csv").read_text().splitlines()) == 52
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    r = _run(wheel_site, elsewhere, "-m", "ftmanip", "build")
    assert r.returncode == 1 and "no ftmanip checkout here" in r.stderr and "Traceback" not in r.stderr
