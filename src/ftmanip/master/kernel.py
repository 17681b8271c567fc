"""The master's inner loop in C (_kernel.c), compiled on first use with the C compiler that also
builds the FMUs' status shim, and cached per source hash.  ``load()`` returns None (and the
master runs the same program in Python) if there is no compiler or FTMANIP_MASTER_KERNEL=0."""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

SOURCE = Path(__file__).with_name("_kernel.c")
ENV_SWITCH = "FTMANIP_MASTER_KERNEL"

OP_COPY, OP_SET_REAL, OP_GET_REAL, OP_DO_STEP, OP_RECORD, OP_RECORD_TIME = range(6)


class Op(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int), ("fn", ctypes.c_void_p), ("component", ctypes.c_void_p),
                ("vr", ctypes.c_void_p), ("n", ctypes.c_size_t), ("values", ctypes.c_void_p),
                ("src", ctypes.c_void_p), ("offset", ctypes.c_size_t)]


_lib = None
_tried = False


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "ftmanip"


def _compile(out: Path) -> bool:
    cc = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")
    if cc is None:
        return False
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, suffix=".so.part")
    os.close(fd)
    r = subprocess.run([cc, "-std=gnu11", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-o", tmp,
                        str(SOURCE)], capture_output=True, text=True)
    if r.returncode != 0:
        os.unlink(tmp)
        return False
    os.replace(tmp, out)  # atomic: concurrent first uses do not see half a library
    return True


def load():
    """The loaded kernel (ctypes.PyDLL: the GIL stays held, so Python FMUs need not take it), or
    None."""
    global _lib, _tried
    if _tried:
        return _lib
    _tried = True
    if os.environ.get(ENV_SWITCH) == "0" or not sys.platform.startswith("linux"):
        return None
    digest = hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:16]
    for cache in (_cache_dir(), Path(tempfile.gettempdir()) / f"ftmanip-{os.getuid()}"):
        so = cache / f"master-kernel-{digest}.so"
        try:
            if so.is_file() or _compile(so):
                lib = ctypes.PyDLL(str(so))
                lib.ftm_run.restype = ctypes.c_int
                ll, pll = ctypes.c_longlong, ctypes.POINTER(ctypes.c_longlong)
                lib.ftm_run.argtypes = [ctypes.POINTER(Op), ctypes.c_size_t, ctypes.POINTER(Op), ctypes.c_size_t,
                                        ctypes.c_double, ctypes.c_double, ll, ll, ll,
                                        ctypes.c_void_p, ctypes.c_size_t, ll, pll, pll, pll]
                _lib = lib
                return lib
        except OSError:
            continue
    return None
