"""The system loader: an .ssp file -> :class:`System` (components, connections, parameter values,
default experiment), checked against the FMUs' model descriptions.

The SSD is read with fmpy's SSP reader (``fmpy.ssp.ssd.read_ssd``, schema-validated).  fmpy does not
read ``DefaultExperiment`` nor its annotations, so those few attributes are taken from the same
document with lxml (fmpy's own dependency) and fmpy's namespace table.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.ssp.ssd import ns, read_ssd
from lxml import etree


class SystemError_(Exception):
    """A bad SSP; the message is one line naming the element."""


@dataclass
class Variable:
    name: str
    vr: int
    type: str
    causality: str
    variability: str


@dataclass
class Component:
    name: str
    source: str
    fmu: Path
    unzip_dir: Path
    model_description: object
    variables: dict = field(default_factory=dict)       # name -> Variable
    parameters: dict = field(default_factory=dict)      # name -> (type, python value)
    feedthrough: dict = field(default_factory=dict)     # output name -> set of input names

    @property
    def outputs(self):
        return [v for v in self.variables.values() if v.causality == "output"]


@dataclass(frozen=True)
class Connection:
    src: str
    src_var: str
    dst: str
    dst_var: str

    def __str__(self):
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass
class System:
    path: Path
    components: dict            # name -> Component, in SSD order
    connections: list
    start_time: float = 0.0
    stop_time: float | None = None
    step: float | None = None   # OSP FixedStepAlgorithm baseStepSize
    workdir: Path | None = None

    def close(self):
        if self.workdir is not None:
            shutil.rmtree(self.workdir, ignore_errors=True)
            self.workdir = None


_OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"


def _convert(param, var: Variable, comp: str):
    where = f"component {comp!r}: parameter {param.name!r}"
    if param.type != var.type:
        raise SystemError_(f"{where} is bound as {param.type} but the FMU declares {var.type}")
    try:
        if var.type == "Real":
            return float(param.value)
        if var.type == "Integer":
            return int(param.value)
        if var.type == "Boolean":
            if param.value not in ("true", "false", "1", "0"):
                raise ValueError(param.value)
            return param.value in ("true", "1")
    except (TypeError, ValueError):
        raise SystemError_(f"{where}: value {param.value!r} is not a valid {var.type}") from None
    raise SystemError_(f"{where}: type {var.type} is not supported")


def _default_experiment(path: Path):
    with zipfile.ZipFile(path) as z:
        root = etree.parse(z.open("SystemStructure.ssd")).getroot()
    de = root.find("ssd:DefaultExperiment", namespaces=ns)
    if de is None:
        return 0.0, None, None
    start = float(de.get("startTime", 0.0))
    stop = de.get("stopTime")
    step = None
    for algo in de.iter(f"{{{_OSP}}}FixedStepAlgorithm"):
        step = float(algo.get("baseStepSize"))
    return start, None if stop is None else float(stop), step


def _feedthrough(md) -> dict:
    """output name -> names of the inputs it depends on directly (ModelStructure/Outputs)."""
    out = {}
    for unknown in md.outputs:
        deps = unknown.dependencies
        out[unknown.variable.name] = {d.name for d in deps if d.causality == "input"} if deps is not None else None
    return out


def load_ssp(path) -> System:
    """Read, check and unpack an .ssp.  Raises SystemError_ with a one-line message."""
    path = Path(path)
    if not path.is_file():
        raise SystemError_(f"{path}: no such file")
    if not zipfile.is_zipfile(path):
        raise SystemError_(f"{path}: not an SSP (not a zip archive)")
    try:
        ssd = read_ssd(str(path))
    except KeyError:
        raise SystemError_(f"{path}: no SystemStructure.ssd in the archive") from None
    except Exception as exc:  # fmpy raises plain Exceptions for schema errors
        msg = " ".join(str(exc).split())
        raise SystemError_(f"{path}: invalid SSD: {msg}") from None
    start, stop, step = _default_experiment(path)

    workdir = Path(tempfile.mkdtemp(prefix="ftmanip-ssp-"))
    try:
        with zipfile.ZipFile(path) as z:
            z.extractall(workdir)
        components = {}
        for el in ssd.system.elements:
            where = f"component {el.name!r}"
            if el.source is None:
                raise SystemError_(f"{where} has no source FMU")
            fmu = workdir / el.source
            if not fmu.is_file():
                raise SystemError_(f"{where}: FMU {el.source!r} is missing from the SSP")
            try:
                md = read_model_description(str(fmu))
            except Exception as exc:
                raise SystemError_(f"{where}: {el.source}: not a readable FMU ({exc})") from None
            if md.coSimulation is None:
                raise SystemError_(f"{where}: {el.source} does not support co-simulation")
            unzip = Path(extract(str(fmu), unzipdir=str(workdir / f"_{el.name}")))
            variables = {v.name: Variable(v.name, v.valueReference, v.type, v.causality, v.variability)
                         for v in md.modelVariables}
            comp = Component(el.name, el.source, fmu, unzip, md, variables, feedthrough=_feedthrough(md))
            for c in el.connectors:
                var = variables.get(c.name)
                if var is None:
                    raise SystemError_(f"{where}: connector {c.name!r} is not a variable of {el.source}")
                if c.kind in ("input", "output") and var.causality != c.kind:
                    raise SystemError_(f"{where}: connector {c.name!r} is declared {c.kind} but is "
                                       f"{var.causality} in {el.source}")
            for binding in el.parameterBindings:
                for pset in binding.parameterValues:
                    for prm in pset.parameters:
                        var = variables.get(prm.name)
                        if var is None or var.causality != "parameter":
                            raise SystemError_(f"{where}: parameter {prm.name!r} in {binding.source or 'the SSD'} "
                                               f"is not a parameter of {el.source}")
                        comp.parameters[prm.name] = (var.type, _convert(prm, var, el.name))
            components[el.name] = comp

        connections = []
        for c in ssd.system.connections:
            conn = Connection(c.startElement, c.startConnector, c.endElement, c.endConnector)
            for end, name, var, kind in ((conn.src, "start", conn.src_var, "output"),
                                         (conn.dst, "end", conn.dst_var, "input")):
                if end is None:
                    raise SystemError_(f"connection {conn}: system-level connectors are not supported "
                                       "(connect component connectors)")
                comp = components.get(end)
                if comp is None:
                    raise SystemError_(f"connection {conn}: unknown component {end!r}")
                v = comp.variables.get(var)
                if v is None:
                    raise SystemError_(f"connection {conn}: {end!r} has no variable {var!r}")
                if v.causality != kind:
                    raise SystemError_(f"connection {conn}: {end}.{var} is {v.causality}, must be {kind} "
                                       f"at the {name} of a connection")
                if v.type != "Real":
                    raise SystemError_(f"connection {conn}: {end}.{var} is {v.type}; only Real is supported")
            connections.append(conn)
        seen = {}
        for conn in connections:
            key = (conn.dst, conn.dst_var)
            if key in seen:
                raise SystemError_(f"connection {conn}: input already connected by {seen[key]}")
            seen[key] = conn
    except BaseException:
        shutil.rmtree(workdir, ignore_errors=True)
        raise
    return System(path, components, connections, start, stop, step, workdir)
