"""The shape of a source tree: line counts per module, the largest file, the internal import graph,
its cycles and the imports that run against the declared layering.

    python benchmarks/bench_layering.py [SRC] [--graph] [--check] [--before OTHER_SRC]

SRC is a package folder (default: this checkout's ``src/ftmanip``); run it on another checkout's
(a ``git worktree add`` of main, or ``git archive main src | tar -x -C DIR``) to compare before
and after.
The imports are read from the AST of every module, also those inside functions (lazy imports
count: they run when called, and they tie the modules all the same; ``import a.b`` is an edge to
``a.b``, not to the package ``a`` that Python runs first).  ``--graph`` prints every
edge; ``--check`` exits 1 if there is a cycle or an upward import; ``--before`` adds a table of
both trees side by side (OTHER_SRC before, SRC after).

The layers, lowest first (a module may import its own layer and those below it):

1. ``base``: what any layer needs and that knows no domain (files and atomic writes, validation of
   numbers, signals, the native libraries, where the checkout is, the recorder, progress lines).
2. ``laws``: the paper's models and control laws in plain Python, and their parameters: what an FMU
   runs, with no FMI in them.
3. ``fmi``: the FMI glue around the laws (slave base, variables, state, the shim's handover).
4. ``master``: our co-simulation master (loads SSPs, steps FMUs through fmpy); it runs any FMU, so
   it must not know the laws or the systems above it.
5. ``systems``: the scenarios and the system descriptions (which FMU, which parameters, which
   wires, which signals).
6. ``tooling``: what works on the systems: building and checking FMUs and SSPs, the in-process
   reference, metrics, sweeps, studies, reports, the cross-check export, plots, other masters.
7. ``cli``: the command line over the library.

A module not named below is reported as ``unlayered`` (so a new module is placed on purpose).
"""

from __future__ import annotations

import argparse
import ast
import sys
from fnmatch import fnmatch
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# (layer, module patterns relative to the package, "" is the package itself); first match wins
LAYERS = (
    ("base", ("", "files", "validation", "interrupt", "extras", "toolchain", "layout", "results", "progress", "signals", "graph")),
    ("laws", ("parameters", "dynamics", "observers", "controller", "baseline", "adrc", "plant", "trajectory",
              "encoder", "actuator", "laws", "kinds")),
    # fmi.build / validate / readme build and check FMUs from outside: tooling, not the FMUs' glue
    ("fmi", ("fmi", "fmi._guard", "fmi.handover", "fmi.interfaces", "fmi.model_description", "fmi.parameters",
             "fmi.slave", "fmi.spans", "fmi.spec", "fmi.state", "fmi.units", "fmi.variables", "fmi.kinds", "fmi.fmi3",
             "fmi.model_description3",
             # the native libraries are checked against the contract the FMI glue keeps
             "native")),
    ("master", ("master", "master.*")),
    # loop: the in-process run of a system description (the reference, ClosedLoop)
    ("systems", ("scenarios", "systems", "loop")),
    ("tooling", ("fmi.build", "fmi.build3", "fmi.validate", "fmi.readme", "build", "ssp", "reference", "metrics", "sweep",
                 "sweep.*", "sweepspec", "cluster", "crosscheck", "studies", "report", "tuning", "sensitivity",
                 "comparison", "plot", "export", "external")),
    ("cli", ("cli", "__main__")),
)
LEVEL = {name: i for i, (name, _) in enumerate(LAYERS)}


def modules(src: Path) -> dict[str, Path]:
    """{dotted module name relative to the package ("" for __init__): file}."""
    out = {}
    for f in sorted(src.rglob("*.py")):
        if "__pycache__" in f.parts:
            continue
        parts = list(f.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def layer(mod: str) -> str:
    for name, patterns in LAYERS:
        if any(fnmatch(mod, p) for p in patterns):
            return name
    return "unlayered"


def _resolve(name: str, known) -> str | None:
    """The longest known module that ``name`` (relative to the package) is or lies in."""
    while True:
        if name in known:
            return name
        if not name:
            return None
        name = name.rpartition(".")[0]


def imports(mod: str, path: Path, known, package: str) -> list[tuple[str, bool, int]]:
    """(imported module, lazy, line) for each import of an internal module in ``path``."""
    tree = ast.parse(path.read_text(), str(path))
    is_pkg = path.name == "__init__.py"
    here = mod.split(".") if mod else []
    top = set()  # the module-level statements (imports inside functions are lazy)
    for node in tree.body:
        top.update(id(n) for n in ast.walk(node) if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
            targets = [t for t in targets if t == package or t.startswith(package + ".")]
            targets = [t[len(package) + 1:] for t in targets]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here if is_pkg else here[:-1]
                base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
                stem = ".".join(base + ([node.module] if node.module else []))
            elif node.module and (node.module == package or node.module.startswith(package + ".")):
                stem = node.module[len(package) + 1:]
            else:
                continue
            # ``from . import x``: x may be a module; else the names come from ``stem``
            targets = [f"{stem}.{a.name}".lstrip(".") if f"{stem}.{a.name}".lstrip(".") in known else stem
                       for a in node.names]
        else:
            continue
        for t in dict.fromkeys(targets):
            r = _resolve(t, known)
            if r is not None and r != mod:
                out.append((r, id(node) not in top, node.lineno))
    return out


def cycles(graph: dict[str, set]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []
    sys.setrecursionlimit(max(10000, sys.getrecursionlimit()))

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def analyse(src: Path, package: str | None = None) -> dict:
    package = package or src.name
    mods = modules(src)
    edges = {m: imports(m, f, mods, package) for m, f in mods.items()}
    graph = {m: {t for t, _, _ in e} for m, e in edges.items()}
    eager = {m: {t for t, lazy, _ in e if not lazy} for m, e in edges.items()}
    upward = sorted((m, t, line, lazy) for m, e in edges.items() for t, lazy, line in e
                    if layer(m) in LEVEL and layer(t) in LEVEL and LEVEL[layer(t)] > LEVEL[layer(m)])
    lines = {m: len(f.read_text().splitlines()) for m, f in mods.items()}
    native = {str(f.relative_to(src)): len(f.read_text(errors="replace").splitlines())
              for f in sorted(src.rglob("*")) if f.suffix in (".c", ".h")}
    return {"package": package, "modules": mods, "edges": edges, "graph": graph, "cycles": cycles(graph),
            "eager_cycles": cycles(eager), "upward": upward, "lines": lines, "native": native,
            "unlayered": sorted(m for m in mods if layer(m) == "unlayered")}


def name(package: str, mod: str) -> str:
    return f"{package}.{mod}" if mod else package


def report(a: dict, graph: bool = False) -> str:
    p, lines = a["package"], a["lines"]
    out = [f"## {p}: {len(lines)} modules, {sum(lines.values())} lines of Python"
           + (f", {sum(a['native'].values())} of C" if a["native"] else ""), "",
           "| module | layer | lines | imports (internal) |", "|---|---|---|---|"]
    for m in sorted(lines, key=lambda m: (-lines[m], m)):
        out.append(f"| {name(p, m)} | {layer(m)} | {lines[m]} | {len(a['graph'][m])} |")
    for f, n in a["native"].items():
        out.append(f"| {f} | (C) | {n} | |")
    files = {**{name(p, m): n for m, n in lines.items()}, **a["native"]}
    big = max(files, key=files.get)
    big_py = max(lines, key=lines.get)
    out += ["", f"largest file: {big} ({files[big]} lines); largest Python module: {name(p, big_py)} "
                f"({lines[big_py]} lines)",
            f"internal imports: {sum(len(e) for e in a['edges'].values())} statements, "
            f"{sum(len(g) for g in a['graph'].values())} module edges "
            f"({sum(1 for e in a['edges'].values() for _, lazy, _ in e if lazy)} statements lazy)"]
    out.append(f"cycles (all imports): {len(a['cycles'])}")
    out += [f"  - {' <-> '.join(name(p, m) for m in c)}" for c in a["cycles"]]
    out.append(f"cycles (module-level imports only): {len(a['eager_cycles'])}")
    out += [f"  - {' <-> '.join(name(p, m) for m in c)}" for c in a["eager_cycles"]]
    out.append(f"upward imports (against the layering {' < '.join(n for n, _ in LAYERS)}): {len(a['upward'])}")
    out += [f"  - {name(p, m)} ({layer(m)}) -> {name(p, t)} ({layer(t)}), line {line}{' (lazy)' if lazy else ''}"
            for m, t, line, lazy in a["upward"]]
    if a["unlayered"]:
        out.append("unlayered modules: " + ", ".join(name(p, m) for m in a["unlayered"]))
    if graph:
        out += ["", "edges (module -> imported; * lazy only):"]
        for m in sorted(a["edges"]):
            kinds = {}
            for t, lazy, _ in a["edges"][m]:
                kinds[t] = kinds.get(t, True) and lazy
            if kinds:
                out.append(f"  {name(p, m)} -> " + ", ".join(f"{name(p, t)}{'*' if kinds[t] else ''}"
                                                            for t in sorted(kinds)))
    return "\n".join(out)


def totals(a: dict) -> dict:
    p, lines = a["package"], a["lines"]
    files = {**{name(p, m): n for m, n in lines.items()}, **a["native"]}
    big, big_py = max(files, key=files.get), max(lines, key=lines.get)
    return {"modules": len(lines), "lines of Python": sum(lines.values()), "lines of C": sum(a["native"].values()),
            "largest file": f"{big} ({files[big]})", "largest Python module": f"{name(p, big_py)} ({lines[big_py]})",
            "module edges": sum(len(g) for g in a["graph"].values()), "cycles": len(a["cycles"]),
            "modules in cycles": sum(len(c) for c in a["cycles"]), "upward imports": len(a["upward"])}


def side_by_side(before: dict, after: dict) -> str:
    b, a = totals(before), totals(after)
    return "\n".join(["| | before | after |", "|---|---|---|", *(f"| {k} | {b[k]} | {a[k]} |" for k in a)])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("src", nargs="?", default=str(ROOT / "src" / "ftmanip"), help="the package folder")
    ap.add_argument("--graph", action="store_true", help="print every edge")
    ap.add_argument("--check", action="store_true", help="exit 1 on a cycle, an upward import or an unlayered module")
    ap.add_argument("--before", metavar="OTHER_SRC", help="another tree (e.g. main's) to compare with")
    a = ap.parse_args(argv)
    src = Path(a.src)
    if not (src / "__init__.py").is_file():
        print(f"{src}: not a package folder (no __init__.py)", file=sys.stderr)
        return 2
    result = analyse(src)
    if a.before:
        other = Path(a.before)
        if not (other / "__init__.py").is_file():
            print(f"{other}: not a package folder (no __init__.py)", file=sys.stderr)
            return 2
        before = analyse(other)
        print(report(before, a.graph) + "\n")
        print(report(result, a.graph) + "\n")
        print(side_by_side(before, result))
    else:
        print(report(result, a.graph))
    bad = result["cycles"] or result["upward"] or result["unlayered"]
    return 1 if a.check and bad else 0


if __name__ == "__main__":
    sys.exit(main())
