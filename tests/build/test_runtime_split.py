"""The FMUs carry ftmanip's runtime, the import closure of the slave scripts computed at build time,
and nothing of the build tooling, the analysis, the master or the CLI; editing tooling data (the
cross-check experiments, the README's summaries) or adding a system leaves every build id as it is."""

from __future__ import annotations

import shutil
import zipfile

import pytest

from ftmanip.core import layout
from ftmanip.build.project import FMU_NAMES, fmu_path
from ftmanip.fmi import _guard
from ftmanip.build.fmu import build_fmu, compute_build_id, default_package_dir, runtime_closure, runtime_files

PKG = default_package_dir()
RUNTIME = set(runtime_files(PKG))
# the layers an FMU never carries
TOOLING = ("build/", "analysis/", "master/", "cli/", "native/")


def scripts():
    return [layout.fmu_dir() / n / f"{n}.py" for n in FMU_NAMES]


def test_the_runtime_is_exactly_what_the_fmus_import():
    # the scripts, and what the FMI 3.0 editions' front end imports by name (fmi/_shim/fmi3_front.c)
    closure = runtime_closure([p.read_text() for p in scripts()] + ["import ftmanip.fmi.fmi3"], PKG)
    assert closure | {"__init__.py", "fmi/_guard.py"} == RUNTIME  # no module missing, none carried for nothing
    assert {"models/plant.py", "fmi/kind_slave.py", "systems/loop.py"} <= RUNTIME  # the closure is not empty


def test_the_runtime_reaches_no_tooling_layer():
    closure = runtime_closure([(PKG / rel).read_text() for rel in RUNTIME], PKG)
    assert closure <= RUNTIME, closure - RUNTIME
    assert not [rel for rel in RUNTIME if rel.startswith(TOOLING)]
    # nor the tooling data: the cross-check experiments, the systems' catalogue, the kinds' registry
    assert not RUNTIME & {"build/crosscheck_experiments.py", "systems/catalogue.py", "models/registry.py"}


def test_the_closure_follows_the_scripts(tmp_path):
    """A script importing one more module puts it in the runtime: the list is computed, not kept."""
    extra = tmp_path / "Extra" / "Extra.py"
    extra.parent.mkdir()
    extra.write_text("from ftmanip.systems import catalogue  # noqa: F401\n")
    files = runtime_files(PKG, [*scripts(), extra])
    assert "systems/catalogue.py" in set(files) - RUNTIME
    assert set(files) - RUNTIME == set(runtime_closure([extra.read_text()], PKG)) - RUNTIME


def test_a_slave_script_importing_the_tooling_is_refused_at_build(tmp_path):
    script = tmp_path / "Bad.py"
    script.write_text((layout.fmu_dir() / "ReferenceTrajectory" / "ReferenceTrajectory.py").read_text()
                      + "\ndef _later():\n    from ftmanip.analysis import sweep  # noqa: F401\n")
    with pytest.raises(OSError, match=r"^Bad.py imports ftmanip modules that FMUs do not carry \(.*\banalysis/sweep/__init__\.py\b"):
        build_fmu(script, tmp_path / "out")


def test_tooling_data_and_a_new_system_leave_the_build_id(tmp_path):
    """Rewording a cross-check experiment or a README summary, or adding a system to the catalogue,
    changes no file an FMU carries: the build id of every FMU stays."""
    pkg = tmp_path / "ftmanip"
    shutil.copytree(PKG, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    before = compute_build_id(pkg)
    edits = {
        "build/crosscheck_experiments.py": ("the start-up hold", "the start-up hold (reworded)"),
        "analysis/report.py": ("quantized, noisy, delayed", "quantized, noisy and delayed"),
        "systems/catalogue.py": ("# every FMU some system uses",
                                 "SYSTEMS['Manipulator_another'] = closed_loop(CORRECTED, name='Manipulator_another')\n"
                                 "# every FMU some system uses"),
    }
    for rel, (old, new) in edits.items():
        text = (pkg / rel).read_text()
        assert old in text, rel
        (pkg / rel).write_text(text.replace(old, new, 1))
    assert compute_build_id(pkg) == before


def test_an_edit_of_the_tooling_leaves_the_build_id_and_one_of_the_runtime_changes_it(tmp_path):
    pkg = tmp_path / "ftmanip"
    shutil.copytree(PKG, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    before = compute_build_id(pkg)
    assert before == compute_build_id(PKG)
    for rel in ("master/run.py", "analysis/sweep/execution.py", "analysis/report.py", "cli/main.py",
                "build/project.py", "core/progress.py"):
        with open(pkg / rel, "a") as f:
            f.write("\n# an edit\n")
    assert compute_build_id(pkg) == before
    with open(pkg / "models/plant.py", "a") as f:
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
