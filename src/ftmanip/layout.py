"""Where the sources and build outputs of a checkout are: the one place that knows.

``fmus/<Name>/<Name>.py`` (FMU sources) and ``ssp/<System>/`` (SSD and SSV sources) are in the
checkout, not in the installed package; ``ftmanip build`` writes ``fmus/*.fmu`` and ``ssp/*.ssp``
beside them.  The checkout is, in this order: ``$FTMANIP_ROOT``; the current folder, if it holds
``fmus/`` and ``ssp/``; the source tree of an editable install.  Library functions take explicit
paths where it matters; the rest asks :func:`root`.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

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
    editable = Path(__file__).resolve().parents[2]  # src/ftmanip/layout.py -> the checkout
    if _is_checkout(editable) and (editable / "pyproject.toml").is_file():
        return editable
    raise OSError("no ftmanip checkout here: run from the repository root (the folder with fmus/ and ssp/), "
                  f"or set {ENV_ROOT}")


def fmu_dir() -> Path:
    return root() / "fmus"


def ssp_dir() -> Path:
    return root() / "ssp"


def stored_digest(path) -> str | None:
    """The inputs digest an archive (.ssp) was built from, kept in its zip comment."""
    try:
        with zipfile.ZipFile(path) as z:
            c = z.comment
    except (OSError, zipfile.BadZipFile):
        return None
    return c[len(DIGEST_PREFIX):].decode() if c.startswith(DIGEST_PREFIX) else None
