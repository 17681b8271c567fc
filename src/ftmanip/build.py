"""``ftmanip build``: the FMUs from fmus/<Name>/<Name>.py and the SSPs from ssp/.

Built files are not committed; they are rebuilt whenever their sources change: an FMU is stale if
the ftmanip runtime it bundles (``ftmanip.fmi._guard.FTMANIP_RUNTIME``), its slave script or its
status shim differ from the package's.  In an installed wheel the root is the workspace of
``ftmanip.layout``, which also says where every source and built file is.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

from . import layout
from .layout import fmu_path
from .ssp import build_ssps, validate_ssp
from .systems import FMU_NAMES as COMPONENT_FMUS

# every FMU built from fmus/<Name>/<Name>.py: the components of the systems, then ClosedLoop (the
# corrected system in one FMU, for hosts that take a single FMU)
FMU_NAMES = (*COMPONENT_FMUS, "ClosedLoop")


def _require_checkout():
    src = layout.fmu_dir() / FMU_NAMES[0] / f"{FMU_NAMES[0]}.py"
    if not src.is_file():
        raise OSError(f"{src.parent}: FMU sources not found (ftmanip build needs a source checkout)")


def fmu_is_current(name: str) -> bool:
    from .fmi.build import compute_build_id, default_package_dir, shim_library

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
    """Yield (path, built) for every FMU."""
    from .fmi.build import build_fmu, require_pythonfmu

    _require_checkout()
    require_pythonfmu()  # checked even when nothing is stale
    for name in FMU_NAMES:
        if force or not fmu_is_current(name):
            yield build_fmu(layout.fmu_dir() / name / f"{name}.py", layout.fmu_dir()), True
        else:
            yield fmu_path(name), False


def build_all(force: bool = False):
    """Yield (path, built) for every FMU and SSP."""
    results = list(build_fmus(force))
    yield from results
    fmus_changed = any(built for _, built in results)
    yield from build_ssps(force=force or fmus_changed)


def validate_paths(paths) -> list[str]:
    """Findings for FMUs and SSPs (empty when all is clean), one line each, prefixed by the file."""
    from .fmi.validate import validate_fmu

    if not paths:
        paths = sorted(layout.fmu_dir().glob("*.fmu")) + sorted(layout.ssp_dir().glob("*.ssp"))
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
