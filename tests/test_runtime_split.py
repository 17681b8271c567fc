"""The FMUs carry ftmanip's runtime (the laws, the FMI runtime and what they import) and nothing of
the tooling (master, sweep, report, CLI, build): the split is pinned by the import closure."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest

from ftmanip.core import layout
from ftmanip.build.project import FMU_NAMES, fmu_path
from ftmanip.fmi import _guard
from ftmanip.build.fmu import build_fmu, compute_build_id, default_package_dir, runtime_closure

PKG = default_package_dir()
RUNTIME = set(_guard.FTMANIP_RUNTIME)
TOOLING = ("master/", "sweep/", "progress.py", "report.py", "cli.py", "build.py", "fmi/build.py", "fmi/validate.py",
           "crosscheck.py", "studies.py", "plot.py", "ssp.py", "external.py", "reference.py", "native.py")


def scripts():
    return [layout.fmu_dir() / n / f"{n}.py" for n in FMU_NAMES]


def test_the_runtime_is_exactly_what_the_fmus_import():
    # the scripts, and what the FMI 3.0 editions' front end imports by name (fmi/_shim/fmi3_front.c)
    closure = runtime_closure([p.read_text() for p in scripts()] + ["import ftmanip.fmi.fmi3"], PKG)
    assert closure | {"fmi/_guard.py"} == RUNTIME  # no module missing, none carried for nothing


def test_the_runtime_imports_no_tooling_module():
    closure = runtime_closure([(PKG / rel).read_text() for rel in RUNTIME], PKG)
    assert closure <= RUNTIME, closure - RUNTIME
    assert not [rel for rel in RUNTIME if rel.startswith(TOOLING)]


def test_a_slave_script_importing_the_tooling_is_refused_at_build(tmp_path):
    script = tmp_path / "Bad.py"
    script.write_text((layout.fmu_dir() / "ReferenceTrajectory" / "ReferenceTrajectory.py").read_text()
                      + "\ndef _later():\n    from ftmanip import sweep  # noqa: F401\n")
    with pytest.raises(OSError, match=r"^Bad.py imports ftmanip modules that FMUs do not carry \(.*\bsweep/__init__\.py\b"):
        build_fmu(script, tmp_path / "out")


def test_an_edit_of_the_tooling_leaves_the_build_id_and_one_of_the_runtime_changes_it(tmp_path):
    pkg = tmp_path / "ftmanip"
    shutil.copytree(PKG, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    before = compute_build_id(pkg)
    assert before == compute_build_id(PKG)
    for rel in ("master/run.py", "sweep/execution.py", "report.py", "cli.py", "build.py", "progress.py"):
        with open(pkg / rel, "a") as f:
            f.write("\n# an edit\n")
    assert compute_build_id(pkg) == before
    with open(pkg / "plant.py", "a") as f:
        f.write("\n# an edit\n")
    assert compute_build_id(pkg) != before


@pytest.mark.parametrize("name", FMU_NAMES)
def test_each_fmu_bundles_the_runtime_only(built, name):
    with zipfile.ZipFile(fmu_path(name)) as z:
        bundled = {n[len("resources/ftmanip/"):] for n in z.namelist() if n.startswith("resources/ftmanip/")}
    assert bundled == RUNTIME | {_guard.FTMANIP_BUILD_ID_FILE}


def test_the_runtime_needs_nothing_but_the_standard_library_and_pythonfmu():
    """An FMU runs in any CPython >= 3.8 host: what it carries imports no numpy, no fmpy, ..."""
    import ast
    import sys

    foreign = set()
    for rel in RUNTIME:
        for node in ast.walk(ast.parse((PKG / rel).read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
            foreign |= {n.split(".")[0] for n in names} - set(sys.stdlib_module_names) - {"ftmanip", "pythonfmu"}
    assert not foreign, foreign
