"""Memory of loading and unloading our FMUs in one process, as a Python host does it.

    python benchmarks/bench_load_unload.py [--loads 200] [--warmup 8] [--names Manipulator3DOF,...]

Each load is one ``fmpy.simulate_fmu`` (unpack into a new folder, load the binary, instantiate, a few
steps, free the instance, dlclose the binary, delete the folder), done ``--loads`` times per FMU,
the FMUs taking turns, in a fresh process that imports fmpy only (as a host does: no ftmanip, no
pythonfmu of its own).  After a warm-up (``--warmup`` loads per FMU: the first load imports numpy,
fmpy's modules, the FMU's Python) it prints the RSS growth (VmRSS of /proc/self/status) split by
mapping (from /proc/self/smaps), the FMU binaries still mapped (distinct files named
pythonfmu-export.so or binaries/linux64/<FMU>.so in /proc/self/maps, and how many are deleted),
and what Python holds (objects tracked by the garbage collector, classes).
Bounded in tests/fmi/test_load_unload.py.
"""
from __future__ import annotations

import argparse
import collections
import gc
import json
import subprocess
import sys
import time


def rss_kib() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def _kind(path: str) -> str:
    if path.endswith("/pythonfmu-export.so") or path.endswith("/pythonfmu-export.so (deleted)"):
        return "pythonfmu-export.so"
    if "/binaries/linux64/" in path:
        return "shim"
    return "heap and anonymous" if not path or path.startswith("[") else "other files"


def rss_by_kind() -> collections.Counter:
    out, kind = collections.Counter(), None
    with open("/proc/self/smaps") as f:
        for line in f:
            head = line.split(maxsplit=5)
            if head[0].endswith(":"):
                if head[0] == "Rss:":
                    out[kind] += int(head[1])
            else:
                kind = _kind(head[5].strip() if len(head) == 6 else "")
    return out


def mapped_binaries() -> dict:
    """{kind: [distinct files mapped, of which deleted]} for pythonfmu-export.so and the shims."""
    files = set()
    with open("/proc/self/maps") as f:
        for line in f:
            parts = line.split(maxsplit=5)
            if len(parts) == 6:
                files.add(parts[5].strip())
    out = {"pythonfmu-export.so": [0, 0], "shim": [0, 0]}
    for p in files:
        k = _kind(p)
        if k in out:
            out[k][0] += 1
            out[k][1] += p.endswith("(deleted)")
    return out


def child(paths, loads, warmup, stop_time) -> dict:
    """Runs in a process that imports nothing of ours."""
    from fmpy import simulate_fmu

    def run(n):
        for _ in range(n):
            for p in paths:
                simulate_fmu(p, stop_time=stop_time)

    def classes():
        return collections.Counter(f"{o.__module__}.{o.__qualname__}" for o in gc.get_objects() if isinstance(o, type))

    run(warmup)
    gc.collect()
    r0, k0, o0, c0 = rss_kib(), rss_by_kind(), len(gc.get_objects()), classes()
    t0 = time.perf_counter()
    run(loads)
    dt = time.perf_counter() - t0
    gc.collect()
    r1, k1, o1, c1 = rss_kib(), rss_by_kind(), len(gc.get_objects()), classes()
    return {"loads": loads * len(paths), "seconds": dt, "rss_kib": [r0, r1],
            "by_kind": {k: k1[k] - k0[k] for k in set(k0) | set(k1)}, "mapped": mapped_binaries(),
            "gc_objects": [o0, o1], "classes_gained": (c1 - c0).most_common(8)}


def measure(paths, loads, warmup=8, stop_time=0.002, env=None) -> dict:
    """child() in a fresh interpreter (this one)."""
    args = [sys.executable, __file__, "--child", json.dumps([list(map(str, paths)), loads, warmup, stop_time])]
    r = subprocess.run(args, capture_output=True, text=True, timeout=3600, env=env)
    if r.returncode != 0:
        raise RuntimeError(f"the measuring process exited {r.returncode}: {r.stderr.strip()[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loads", type=int, default=200, help="loads per FMU after the warm-up")
    ap.add_argument("--warmup", type=int, default=8, help="loads per FMU before the first measurement")
    ap.add_argument("--names", default=None, help="comma-separated FMU names (default: all of ours)")
    ap.add_argument("--stop-time", type=float, default=0.002)
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(*json.loads(args.child))))
        return 0
    from ftmanip.build.project import build_all, fmu_path
    from ftmanip.systems.catalogue import FMU_NAMES

    names = args.names.split(",") if args.names else [*FMU_NAMES, "ClosedLoop"]
    for _ in build_all():  # the FMUs up to date
        pass
    m = measure([fmu_path(n) for n in names], args.loads, args.warmup, args.stop_time)
    (r0, r1), n = m["rss_kib"], m["loads"]
    print(f"{n} loads ({args.loads} x {len(names)} FMUs: {', '.join(names)}), {1e3 * m['seconds'] / n:.1f} ms each")
    print(f"RSS: {r0 / 1024:.1f} MiB -> {r1 / 1024:.1f} MiB: {(r1 - r0) / 1024:+.2f} MiB in all, "
          f"{(r1 - r0) / n:+.1f} KiB per load")
    for k, v in sorted(m["by_kind"].items()):
        print(f"  {k}: {v / 1024:+.2f} MiB")
    for k, (files, deleted) in m["mapped"].items():
        print(f"mapped {k}: {files} files, {deleted} of them deleted")
    o0, o1 = m["gc_objects"]
    print(f"gc-tracked objects: {o0} -> {o1} ({(o1 - o0) / n:+.1f} per load); classes gained: {m['classes_gained']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
