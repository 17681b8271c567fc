"""``ftmanip build``: the FMUs from fmus/<Name>/<Name>.py and the SSPs from ssp/.

Built files are not committed; they are rebuilt whenever their sources change: an FMU is stale if
the ftmanip sources it bundles or its slave script differ from the checkout's.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FMU_DIR = ROOT / "fmus"
SSP_DIR = ROOT / "ssp"
FMU_NAMES = ("Manipulator3DOF", "FiniteTimeController", "ReferenceTrajectory")


DIGEST_PREFIX = b"ftmanip inputs sha256="


def stored_digest(path) -> str | None:
    """The inputs digest an archive (.ssp, container .fmu) was built from, kept in its zip comment."""
    try:
        with zipfile.ZipFile(path) as z:
            c = z.comment
    except (OSError, zipfile.BadZipFile):
        return None
    return c[len(DIGEST_PREFIX):].decode() if c.startswith(DIGEST_PREFIX) else None


def _require_checkout():
    if not (FMU_DIR / FMU_NAMES[0] / f"{FMU_NAMES[0]}.py").is_file():
        raise OSError(f"{FMU_DIR}: FMU sources not found (ftmanip build needs a source checkout, "
                      "installed with pip install -e .)")


def fmu_path(name: str) -> Path:
    return FMU_DIR / f"{name}.fmu"


def fmu_is_current(name: str) -> bool:
    from .fmi.build import compute_build_id, default_package_dir

    path = fmu_path(name)
    if not path.is_file():
        return False
    script = (FMU_DIR / name / f"{name}.py").read_bytes()
    try:
        with zipfile.ZipFile(path) as z:
            bundled_id = z.read("resources/ftmanip/_fmu_build_id.txt").decode().strip()
            bundled_script = z.read(f"resources/{name}_ftimpl.py")
    except (KeyError, zipfile.BadZipFile, OSError):
        return False
    return bundled_id == compute_build_id(default_package_dir()) and bundled_script == script


def build_fmus(force: bool = False):
    """Yield (path, built) for every FMU."""
    from .fmi.build import build_fmu

    _require_checkout()
    for name in FMU_NAMES:
        if force or not fmu_is_current(name):
            yield build_fmu(FMU_DIR / name / f"{name}.py", FMU_DIR), True
        else:
            yield fmu_path(name), False


def build_all(force: bool = False):
    """Yield (path, built) for every FMU and SSP."""
    results = list(build_fmus(force))
    yield from results
    fmus_changed = any(built for _, built in results)
    try:
        from .ssp import build_ssps
    except ImportError:  # the SSP builder is optional until it exists
        return
    yield from build_ssps(force=force or fmus_changed)
    # fmus/ClosedLoop.fmu (container of the three FMUs, corrected scenario); stale when an FMU or the
    # corrected scenario's parameters changed (sha256 of its inputs in the zip comment)
    from .container import build_container

    yield build_container(force=force)


def validate_paths(paths) -> list[str]:
    """Findings for FMUs and SSPs (empty when all is clean), one line each, prefixed by the file."""
    from .fmi.validate import validate_fmu

    if not paths:
        paths = sorted(FMU_DIR.glob("*.fmu")) + sorted(SSP_DIR.glob("*.ssp"))
        if not paths:
            return ["nothing to validate: run ftmanip build first"]
    findings = []
    for p in map(Path, paths):
        if not p.exists():
            findings.append(f"{p}: no such file")
        elif p.suffix == ".fmu":
            findings += [f"{p}: {f}" for f in validate_fmu(p)]
        elif p.suffix == ".ssp":
            from .ssp import validate_ssp

            findings += [f"{p}: {f}" for f in validate_ssp(p)]
        else:
            findings.append(f"{p}: not an .fmu or .ssp file")
    return findings
