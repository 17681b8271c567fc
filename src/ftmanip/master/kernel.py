"""The master's inner loop in C (_kernel.c), compiled by the build backend into the package
(``ftmanip.native.libraries``).  ``load()`` returns None (and the master runs the same program in Python)
if the library is not there (not Linux, a broken install) or FTMANIP_MASTER_KERNEL=0."""

from __future__ import annotations

import ctypes
import os
import warnings

from ftmanip.native import libraries as native

ENV_SWITCH = "FTMANIP_MASTER_KERNEL"

OP_COPY, OP_SET_REAL, OP_GET_REAL, OP_DO_STEP, OP_RECORD, OP_RECORD_TIME, OP_SET_F64, OP_GET_F64, OP_DO_STEP3 = range(9)
STOPPED = -1  # ftm_run's status when the stop flag was set
CHECK_EVERY = 64  # points between the C loop's calls of PyErr_CheckSignals
CHECK_SIGNALS = ctypes.cast(ctypes.pythonapi.PyErr_CheckSignals, ctypes.c_void_p).value


class Op(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int), ("fn", ctypes.c_void_p), ("component", ctypes.c_void_p),
                ("vr", ctypes.c_void_p), ("n", ctypes.c_size_t), ("values", ctypes.c_void_p),
                ("src", ctypes.c_void_p), ("offset", ctypes.c_size_t)]


_lib = None
_tried = False
reason = None  # why the kernel is not used (None: it is, or it was switched off)


def _dlopen(path) -> ctypes.PyDLL:
    lib = ctypes.PyDLL(str(path))
    lib.ftm_run.restype = ctypes.c_int
    ll, pll = ctypes.c_longlong, ctypes.POINTER(ctypes.c_longlong)
    lib.ftm_run.argtypes = [ctypes.POINTER(Op), ctypes.c_size_t, ctypes.POINTER(Op), ctypes.c_size_t,
                            ctypes.c_double, ctypes.c_double, ll, ll, ll,
                            ctypes.c_void_p, ctypes.c_size_t, ll, pll, pll, pll,
                            ctypes.POINTER(ctypes.c_int), ctypes.c_void_p, ll]
    return lib


def load():
    """The loaded kernel (ctypes.PyDLL: the GIL stays held, so Python FMUs need not take it), or
    None, with a warning naming the reason once per process unless FTMANIP_MASTER_KERNEL=0.  The
    library is the package's own (``ftmanip.native.libraries.KERNEL``); there is no other location."""
    global _lib, _tried, reason
    if _tried:
        return _lib
    _tried = True
    if os.environ.get(ENV_SWITCH) == "0":
        return None
    if not native.supported():
        reason = "the C loop is built on Linux only"
    else:
        try:
            _lib = _dlopen(native.library(native.KERNEL))
            return _lib
        except OSError as exc:
            reason = " ".join(str(exc).split())
    warnings.warn(f"the master's C loop is not used ({reason}); running the same calls from Python "
                  f"(identical results, about 10 us more per step; {ENV_SWITCH}=0 silences this)",
                  RuntimeWarning, stacklevel=2)
    return None
