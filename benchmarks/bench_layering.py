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

The layers are the package's folders, in the order ``ftmanip.LAYERS`` declares (lowest first; a
module may import its own layer and those below it): each folder's ``__init__`` says what lives
there.  The package's ``__init__`` counts as ``core``, ``__main__`` as ``cli``.  A module outside
a layer folder is reported as ``unlayered``.  A tree without ``LAYERS`` (a checkout before the
layer folders) is read with :data:`FLAT_LAYERS`, the module lists it was laid out by.
"""

from __future__ import annotations

import argparse
import ast
import sys
from fnmatch import fnmatch
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# the layering of a flat tree (before the layer folders): (layer, module patterns); first match wins
FLAT_LAYERS = (
    ("base", ("", "files", "validation", "interrupt", "extras", "toolchain", "layout", "results", "progress", "signals", "graph")),
    ("laws", ("parameters", "dynamics", "observers", "controller", "baseline", "adrc", "plant", "trajectory",
              "encoder", "actuator", "laws", "kinds")),
    ("fmi", ("fmi", "fmi._guard", "fmi.handover", "fmi.model_description", "fmi.parameters",
             "fmi.slave", "fmi.spans", "fmi.spec", "fmi.state", "fmi.units", "fmi.variables", "fmi.kinds", "fmi.fmi3",
             "fmi.model_description3", "native")),
    ("master", ("master", "master.*")),
    ("systems", ("scenarios", "systems", "loop")),
    ("tooling", ("fmi.build", "fmi.build3", "fmi.validate", "fmi.readme", "build", "ssp", "reference", "metrics", "sweep",
                 "sweep.*", "cluster", "crosscheck", "studies", "report", "tuning", "sensitivity",
                 "comparison", "plot", "export", "external")),
    ("cli", ("cli", "__main__")),
)


def declared_layers(src: Path) -> tuple | None:
    """``LAYERS`` of the package's ``__init__`` (read from its AST), or None."""
    for node in ast.parse((src / "__init__.py").read_text()).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "LAYERS" for t in node.targets):
            return tuple(ast.literal_eval(node.value))
    return None


class Layering:
    """The layer of each module of one tree: its folder (``LAYERS``), or a flat tree's patterns."""

    def __init__(self, src: Path):
        self.folders = declared_layers(src)
        self.names = self.folders or tuple(n for n, _ in FLAT_LAYERS)
        self.level = {name: i for i, name in enumerate(self.names)}

    def __call__(self, mod: str) -> str:
        if self.folders is None:
            for name, patterns in FLAT_LAYERS:
                if any(fnmatch(mod, p) for p in patterns):
                    return name
            return "unlayered"
        if mod == "":
            return self.folders[0]
        if mod == "__main__":
            return self.folders[-1]
        top = mod.split(".")[0]
        return top if top in self.folders and "." in mod or top in self.folders and mod == top else "unlayered"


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
    layer = Layering(src)
    mods = modules(src)
    edges = {m: imports(m, f, mods, package) for m, f in mods.items()}
    graph = {m: {t for t, _, _ in e} for m, e in edges.items()}
    eager = {m: {t for t, lazy, _ in e if not lazy} for m, e in edges.items()}
    upward = sorted((m, t, line, lazy) for m, e in edges.items() for t, lazy, line in e
                    if layer(m) in layer.level and layer(t) in layer.level and layer.level[layer(t)] > layer.level[layer(m)])
    lines = {m: len(f.read_text().splitlines()) for m, f in mods.items()}
    native = {str(f.relative_to(src)): len(f.read_text(errors="replace").splitlines())
              for f in sorted(src.rglob("*")) if f.suffix in (".c", ".h")}
    return {"package": package, "modules": mods, "edges": edges, "graph": graph, "cycles": cycles(graph),
            "eager_cycles": cycles(eager), "upward": upward, "lines": lines, "native": native,
            "unlayered": sorted(m for m in mods if layer(m) == "unlayered"), "layer": layer,
            "folders": folders(mods, src)}


def folders(mods: dict, src: Path) -> dict:
    """{package folder (relative, "" the top): number of modules directly in it}."""
    out = {}
    for m, f in mods.items():
        rel = f.parent.relative_to(src).as_posix()
        out[rel if rel != "." else ""] = out.get(rel if rel != "." else "", 0) + 1
    return dict(sorted(out.items()))


def name(package: str, mod: str) -> str:
    return f"{package}.{mod}" if mod else package


def report(a: dict, graph: bool = False) -> str:
    p, lines = a["package"], a["lines"]
    out = [f"## {p}: {len(lines)} modules, {sum(lines.values())} lines of Python"
           + (f", {sum(a['native'].values())} of C" if a["native"] else ""), "",
           "| module | layer | lines | imports (internal) |", "|---|---|---|---|"]
    for m in sorted(lines, key=lambda m: (-lines[m], m)):
        out.append(f"| {name(p, m)} | {a['layer'](m)} | {lines[m]} | {len(a['graph'][m])} |")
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
    out.append("modules per folder: " + ", ".join(f"{d or '(top)'} {n}" for d, n in a["folders"].items()))
    out.append(f"upward imports (against the layering {' < '.join(a['layer'].names)}): {len(a['upward'])}")
    out += [f"  - {name(p, m)} ({a['layer'](m)}) -> {name(p, t)} ({a['layer'](t)}), line {line}{' (lazy)' if lazy else ''}"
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
            "folders": len(a["folders"]), "most modules in one folder": max(a["folders"].values()),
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
