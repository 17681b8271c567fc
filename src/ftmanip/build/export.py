"""``ftmanip export DIR``: the built FMUs and SSPs, ready for other tools, with a README of each.

``DIR/<Model>.fmu`` for every FMU of :data:`ftmanip.build.project.FMU_NAMES`, ``DIR/<System>.ssp`` for every
system of :data:`ftmanip.systems.catalogue.SYSTEMS` (each SSP carries its FMUs), and ``DIR/README.md``, made
from the FMUs' model descriptions and the systems' descriptions.  Each file is written atomically;
other files in DIR are left alone.  The layout is flat on purpose: a folder holding ``fmus/`` and
``ssp/`` would be taken for a checkout by ``ftmanip.core.layout``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from ftmanip.core import names
from ftmanip.core.files import atomic_path, check_output_dir


def _ports(md, causality: str) -> str:
    ports = []
    for v in md.modelVariables:
        if v.causality == causality:
            base, index = names.split(v.name)
            name = base if index is None else f"{base}[j]"
            if name not in ports:
                ports.append(name)
    return ", ".join(f"`{n}`" for n in ports)


def readme(fmus, ssps) -> str:
    """The README of an export: a table of the FMUs and one of the SSPs."""
    from fmpy import read_model_description

    from ftmanip import __version__
    from ftmanip.systems.catalogue import SYSTEMS

    lines = [f"# ftmanip {__version__}: FMUs and SSP systems", "",
             "Written by `ftmanip export`.  The FMI 2.0 co-simulation FMUs of Chen, Yang, Zhang and Liu, "
             "\"Finite-time trajectory tracking control for rigid 3-DOF manipulators with disturbances\" "
             "(IEEE Access 6, 2018), and the SSP 1.0 systems that wire them.",
             "",
             "A host needs nothing but a CPython >= 3.8 shared library (`libpython3.N.so.1.0`) on Linux x86_64: "
             "each FMU starts Python itself when the host has none.  On win64 the host must provide Python.  "
             "Joint 1 is prismatic (m, N), joints 2 and 3 revolute (rad, N.m).", "",
             "| FMU | what it is | inputs | outputs | parameters |", "|---|---|---|---|---|"]
    for path in fmus:
        md = read_model_description(str(path), validate=False)
        n_par = sum(v.causality == "parameter" for v in md.modelVariables)
        lines.append(f"| `{path.name}` | {md.description} | {_ports(md, 'input') or '(none)'} | "
                     f"{_ports(md, 'output')} | {n_par} |")
    lines += ["", "| SSP | the system |", "|---|---|"]
    for path in ssps:
        lines.append(f"| `{path.name}` | {SYSTEMS[path.stem].description} |")
    lines += ["", "The connections are component to component (`plant.x[j]` -> `controller.x[j]`, ...); "
              "the communication step is the SSP's DefaultExperiment (and libcosim's OSP annotation).", "",
              "```sh", "fmpy simulate ClosedLoop.fmu                     # the corrected closed loop, one FMU",
              "ftmanip run Manipulator_corrected.ssp --output corrected.csv   # the SSP with ftmanip's master",
              "```", ""]
    return "\n".join(lines)


def export(dest, progress=lambda path: None) -> list[Path]:
    """Build what is stale, then copy the FMUs and SSPs into ``dest`` and write its README.md."""
    from ftmanip.core import layout
    from ftmanip.build import ssp
    from ftmanip.build.project import FMU_NAMES, build_all, fmu_path
    from ftmanip.systems.catalogue import SYSTEMS

    dest = check_output_dir(dest, what=f"export folder {dest}")
    for built in (layout.fmu_dir(), layout.ssp_dir()):
        if dest.resolve() == built.resolve():
            raise OSError(f"export folder {dest} is where ftmanip builds: choose another folder")
    for _ in build_all():
        pass
    sources = [fmu_path(n) for n in FMU_NAMES] + [ssp.ssp_path(s) for s in SYSTEMS.values()]
    written = []
    for src in sources:
        with atomic_path(dest / src.name) as tmp:
            shutil.copyfile(src, tmp)
        written.append(dest / src.name)
        progress(dest / src.name)
    with atomic_path(dest / "README.md") as tmp:
        tmp.write_text(readme(sources[:len(FMU_NAMES)], sources[len(FMU_NAMES):]))
    written.append(dest / "README.md")
    progress(dest / "README.md")
    return written
