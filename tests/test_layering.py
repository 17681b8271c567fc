"""The package's shape (benchmarks/bench_layering.py): no import cycle, no import against the
declared layering (the master knows no law, no system, no tooling; nothing below the tooling
imports it), every module placed in a layer, and paths from ftmanip.core.layout only."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "ftmanip"


@pytest.fixture(scope="module")
def layering():
    spec = importlib.util.spec_from_file_location("bench_layering", ROOT / "benchmarks" / "bench_layering.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_no_cycle_no_upward_import_every_module_layered(layering):
    a = layering.analyse(SRC)
    assert len(a["modules"]) > 40  # the graph is the package's, not an empty one
    assert a["cycles"] == [] and a["upward"] == [] and a["unlayered"] == []


def test_the_analysis_finds_a_lazy_upward_import_and_the_cycle_it_makes(layering, tmp_path):
    """The check can fail: a copy of the package whose master imports the tooling inside a function
    (as master/run.py once took its progress bar from the reference) shows it, and the cycle."""
    pkg = tmp_path / "ftmanip"
    shutil.copytree(SRC, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.so", "sources"))
    with open(pkg / "master" / "algorithm.py", "a") as f:
        f.write("\n\ndef _later():\n    from ..sweep.execution import sweep  # noqa: F401\n")
    a = layering.analyse(pkg)
    assert ("master.algorithm", "sweep.execution") in [(m, t) for m, t, _, lazy in a["upward"] if lazy]
    assert any({"master.algorithm", "sweep.execution"} <= set(c) for c in a["cycles"])
    assert a["eager_cycles"] == []  # lazy: no cycle at import time


def test_no_module_hands_out_paths_but_layout():
    """No module ``__getattr__`` (a path computed on attribute access) outside ftmanip.fmi's lazy
    exports, and no module-level path constants in ftmanip.build.project."""
    import ftmanip.build.project as build

    for name in ("FMU_DIR", "SSP_DIR", "ROOT"):
        assert not hasattr(build, name), name
    getattrs = sorted(str(p.relative_to(SRC)) for p in SRC.rglob("*.py") if "\ndef __getattr__(" in p.read_text())
    assert getattrs == ["fmi/__init__.py"]
