"""The FMI 3.0 edition of an FMU, made from its FMI 2.0 edition (``ftmanip.build.fmu``).

    from ftmanip.build.fmu3 import build_fmu3
    fmu3 = build_fmu3(Path("fmus/Toy.fmu"), Path("fmus/Toy/Toy.py"), Path("fmus/3.0"))

Same model identifier and file name, in its own folder (``ftmanip build``: ``fmus/3.0/<Name>.fmu``
beside ``fmus/<Name>.fmu``).  The edition carries:

- ``resources/``: exactly the FMI 2.0 edition's (the slave module, its ftmanip runtime and the
  pythonfmu base classes the slave derives from), so both run the same Python code;
- ``modelDescription.xml``: FMI 3.0, from the same table (:mod:`ftmanip.build.model_description3`),
  the FMI 2.0 guid as instantiationToken;
- ``binaries/x86_64-linux/<Name>.so``: the FMI 3.0 front end (``_shim/fmi3_*.c``, compiled
  by the build backend, ``ftmanip.native.libraries.FMI3_FRONT``), which starts Python when the host has
  none and drives the slave through :mod:`ftmanip.fmi.fmi3`;
- ``documentation/``: the FMI 2.0 edition's.

Nothing is compiled here.
"""
from __future__ import annotations

import importlib.util
import os
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
import xml.etree.ElementTree as ET

from ftmanip.fmi import _guard
from ftmanip.native import libraries as native
from ftmanip.core.files import atomic_path
from ftmanip.core.layout import FMI3_DIR
from ftmanip.build.model_description3 import model_description3

__all__ = ["build_fmu3", "front_library", "slave_class", "PLATFORM", "EDITION_DIR"]

PLATFORM = "x86_64-linux"   # FMI 3.0 platform tuple (FMI 2.0: linux64)
EDITION_DIR = FMI3_DIR      # fmus/3.0/<Name>.fmu (ftmanip.core.layout)


def front_library() -> Path:
    """The package's compiled FMI 3.0 front end; OSError in one line if it is missing (an FMI 3.0
    edition without it would have no binary)."""
    if not native.supported():
        raise OSError("the FMI 3.0 editions are built on Linux only (their front end is Linux code)")
    return native.library(native.FMI3_FRONT)


def slave_class(script: Path):
    """The FtSlave subclass a slave script defines (imported under a private name, then dropped)."""
    from ftmanip.fmi.slave import FtSlave

    name = f"_ftmanip_fmi3_{script.stem}"
    spec = importlib.util.spec_from_file_location(name, script)
    module = importlib.util.module_from_spec(spec)
    env_before = os.environ.get(_guard.FTMANIP_BUILD_ENV)
    os.environ[_guard.FTMANIP_BUILD_ENV] = "1"
    path_before = list(sys.path)
    sys.path.insert(0, str(script.parent))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path[:] = path_before
        if env_before is None:
            os.environ.pop(_guard.FTMANIP_BUILD_ENV, None)
        else:
            os.environ[_guard.FTMANIP_BUILD_ENV] = env_before
    found = [c for c in vars(module).values()
             if isinstance(c, type) and issubclass(c, FtSlave) and c.__module__ == name]
    if len(found) != 1:
        raise OSError(f"{script}: expected one FtSlave subclass, found {len(found)}")
    return found[0]


def build_fmu3(fmu2: Path, script: Path, dest_dir: Path) -> Path:
    """Write the FMI 3.0 edition of ``fmu2`` (built from ``script``) as ``dest_dir/<Name>.fmu``."""
    fmu2, dest_dir = Path(fmu2), Path(dest_dir)
    front = front_library().read_bytes()
    cls = slave_class(Path(script).resolve())
    spec = cls.spec()
    with zipfile.ZipFile(fmu2) as z:
        md2 = ET.fromstring(z.read("modelDescription.xml"))  # the build's identity: guid and date
        model_id = cls.__name__
        md3 = model_description3(cls, spec, md2.get("guid"), md2.get("generationDateAndTime"),
                                 getattr(cls, "KIND", None))
        dest_dir.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="ftmanip_fmu3_") as td:
            tmp = Path(td) / f"{model_id}.fmu"
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
                out.writestr("modelDescription.xml", md3)
                out.writestr(f"binaries/{PLATFORM}/{model_id}.so", front)
                for item in z.infolist():
                    if item.filename.startswith(("resources/", "documentation/")) and not item.is_dir():
                        out.writestr(item.filename, z.read(item.filename))
            final = dest_dir / f"{model_id}.fmu"
            with atomic_path(final) as part:
                shutil.copyfile(tmp, part)
    return final
