"""The cost of the stop-signal check in the master's C loop: the loop's own time per point, with a
program of one 8-byte copy (no FMU call, so the check is all that differs), for this checkout's
_kernel.c and an older one given as a file (e.g. ``git show REV:src/ftmanip/master/_kernel.c``),
both loaded in this process and run alternately.

    python benchmarks/bench_stop_check.py OLD_KERNEL.c [POINTS]
"""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import tempfile
import time

from ftmanip.master import kernel
from ftmanip.native.toolchain import find_c_compiler


def main():
    old_source, points = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 20_000_000
    new = kernel.load()
    with tempfile.TemporaryDirectory() as d:
        so = os.path.join(d, "old.so")
        subprocess.run([*find_c_compiler(), "-std=gnu11", "-O2", "-shared", "-fPIC", "-fvisibility=hidden",
                        "-o", so, old_source], check=True)
        old = ctypes.PyDLL(so)
    # the old ftm_run takes the same leading arguments; the three new ones are ignored (SysV ABI)
    old.ftm_run.restype, old.ftm_run.argtypes = ctypes.c_int, new.ftm_run.argtypes
    a, b = ctypes.c_double(1.0), ctypes.c_double(0.0)
    prog = (kernel.Op * 1)(kernel.Op(kernel.OP_COPY, None, None, None, 8, ctypes.addressof(b), ctypes.addressof(a), 0))
    rows, fail_k, fail_op, stop = ctypes.c_longlong(), ctypes.c_longlong(), ctypes.c_longlong(), ctypes.c_int(0)

    def per_point(lib) -> float:
        t0 = time.perf_counter()
        st = lib.ftm_run(prog, 1, prog, 1, 0.0, 1e-3, 0, points, 1 << 60, None, 0, 0, ctypes.byref(rows),
                         ctypes.byref(fail_k), ctypes.byref(fail_op), ctypes.byref(stop), kernel.CHECK_SIGNALS,
                         kernel.CHECK_EVERY)
        assert st == 0
        return (time.perf_counter() - t0) / points * 1e9

    before, after = [], []
    for _ in range(7):
        before.append(per_point(old))
        after.append(per_point(new))
    o, w = min(before), min(after)
    print(f"C loop per point (min of 7 runs of {points:.0e}): without the check {o:.2f} ns, with it {w:.2f} ns "
          f"(+{w - o:.2f} ns, ratio {w / o:.3f})")


if __name__ == "__main__":
    main()
