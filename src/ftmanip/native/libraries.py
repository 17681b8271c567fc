"""The native libraries that the build backend compiled into the package (``setup.py``).

- ``fmi/_shim/fmi2_status_shim.so``: the FMUs' status shim (the ``fmi2_*.c`` and the FMI-version neutral C
  files of ``fmi/_shim/`` and its header), copied into every FMU built on Linux;
- ``fmi/_shim/fmi3_front.so``: the FMI 3.0 API of the FMUs' FMI 3.0 editions (``fmi/_shim/fmi3_front.c``
  and the shim's FMI-version neutral files; ``ftmanip.fmi.fmi3``), the binary of every FMI 3.0 edition;
- ``master/_kernel.so``: the master's inner loop (``ftmanip.master.kernel``).

Nothing is compiled at run time and nothing compiled is loaded from outside the installed package.
``native.json`` (written by the build) records each library's sources, their digest
(:func:`ftmanip.native.toolchain.sources_digest`) and the native contract it was built for: a library built
for another contract than this ftmanip keeps (:data:`ftmanip.fmi.handover.NATIVE_CONTRACT`) is
refused in one line, and so, in a checkout, where the C sources are beside the library, is one built
from another version of them, so an edit of the C code cannot be tested against an old build.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ftmanip.fmi.handover import NATIVE_CONTRACT
from ftmanip.native.toolchain import sources_digest

PACKAGE = Path(__file__).resolve().parents[1]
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


def _fmi3_contract() -> int:
    from ftmanip.fmi.fmi3 import FMI3_CONTRACT  # the FMI 3.0 front end's own contract (ftmanip.fmi.fmi3)

    return FMI3_CONTRACT


def library(name: str) -> Path:
    """The path of native library ``name`` (:data:`SHIM` or :data:`KERNEL`), checked: present, recorded
    by the build, built for this ftmanip's native contract, and, where its C sources are beside it (a
    checkout), built from those sources.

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
    expected = _fmi3_contract() if name == FMI3_FRONT else NATIVE_CONTRACT
    if entry.get("native_contract") != expected:
        raise NativeMissing(f"ftmanip's native library {name} was built for native contract "
                            f"{entry.get('native_contract')}, but this ftmanip keeps contract {expected}: "
                            "reinstall ftmanip (in a checkout: pip install -e .)")
    sources = entry.get("sources", [])
    if all((PACKAGE / s).is_file() for s in sources) and sources_digest(PACKAGE, sources) != entry.get("sources_sha256"):
        raise NativeMissing(f"ftmanip's native library {name} was built from another version of "
                            f"{', '.join(sources) or 'its sources'}: rebuild it (pip install -e . in the checkout)")
    return path


def contract(name: str) -> int | None:
    """The native contract the build compiled into library ``name`` (None if not recorded)."""
    return _manifest().get(name, {}).get("native_contract")
