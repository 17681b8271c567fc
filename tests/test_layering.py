"""The package's shape (benchmarks/bench_layering.py): the layers are its folders, in the order of
``ftmanip.LAYERS``; no import cycle, no import against that order (the master knows no model, no
system, no tooling; nothing below the tooling imports it), no module outside a layer folder, and
paths from ftmanip.core.layout only."""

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
        f.write("\n\ndef _later():\n    from ..analysis.sweep.execution import sweep  # noqa: F401\n")
    a = layering.analyse(pkg)
    assert ("master.algorithm", "analysis.sweep.execution") in [(m, t) for m, t, _, lazy in a["upward"] if lazy]
    assert any({"master.algorithm", "analysis.sweep.execution"} <= set(c) for c in a["cycles"])
    assert a["eager_cycles"] == []  # lazy: no cycle at import time


def test_the_layers_are_the_folders(layering, tmp_path):
    """Every folder of the package is a layer (or lies in one), and a module outside the layer
    folders, or in a folder the layering does not name, is refused."""
    import ftmanip

    a = layering.analyse(SRC)
    assert {d.split("/")[0] for d in a["folders"] if d} == set(ftmanip.LAYERS)
    pkg = tmp_path / "ftmanip"
    shutil.copytree(SRC, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.so", "sources"))
    (pkg / "helpers.py").write_text("X = 1\n")
    (pkg / "extra").mkdir()
    (pkg / "extra" / "__init__.py").write_text("")
    assert layering.analyse(pkg)["unlayered"] == ["extra", "helpers"]


def test_a_model_importing_a_system_is_upward(layering, tmp_path):
    pkg = tmp_path / "ftmanip"
    shutil.copytree(SRC, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.so", "sources"))
    with open(pkg / "models" / "plant.py", "a") as f:
        f.write("\nfrom ftmanip.systems import signals  # noqa: E402,F401\n")
    a = layering.analyse(pkg)
    assert [(m, t, lazy) for m, t, _, lazy in a["upward"]] == [("models.plant", "systems.signals", False)]


def test_no_module_hands_out_paths_but_layout():
    """No module ``__getattr__`` (a path computed on attribute access) outside ftmanip.fmi's lazy
    exports, and no module-level path constants in ftmanip.build.project."""
    import ftmanip.build.project as build

    for name in ("FMU_DIR", "SSP_DIR", "ROOT"):
        assert not hasattr(build, name), name
    getattrs = sorted(str(p.relative_to(SRC)) for p in SRC.rglob("*.py") if "\ndef __getattr__(" in p.read_text())
    assert getattrs == ["fmi/__init__.py"]


def test_the_readme_layout_is_the_trees():
    """The README's table of the packages is generated from the tree (``ftmanip docs --only layout``):
    one row per package, in layer order, each saying what lives there."""
    import re

    from ftmanip.analysis.report import layout_table

    readme = (ROOT / "README.md").read_text()
    block = re.search(r"<!-- ftmanip docs: layout -->\n(.*?)\n<!-- end -->", readme, re.S)
    assert block and block.group(1) == layout_table()
    packages = sorted(p.parent.relative_to(SRC).as_posix() for p in SRC.rglob("__init__.py")
                      if "__pycache__" not in p.parts and p.parent != SRC)
    rows = re.findall(r"^\| `([\w/]+)/` \| (.+?) \|", block.group(1), re.M)
    assert sorted(r for r, _ in rows) == packages
    assert all(len(text) > 20 for _, text in rows)


def test_no_source_file_is_over_600_lines():
    sizes = {str(p.relative_to(SRC)): len(p.read_text(errors="replace").splitlines())
             for p in SRC.rglob("*") if p.suffix in (".py", ".c", ".h") and "sources" not in p.parts}
    assert len(sizes) > 80 and not {f: n for f, n in sizes.items() if n > 600}
