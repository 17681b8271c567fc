"""Loading and unloading our FMUs many times in one process costs no memory that stays: a Python
host (fmpy's simulate_fmu, each run unpacked into a new folder and deleted after) that imports
nothing of ours, as a user's host does.  Before the fix each load kept about 950 KiB (its copy of
pythonfmu-export.so and of the shim mapped for good, and its whole Python side pinned by
pythonfmu's findClass); benchmarks/bench_load_unload.py measures it at length."""

from __future__ import annotations

import json
import subprocess
import sys

from ftmanip.build.project import fmu_path
from ftmanip.systems.catalogue import FMU_NAMES

NAMES = [*FMU_NAMES, "ClosedLoop"]

# WARMUP rounds first: the first load imports numpy, fmpy's modules and the FMU's Python, and
# CPython's and the allocator's tables grow over the next rounds (the last step, about 0.9 MiB,
# at the 6th); after that RSS grows by what pythonfmu's findClass leaks per instantiation, about
# 0.75 KiB per load (benchmarks/bench_load_unload.py: +0.9 MiB over 1200 loads).  LOADS rounds x 6
# FMUs = 120 loads: the bound of 512 KiB over them (4.3 KiB per load) is 200 times below what a
# load kept before the fix, and 4 times above what is expected.
WARMUP, LOADS, BOUND_KIB = 8, 20, 512

HOST = r"""
import gc, json, sys
from fmpy import simulate_fmu

def rss():
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS:"))

def mapped():
    files = set()
    with open("/proc/self/maps") as f:
        for line in f:
            parts = line.split(maxsplit=5)
            if len(parts) == 6:
                files.add(parts[5].strip())
    lib = [p for p in files if p.split(" ")[0].endswith("/binaries/linux64/pythonfmu-export.so")]
    shims = [p for p in files if "/binaries/linux64/" in p and p not in lib]
    return {"lib": len(lib), "lib_deleted": sum(p.endswith("(deleted)") for p in lib), "shims": len(shims)}

paths, warmup, loads = sys.argv[1:-2], int(sys.argv[-2]), int(sys.argv[-1])
def run(n):
    for _ in range(n):
        for p in paths:
            assert len(simulate_fmu(p, stop_time=0.002)) > 1, p
run(warmup)
gc.collect()
r0 = rss()
run(loads)
gc.collect()
print(json.dumps(dict(mapped(), kib=rss() - r0, loads=loads * len(paths))))
"""


def test_loads_and_unloads_keep_no_memory_and_the_process_exits_cleanly(built):
    r = subprocess.run([sys.executable, "-c", HOST, *map(str, map(fmu_path, NAMES)), str(WARMUP), str(LOADS)],
                       capture_output=True, text=True, timeout=900)
    # exits 0 without the allocator's complaints (pythonfmu's exit-time double free, see the shim)
    assert r.returncode == 0, r.stderr[-3000:]
    for bad in ("free(): invalid pointer", "double free", "corrupted"):
        assert bad not in r.stderr, r.stderr[-3000:]
    m = json.loads(r.stdout.strip().splitlines()[-1])
    print(f"{m['loads']} loads: RSS {m['kib']:+d} KiB; mapped: {m}")
    assert m["loads"] == LOADS * len(NAMES)
    # one pythonfmu library for all loads, and one shim (the one that loaded it, for its exit handler)
    assert m["lib"] == 1 and m["shims"] == 1, m
    assert m["kib"] < BOUND_KIB, m
