"""The native libraries that the build backend compiled into the package (``setup.py``).

- ``fmi/_shim/fmi2_status_shim.so``: the FMUs' status shim, copied into every FMU built on Linux;
- ``fmi/_shim/fmi3_front.so``: the FMI 3.0 API of the FMUs' FMI 3.0 editions (``ftmanip.fmi.fmi3``);
- ``master/_kernel.so``: the master's inner loop (``ftmanip.master.kernel``).

Nothing is compiled at run time and nothing compiled is loaded from outside the installed package.
``native.json`` (written by the build) records each library's source digest and native contract:
in a checkout, where the C source is beside the library, a library built from another version of
its source is refused in one line, so an edit of the C code cannot be tested against an old build.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
MANIFEST = PACKAGE / "native.json"
SHIM = "fmi/_shim/fmi2_status_shim.so"
FMI3_FRONT = "fmi/_shim/fmi3_front.so"
KERNEL = "master/_kernel.so"


class NativeMissing(OSError):
    """A native library that the package should hold and does not (or holds a stale one)."""


def supported() -> bool:
    """Whether this platform has the native libraries at all (Linux; elsewhere the Python paths run)."""
    return sys.platform.startswith("linux")


def _manifest() -> dict:
    try:
        return json.loads(MANIFEST.read_text())["libraries"]
    except (OSError, ValueError, KeyError):
        return {}


def library(name: str) -> Path:
    """The path of native library ``name`` (:data:`SHIM` or :data:`KERNEL`), checked: present, recorded
    by the build, and, where its C source is beside it (a checkout), built from that source.

    Raises
    ------
    NativeMissing
        one line naming the library and how to rebuild it.
    """
    path = PACKAGE / name
    entry = _manifest().get(name)
    if not path.is_file() or entry is None:
        raise NativeMissing(f"ftmanip's native library {name} is missing from {PACKAGE}: reinstall ftmanip "
                            "(in a checkout: pip install -e .)")
    source = PACKAGE / entry["source"]
    if source.is_file() and hashlib.sha256(source.read_bytes()).hexdigest() != entry["source_sha256"]:
        raise NativeMissing(f"ftmanip's native library {name} was built from another version of {entry['source']}: "
                            "rebuild it (pip install -e . in the checkout)")
    return path


def contract(name: str) -> int | None:
    """The native contract the build compiled into library ``name`` (None if not recorded)."""
    return _manifest().get(name, {}).get("native_contract")
