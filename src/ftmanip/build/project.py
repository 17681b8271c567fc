"""``ftmanip build``: the FMUs from fmus/<Name>/<Name>.py and the SSPs from ssp/.

Built files are not committed; they are rebuilt whenever their sources change: an FMU is stale if
the ftmanip runtime it bundles (``ftmanip.build.fmu.runtime_files``), its slave script or its
status shim differ from the package's.  In an installed wheel the root is the workspace of
``ftmanip.core.layout``, which also says where every source and built file is.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

from ftmanip.core import layout
from ftmanip.core.layout import fmu3_path, fmu_path
from ftmanip.build.ssp import build_ssps, validate_ssp
from ftmanip.systems.catalogue import FMU_NAMES as COMPONENT_FMUS

# every FMU built from fmus/<Name>/<Name>.py: the components of the systems, then ClosedLoop (the
# corrected system in one FMU, for hosts that take a single FMU)
FMU_NAMES = (*COMPONENT_FMUS, "ClosedLoop")


def _require_checkout():
    src = layout.fmu_dir() / FMU_NAMES[0] / f"{FMU_NAMES[0]}.py"
    if not src.is_file():
        raise OSError(f"{src.parent}: FMU sources not found (ftmanip build needs a source checkout)")


def fmu3_is_current(name: str) -> bool:
    """The FMI 3.0 edition exists, carries the FMI 2.0 edition's resources and the package's front end."""
    from ftmanip.build.fmu3 import PLATFORM, front_library

    path, path2 = fmu3_path(name), fmu_path(name)
    if not (path.is_file() and path2.is_file()):
        return False
    try:
        with zipfile.ZipFile(path) as z3, zipfile.ZipFile(path2) as z2:
            same = (z3.read("resources/ftmanip/_fmu_build_id.txt") == z2.read("resources/ftmanip/_fmu_build_id.txt")
                    and z3.read(f"resources/{name}_ftimpl.py") == z2.read(f"resources/{name}_ftimpl.py"))
            front = z3.read(f"binaries/{PLATFORM}/{name}.so")
    except (KeyError, zipfile.BadZipFile, OSError):
        return False
    return same and front == front_library().read_bytes()


def fmu_is_current(name: str) -> bool:
    from ftmanip.build.fmu import compute_build_id, default_package_dir, shim_library

    path = fmu_path(name)
    if not path.is_file():
        return False
    script = (layout.fmu_dir() / name / f"{name}.py").read_bytes()
    shim = shim_library()
    try:
        with zipfile.ZipFile(path) as z:
            bundled_id = z.read("resources/ftmanip/_fmu_build_id.txt").decode().strip()
            bundled_script = z.read(f"resources/{name}_ftimpl.py")
            bundled_shim = z.read(f"binaries/linux64/{name}.so") if shim is not None else None
    except (KeyError, zipfile.BadZipFile, OSError):
        return False
    return (bundled_id == compute_build_id(default_package_dir()) and bundled_script == script
            and (shim is None or bundled_shim == shim.read_bytes()))


def build_fmus(force: bool = False):
    """Yield (path, built) for every FMU: each FMI 2.0 edition, then (on Linux) its FMI 3.0 edition."""
    from ftmanip.build.fmu import build_fmu, require_pythonfmu
    from ftmanip.build.fmu3 import build_fmu3
    from ftmanip.native import libraries as native

    _require_checkout()
    require_pythonfmu()  # checked even when nothing is stale
    for name in FMU_NAMES:
        script = layout.fmu_dir() / name / f"{name}.py"
        built = force or not fmu_is_current(name)
        yield (build_fmu(script, layout.fmu_dir()) if built else fmu_path(name)), built
        if native.supported():
            if built or not fmu3_is_current(name):
                yield build_fmu3(fmu_path(name), script, fmu3_path(name).parent), True
            else:
                yield fmu3_path(name), False


def build_all(force: bool = False):
    """Yield (path, built) for every FMU and SSP."""
    results = list(build_fmus(force))
    yield from results
    fmus_changed = any(built for _, built in results)
    yield from build_ssps(force=force or fmus_changed)
    from ftmanip.native import libraries as native

    if native.supported():
        from ftmanip.build.ssp import build_ssps3

        yield from build_ssps3(force=force or fmus_changed)


def validate_paths(paths) -> list[str]:
    """Findings for FMUs and SSPs (empty when all is clean), one line each, prefixed by the file."""
    from ftmanip.build.validate import validate_fmu

    if not paths:
        paths = (sorted(layout.fmu_dir().glob("*.fmu")) + sorted(layout.fmu_dir().glob("3.0/*.fmu"))
                 + sorted(layout.ssp_dir().glob("*.ssp")) + sorted(layout.ssp_dir().glob("3.0/*.ssp")))
        if not paths:
            return ["nothing to validate: run ftmanip build first"]
    findings = []
    for p in map(Path, paths):
        if not p.exists():
            findings.append(f"{p}: no such file")
        elif p.suffix == ".fmu":
            findings += [f"{p}: {f}" for f in validate_fmu(p)]
        elif p.suffix == ".ssp":
            findings += [f"{p}: {f}" for f in validate_ssp(p)]
        else:
            findings.append(f"{p}: not an .fmu or .ssp file")
    return findings
