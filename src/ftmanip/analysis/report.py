"""The generated parts of the docs: every table and figure of docs/ and the README comes from
one command, ``ftmanip docs``, so no number is typed by hand.

A generated block in a Markdown file is delimited by two comments; the first names what
generates it::

    <!-- ftmanip docs: study convergence -->
    | ... the table ... |
    <!-- end -->

Block names: ``study NAME`` (a table of ftmanip.analysis.studies), ``summary`` (the convergence line of
``ftmanip run``), ``sweep SPEC`` (the tables of a robustness study, ftmanip.analysis.sweep.markdown),
``crosscheck`` (the experiments of ``ftmanip export-cross-check`` and the committed references'
sizes), ``fmus`` (the README's table of the FMUs), ``layout`` (the README's table of the packages), ``bench SCRIPT ARGS`` (what ``python benchmarks/SCRIPT ARGS`` prints: timings, machine-dependent,
so regenerated but never checked), ``external ARGS`` (what ``python -m ftmanip.analysis.other_masters ARGS``
prints: other masters against ours, timed, never checked).
``ftmanip docs --check`` regenerates and compares instead of writing; the tests check every fast
block (under a minute each, ftmanip.analysis.studies.STUDIES) this way, so a table that drifts from the
code fails CI.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ftmanip.core.files import atomic_path

BLOCK = re.compile(r"(<!-- ftmanip docs: (?P<name>[^>]*?) -->\n)(?P<body>.*?)(<!-- end -->)", re.S)
DOCS = ("README.md", "docs")


@dataclass(frozen=True)
class Finding:
    """A block whose committed text differs from what its generator gives now."""

    path: Path
    name: str

    def __str__(self):
        return f"{self.path}: block '{self.name}' is stale: regenerate it with ftmanip docs --only '{self.name}'"


def documents(root: Path) -> list[Path]:
    """The Markdown files that may hold generated blocks: the README and docs/*.md."""
    out = [root / "README.md"] if (root / "README.md").is_file() else []
    return out + sorted((root / "docs").glob("*.md"))


def blocks(text: str) -> list[str]:
    """Names of the generated blocks of a Markdown text, in order."""
    return [m.group("name").strip() for m in BLOCK.finditer(text)]


def is_fast(name: str) -> bool:
    """True for a block that takes under a minute (checked by the tests)."""
    from ftmanip.analysis.studies import STUDIES

    kind, _, arg = name.partition(" ")
    if kind == "study":
        return arg in STUDIES and STUDIES[arg][1]
    return kind in ("summary", "crosscheck", "fmus", "layout")


def generate(name: str, root: Path, check: bool = False) -> str:
    """The Markdown of block ``name`` (without a final newline); ``check``: write nothing (a
    sweep block resumes a copy of its table and draws its figures into a temporary folder)."""
    kind, _, arg = name.partition(" ")
    if kind == "study":
        from ftmanip.analysis.studies import markdown

        return markdown(arg)
    if kind == "summary":
        from ftmanip.analysis import metrics
        from ftmanip.systems import inprocess
        from ftmanip.systems.scenarios import CORRECTED

        s = metrics.summarize(inprocess.simulate(CORRECTED))
        return (f"`Ta {s.Ta:.3f} s, Tc {s.Tc:.3f} s, Ttol {s.Ttol:.3f} s; max |x - xd| for t >= "
                f"{metrics.WINDOWS.tracking:g} s: "
                f"{', '.join(f'{e:.2e}' for e in s.tracking_max)}`")
    if kind == "sweep":
        from ftmanip.analysis import sweep

        return sweep.markdown(root / arg, check=check)
    if kind == "tuning":
        from ftmanip.analysis import tuning

        return tuning.markdown(root / arg, check=check)
    if kind == "crosscheck":
        from ftmanip.build.crosscheck import markdown

        return markdown(root)
    if kind == "fmus":
        return fmu_table()
    if kind == "layout":
        return layout_table()
    if kind == "external":
        p = subprocess.run([sys.executable, "-m", "ftmanip.analysis.other_masters", *shlex.split(arg)], cwd=root,
                           capture_output=True, text=True)
        if p.returncode != 0:
            raise ValueError(f"generated block {name!r}: python -m ftmanip.analysis.other_masters failed: "
                             f"{(p.stderr.strip().splitlines() or ['no output'])[-1]}")
        return p.stdout.strip()
    if kind == "bench":
        script, *args = shlex.split(arg)
        path = root / "benchmarks" / script
        if not script or "/" in script or not path.is_file():
            raise ValueError(f"generated block {name!r}: no benchmark benchmarks/{script}")
        p = subprocess.run([sys.executable, str(path), *args], cwd=root, capture_output=True, text=True)
        if p.returncode != 0:
            raise ValueError(f"generated block {name!r}: {script} failed: "
                             f"{(p.stderr.strip().splitlines() or ['no output'])[-1]}")
        return p.stdout.strip()
    raise ValueError(f"generated block {name!r}: unknown kind {kind!r} (allowed: study, summary, sweep, tuning, bench, crosscheck, fmus, layout, external)")


# what an FMU's outputs are, in a few words, where its signal names do not say it (the README's table)
SUMMARIES = {
    "Encoder": "quantized, noisy, delayed",
    "Actuator": "lag T_a, rate and torque limits; tau_lag the lag's state",
}


def fmu_table() -> str:
    """The README's table of the FMUs: each kind's signals (ftmanip.models.registry) and
    :data:`SUMMARIES`, then ClosedLoop."""
    from ftmanip.models.registry import KINDS
    from ftmanip.core.layout import FMI3_DIR
    from ftmanip.systems.catalogue import FMU_NAMES

    def names(signals):
        return ", ".join(f"`{s.name}[j]`" if s.size else f"`{s.name}`" for s in signals)

    def editions(name):  # the FMI 2.0 and FMI 3.0 builds of one kind (ftmanip.core.layout)
        return f"FMI 2.0 `fmus/{name}.fmu`, FMI 3.0 `fmus/{FMI3_DIR}/{name}.fmu`"

    rows = ["| FMU | inputs | outputs | editions | readme |", "|---|---|---|---|---|"]
    for name in FMU_NAMES:
        k = KINDS[name]
        outs = names(k.outputs) + (f" ({SUMMARIES[name]})" if name in SUMMARIES else "")
        rows.append(f"| `{name}` | {names(k.inputs)} | {outs} | {editions(name)} | [fmus/{name}/readme.md](fmus/{name}/readme.md) |")
    rows.append("| `ClosedLoop` (the corrected system in one FMU) | `plant.tau_ext[j]` | every output as "
                f"`component.variable[j]` | {editions('ClosedLoop')} | [fmus/ClosedLoop/readme.md](fmus/ClosedLoop/readme.md) |")
    return "\n".join(rows)


def layout_table() -> str:
    """The README's table of the package: one row per package in layer order (``ftmanip.LAYERS``),
    its subpackages after it, with what lives there (the first paragraph of its ``__init__``
    docstring) and the layers it may import besides its own."""
    import ast

    import ftmanip

    top = Path(ftmanip.__file__).parent
    rows = ["| package | what lives there | imports, besides its own layer |", "|---|---|---|"]
    for i, layer in enumerate(ftmanip.LAYERS):
        below = ", ".join(f"`{n}`" for n in ftmanip.LAYERS[:i]) or "nothing of ftmanip"
        inits = sorted((p for p in (top / layer).rglob("__init__.py") if "__pycache__" not in p.parts),
                       key=lambda p: p.parent.relative_to(top).parts)
        for init in inits:
            doc = ast.get_docstring(ast.parse(init.read_text())) or ""
            text = " ".join(doc.split("\n\n")[0].split())
            rows.append(f"| `{init.parent.relative_to(top).as_posix()}/` | {text} | {below} |")
    return "\n".join(rows)


def regenerate(root: Path, only=None, fast: bool = False, check: bool = False, log=print) -> list[Finding]:
    """Regenerate the blocks of every document under ``root`` (``only``: these names; ``fast``: the
    fast ones).  ``check``: write nothing, return the stale blocks.  Each block is generated once
    even where several documents hold it."""
    cache: dict[str, str] = {}
    findings = []
    for path in documents(root):
        text = path.read_text()

        def body(m):
            name = m.group("name").strip()
            if (only and name not in only) or (fast and not is_fast(name)):
                return m.group(0)
            if name not in cache:
                t0 = time.perf_counter()
                cache[name] = generate(name, root, check).rstrip("\n") + "\n"
                log(f"{name}: {time.perf_counter() - t0:.1f} s")
            if check and cache[name] != m.group("body"):
                findings.append(Finding(path.relative_to(root), name))
            return m.group(1) + cache[name] + m.group(4)

        new = BLOCK.sub(body, text)
        if not check and new != text:
            with atomic_path(path) as tmp:
                Path(tmp).write_text(new)
            log(f"updated {path.relative_to(root)}")
    if only:
        missing = set(only) - set(cache)
        if missing:
            raise ValueError(f"no generated block named {', '.join(sorted(map(repr, missing)))} in the docs")
    return findings


def figures(root: Path, log=print) -> list[Path]:
    """The report's figures: both scenarios' runs plotted into docs/figures/<scenario>/."""
    from ftmanip.systems import inprocess
    from ftmanip.analysis.plot import plot_results
    from ftmanip.systems.scenarios import CORRECTED, PAPER

    out = []
    for sc in (CORRECTED, PAPER):
        try:
            r = inprocess.simulate(sc)
        except inprocess.Diverged as exc:
            r = exc.result
        out += plot_results(r, root / "docs" / "figures" / sc.name)
        log(f"figures: docs/figures/{sc.name}")
    return out
