"""Where the sources and build outputs are: the one place that knows.

``fmus/<Name>/<Name>.py`` (FMU sources) and ``ssp/<System>/`` (SSD and SSV sources) sit in a root
folder; ``ftmanip build`` writes ``fmus/*.fmu`` and ``ssp/*.ssp`` beside them.  The root is, in
this order:

1. ``$FTMANIP_ROOT``;
2. the current folder, if it holds ``fmus/`` and ``ssp/`` (a checkout, run from its root);
3. the source tree of an editable install;
4. for an installed wheel, the *workspace*: a copy of the sources the wheel carries
   (``ftmanip/sources/``) in ``$XDG_CACHE_HOME/ftmanip/<version>-<digest>/`` (else
   ``~/.cache/ftmanip/...``), where the built FMUs and SSPs are kept.  The folders must be this
   user's and writable by no one else (else an OSError, nothing is used); the copied sources are
   compared with the package's at every use and restored if they differ, and the built files are
   checked as in a checkout (an FMU's build id, slave script and status shim; an SSP's inputs
   digest) before use.

Library functions take explicit paths where it matters; the rest asks :func:`root` or the folders and
built files below it (:func:`fmu_dir`, :func:`ssp_dir`, :func:`fmu_path`, :func:`ssp_path`), each
time (the root can change between calls: ``$FTMANIP_ROOT``, the current folder): no module keeps a
copy.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import zipfile
from pathlib import Path

from ftmanip.core.files import atomic_path, private_dir

ENV_ROOT = "FTMANIP_ROOT"
DIGEST_PREFIX = b"ftmanip inputs sha256="


def _is_checkout(p: Path) -> bool:
    return (p / "fmus").is_dir() and (p / "ssp").is_dir()


def root() -> Path:
    """The checkout (see the module docstring); raises OSError naming what is missing."""
    env = os.environ.get(ENV_ROOT)
    if env:
        p = Path(env)
        if not _is_checkout(p):
            raise OSError(f"{ENV_ROOT}={env} has no fmus/ and ssp/ folders")
        return p
    cwd = Path.cwd()
    if _is_checkout(cwd):
        return cwd
    editable = Path(__file__).resolve().parents[3]  # src/ftmanip/core/layout.py -> the checkout
    if _is_checkout(editable) and (editable / "pyproject.toml").is_file():
        return editable
    if _is_checkout(INSTALLED_SOURCES):
        return workspace()
    raise OSError("no ftmanip checkout here: run from the repository root (the folder with fmus/ and ssp/), "
                  f"or set {ENV_ROOT}")


INSTALLED_SOURCES = Path(__file__).resolve().parents[1] / "sources"   # in a wheel only (setup.py)


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/ftmanip``, else ``~/.cache/ftmanip``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ftmanip"


def _source_files(top: Path) -> list[str]:
    return sorted(str(p.relative_to(top)) for p in top.rglob("*") if p.is_file() and "__pycache__" not in p.parts)


def workspace() -> Path:
    """The installed package's workspace (see the module docstring), created or repaired here."""
    from ftmanip import __version__

    files = _source_files(INSTALLED_SOURCES)
    h = hashlib.sha256()
    for rel in files:
        h.update(rel.encode() + b"\0" + (INSTALLED_SOURCES / rel).read_bytes() + b"\0")
    ws = private_dir(cache_dir()) / f"{__version__}-{h.hexdigest()[:16]}"
    if not ws.exists():
        tmp = Path(tempfile.mkdtemp(dir=ws.parent, prefix=f".{ws.name}.", suffix=".tmp"))
        try:
            shutil.copytree(INSTALLED_SOURCES, tmp, dirs_exist_ok=True,
                            ignore=shutil.ignore_patterns("__pycache__"))
            os.chmod(tmp, 0o700)  # copytree gave it the package folder's mode
            os.replace(tmp, ws)
        except FileExistsError:
            shutil.rmtree(tmp, ignore_errors=True)   # another process made it first: check it below
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    private_dir(ws)
    for rel in files:  # the user's own folder, but what runs must be what the package carries
        want, have = (INSTALLED_SOURCES / rel).read_bytes(), ws / rel
        if not have.is_file() or have.is_symlink() or have.read_bytes() != want:
            have.parent.mkdir(parents=True, exist_ok=True)  # inside ws, which only this user can enter
            with atomic_path(have) as tmp:
                tmp.write_bytes(want)
    return ws


def fmu_dir() -> Path:
    """``fmus/``: the FMU sources ``<Name>/`` and the built ``<Name>.fmu``."""
    return root() / "fmus"


def ssp_dir() -> Path:
    """``ssp/``: the SSD and SSV sources ``<System>/`` and the built ``<System>.ssp``."""
    return root() / "ssp"


def fmu_path(name: str) -> Path:
    """The built FMU ``name`` (``Manipulator3DOF``)."""
    return fmu_dir() / f"{name}.fmu"


FMI3_DIR = "3.0"  # the FMI 3.0 editions: fmus/3.0/<Name>.fmu, ssp/3.0/<System>.ssp


def fmu3_path(name: str) -> Path:
    """The FMI 3.0 edition of FMU ``name``: same file and model name as the FMI 2.0 edition
    :func:`fmu_path`, in the folder of its FMI version."""
    return fmu_dir() / FMI3_DIR / f"{name}.fmu"


def ssp3_path(system) -> Path:
    """The system's archive with the FMI 3.0 editions."""
    return ssp_dir() / FMI3_DIR / f"{getattr(system, 'name', system)}.ssp"


def ssp_path(system) -> Path:
    """The built archive of a system (a ftmanip.systems.description.SystemDescription or its name)."""
    return ssp_dir() / f"{getattr(system, 'name', system)}.ssp"


def stored_digest(path) -> str | None:
    """The inputs digest an archive (.ssp) was built from, kept in its zip comment."""
    try:
        with zipfile.ZipFile(path) as z:
            c = z.comment
    except (OSError, zipfile.BadZipFile):
        return None
    return c[len(DIGEST_PREFIX):].decode() if c.startswith(DIGEST_PREFIX) else None
