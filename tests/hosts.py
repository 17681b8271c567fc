"""What the tests share about the hosts beside the checkout (../shared/hosts: the C importers and
the Reference FMUs) and about running our CLI."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]                  # the checkout
HOSTS = ROOT.parent / "shared" / "hosts" / "bin"
REFERENCE_FMUS = ROOT.parent / "shared" / "hosts" / "reference-fmus"
# a host's environment with nothing that would load a libpython for it
CLEAN = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH", "FTMANIP_LIBPYTHON")}


def require(path: Path) -> Path:
    """``path`` if it exists; otherwise skip, or fail under CI (CI=true), where it must be there."""
    if path.exists():
        return path
    message = f"{path} is missing (../shared/hosts beside the checkout: the C hosts and Reference FMUs)"
    if os.environ.get("CI") == "true":
        pytest.fail(message + "; CI must provide it", pytrace=False)
    pytest.skip(message)


def host(name) -> str:
    """The path of the C host ``name`` of ../shared/hosts/bin (:func:`require`)."""
    return str(require(HOSTS / name))


def run_cli(*args) -> subprocess.CompletedProcess:
    """``ftmanip run ARGS`` in a child process; it must exit 0."""
    p = subprocess.run([sys.executable, "-m", "ftmanip.cli", "run", *map(str, args)],
                       check=False, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, f"ftmanip run {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}"
    return p
