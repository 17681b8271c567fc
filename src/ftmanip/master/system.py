"""The system loader: an .ssp file -> :class:`System` (components, connections, parameter values,
default experiment), checked against the FMUs' model descriptions.

The SSD is read with fmpy's SSP reader (``fmpy.ssp.ssd.read_ssd``, schema-validated).  fmpy does not
read ``DefaultExperiment`` nor its annotations, so those few attributes are taken from the same
document with lxml (fmpy's own dependency) and fmpy's namespace table.
"""

from __future__ import annotations

import dataclasses
import math
import posixpath
import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.ssp.ssd import ns, read_ssd
from lxml import etree

from ftmanip.core.validation import number, quoted


class SystemError_(Exception):
    """A bad SSP; the message is one line naming the element."""


@dataclass
class Variable:
    name: str
    vr: int
    type: str
    causality: str
    variability: str
    start: object = None
    min: float | None = None
    max: float | None = None
    # FMI 3.0 arrays: the array itself has ``size`` elements (and index None); each element is a
    # Variable of its own, ``name[i]``, with the array's vr and its 0-based ``index`` in it
    size: int = 1
    index: int | None = None
    fmi_type: str | None = None   # the FMI 3.0 type (Float64, Int32, ...); None for FMI 2.0

    @property
    def is_array(self) -> bool:
        return self.index is None and self.size != 1


@dataclass
class Component:
    name: str
    source: str
    fmu: Path
    unzip_dir: Path
    model_description: object
    variables: dict = field(default_factory=dict)       # name -> Variable
    parameters: dict = field(default_factory=dict)      # name -> (type, python value)
    feedthrough: dict = field(default_factory=dict)     # output name -> set of input names (None: all)
    origins: dict = field(default_factory=dict)         # parameter name -> where its value came from

    @property
    def outputs(self):
        """The scalar outputs (an FMI 3.0 array output counts as its elements)."""
        return [v for v in self.variables.values() if v.causality == "output" and not v.is_array]

    @property
    def fmi_version(self) -> str:
        return self.model_description.fmiVersion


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
    owns_workdir: bool = True

    def copy(self) -> "System":
        """A system to edit and run (its parameters, origins and feedthrough are its own) on the same
        unpacked FMUs; closing it leaves them to the original."""
        comps = {n: dataclasses.replace(c, parameters=dict(c.parameters), origins=dict(c.origins),
                                        feedthrough=dict(c.feedthrough)) for n, c in self.components.items()}
        return dataclasses.replace(self, components=comps, connections=list(self.connections), owns_workdir=False)

    def close(self):
        if self.workdir is not None and self.owns_workdir:
            shutil.rmtree(self.workdir, ignore_errors=True)
        self.workdir = None


_OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
SSD = "SystemStructure.ssd"
MAX_EXTRACT_BYTES = 2**30   # uncompressed bytes unpacked from one SSP: its FMUs and what they hold
_UNSAFE_NAME = re.compile(r"[./\\\x00-\x1f\x7f]")


def name_problem(name) -> str | None:
    """Why a component name cannot be used (it labels result columns ``name.variable``), or None."""
    if not name:
        return "is empty"
    if _UNSAFE_NAME.search(name):
        return "must not contain '.', '/', '\\' or control characters"
    return None


def member_problem(source, names) -> str | None:
    """Why ``source`` (a reference from the SSD) does not name an entry of the archive whose entry
    names are ``names``, or None.  References are archive-relative: no scheme, no absolute path, no
    '..'; a source outside the archive is never read."""
    if not source:
        return "is empty"
    if "\\" in source or "\x00" in source:
        return "must be a relative path with '/' separators"
    if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", source) or source.startswith("/"):
        return "points outside the archive (a URI or an absolute path): only entries of the SSP are loaded"
    norm = posixpath.normpath(source)
    if norm == ".." or norm.startswith("../"):
        return "points outside the archive ('..'): only entries of the SSP are loaded"
    if norm not in names:
        return "is missing from the archive"
    return None


def archive_member(source, names) -> str:
    """The normalised entry name ``source`` refers to; ValueError with :func:`member_problem`."""
    problem = member_problem(source, names)
    if problem:
        raise ValueError(problem)
    return posixpath.normpath(source)


def _convert(param, var: Variable, comp: str):
    where = f"component {quoted(comp)}: parameter {quoted(param.name)}"
    if param.type != var.type:
        raise SystemError_(f"{where} is bound as {param.type} but the FMU declares {var.type}")
    try:
        if var.type == "Real":
            return number(param.value.strip()) if isinstance(param.value, str) else float(param.value)
        if var.type == "Integer":
            return int(param.value)
        if var.type == "Boolean":
            if param.value not in ("true", "false", "1", "0"):
                raise ValueError(param.value)
            return param.value in ("true", "1")
    except (TypeError, ValueError):
        raise SystemError_(f"{where}: value {quoted(param.value)} is not a valid {var.type}") from None
    raise SystemError_(f"{where}: type {var.type} is not supported")


def _time(el, attr: str, where: str) -> float | None:
    text = el.get(attr)
    if text is None:
        return None
    try:
        v = number(text.strip())
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise SystemError_(f"{where}: {attr} = {quoted(text)} is not a finite number")
    return v


def default_experiment(root):
    de = root.find("ssd:DefaultExperiment", namespaces=ns)
    if de is None:
        return 0.0, None, None
    start = _time(de, "startTime", "DefaultExperiment") or 0.0
    stop = _time(de, "stopTime", "DefaultExperiment")
    step = None
    for algo in de.iter(f"{{{_OSP}}}FixedStepAlgorithm"):
        step = _time(algo, "baseStepSize", "DefaultExperiment: osp:FixedStepAlgorithm")
        if step is None:
            raise SystemError_("DefaultExperiment: osp:FixedStepAlgorithm has no baseStepSize")
        if step <= 0:
            raise SystemError_(f"DefaultExperiment: osp:FixedStepAlgorithm baseStepSize = {step:g} is out of "
                               "range: must be > 0")
    if stop is not None and stop <= start:
        raise SystemError_(f"DefaultExperiment: stopTime = {stop:g} is out of range: must be > startTime = {start:g}")
    return start, stop, step


def references(root):
    """(element kind, label, source) of every file the SSD references: Component FMUs,
    ParameterBinding SSVs, ParameterMapping SSMs, SignalDictionary SSBs."""
    for el in root.iter():
        if not isinstance(el.tag, str) or el.get("source") is None:
            continue
        kind = etree.QName(el).localname
        owner = el
        while owner is not None and owner.get("name") is None:
            owner = owner.getparent()
        label = "the SSD" if owner is None else f"{etree.QName(owner).localname.lower()} {quoted(owner.get('name'))}"
        if owner is not el:
            label += f": {kind}"
        yield kind, label, el.get("source")


# FMI 3.0 types as the SSP (and FMI 2.0) types the master binds and connects
FMI3_TYPES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}


def array_size(v) -> int:
    """The number of elements of an FMI 3.0 variable (1 for a scalar): each dimension's start, or
    the start of the structural parameter it refers to."""
    n = 1
    for d in v.dimensions:
        start = d.start if d.start is not None else (d.variable.start if d.variable is not None else None)
        try:
            n *= int(start)
        except (TypeError, ValueError):
            raise ValueError(f"variable {quoted(v.name)}: a dimension has no size") from None
    return n


def _element_starts(v, n):
    if v.start is None:
        return [None] * n
    parts = str(v.start).split()
    return parts if len(parts) == n else [None] * n


def variables_of(md) -> dict:
    """name -> Variable of a model description.  FMI 3.0: the types as FMI 2.0 names them where they
    have an equal (Float64 Real, Int32 Integer), and every element of an array as ``name[i]``
    (``name[i,j]`` with several dimensions, row-major, 1-based) beside the array itself."""
    def num(x):
        return None if x is None else float(x)

    if not md.fmiVersion.startswith("3."):
        return {v.name: Variable(v.name, v.valueReference, v.type, v.causality, v.variability, v.start,
                                 num(getattr(v, "min", None)), num(getattr(v, "max", None)))
                for v in md.modelVariables}
    out = {}
    for v in md.modelVariables:
        typ = FMI3_TYPES.get(v.type, v.type)
        lo, hi = num(v.min) if typ == "Real" else None, num(v.max) if typ == "Real" else None
        if not v.dimensions:
            out[v.name] = Variable(v.name, v.valueReference, typ, v.causality, v.variability, v.start, lo, hi,
                                   fmi_type=v.type)
            continue
        n = array_size(v)
        out[v.name] = Variable(v.name, v.valueReference, typ, v.causality, v.variability, v.start, lo, hi,
                               size=n, fmi_type=v.type)
        shape = [int(d.start if d.start is not None else d.variable.start) for d in v.dimensions]
        for k, start in enumerate(_element_starts(v, n)):
            idx, rest = [], k
            for size in reversed(shape):
                idx.append(rest % size + 1)
                rest //= size
            label = f"{v.name}[{','.join(map(str, reversed(idx)))}]"
            out[label] = Variable(label, v.valueReference, typ, v.causality, v.variability, start, lo, hi,
                                  size=n, index=k, fmi_type=v.type)
    return out


def feedthrough_of(md) -> dict:
    """output name -> names of the inputs it depends on directly (ModelStructure/Outputs).  FMI 3.0
    arrays: each element of an output depends on every element of the arrays it names."""
    variables = variables_of(md) if md.fmiVersion.startswith("3.") else None
    out = {}
    for unknown in md.outputs:
        deps = unknown.dependencies
        names = {d.name for d in deps if d.causality == "input"} if deps is not None else None
        if variables is None:
            out[unknown.variable.name] = names
            continue
        if names is not None:
            names = {e.name for n in names for e in _elements(variables, n)}
        for e in _elements(variables, unknown.variable.name):
            out[e.name] = names
    return out


def _elements(variables, name):
    """The scalar Variables of ``name``: itself, or an array's elements."""
    v = variables[name]
    if not v.is_array:
        return [v]
    return [e for e in variables.values() if e.vr == v.vr and e.index is not None]


def expand_connection(conn, components) -> list:
    """A connection between two FMI 3.0 arrays as the connections of their elements (the master
    moves scalars; an element of an array may also be connected alone, as ``x[2]``)."""
    a = components[conn.src].variables[conn.src_var]
    b = components[conn.dst].variables[conn.dst_var]
    if not (a.is_array or b.is_array):
        return [conn]
    if a.size != b.size or not (a.is_array and b.is_array):
        what = lambda c, v: f"{c}.{v.name} ({f'an array of {v.size}' if v.is_array else 'a scalar'})"  # noqa: E731
        raise SystemError_(f"connection {conn}: connects {what(conn.src, a)} to {what(conn.dst, b)}: connect "
                           "arrays of the same size, or their elements (name[i]) one by one")
    src = _elements(components[conn.src].variables, conn.src_var)
    dst = _elements(components[conn.dst].variables, conn.dst_var)
    return [Connection(conn.src, s.name, conn.dst, d.name) for s, d in zip(src, dst)]


class _Budget:
    """Bytes left to unpack from one SSP (MAX_EXTRACT_BYTES, from the sizes the zip declares;
    zipfile never inflates an entry past its declared size)."""

    def __init__(self, limit: int):
        self.left = limit
        self.limit = limit

    def take(self, nbytes: int, what: str):
        if nbytes > self.left:
            raise SystemError_(f"{what}: unpacking it would exceed the limit of {self.limit / 2**20:g} MiB per SSP "
                               "(ftmanip.master.system.MAX_EXTRACT_BYTES)")
        self.left -= nbytes


def load_ssp(path, max_bytes: int = MAX_EXTRACT_BYTES, tmpdir=None) -> System:
    """Read, check and unpack an .ssp.  Raises SystemError_ with a one-line message.

    The archive is untrusted data: only the entries the SSD references are unpacked (at most
    ``max_bytes`` in all, FMU contents included), into a fresh temporary folder under names
    ftmanip chooses (never a component name or a source path); a source outside the archive
    (absolute, a URI, or climbing with '..') is refused.  ``tmpdir``: where the temporary folder
    goes (default: the system's temporary folder)."""
    path = Path(path)
    if not path.is_file():
        raise SystemError_(f"{path}: no such file")
    try:
        z = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError):
        raise SystemError_(f"{path}: not an SSP (not a zip archive)") from None
    workdir = None
    try:
        names = set(z.namelist())
        if SSD not in names:
            raise SystemError_(f"{path}: no {SSD} in the archive")
        try:
            root = etree.parse(z.open(SSD)).getroot()
        except etree.XMLSyntaxError as exc:
            raise SystemError_(f"{path}: {SSD} is not well-formed XML: {exc}") from None
        for _, label, src in references(root):
            problem = member_problem(src, names)
            if problem:
                raise SystemError_(f"{path}: {label} source {quoted(src)} {problem}")
        try:
            ssd = read_ssd(str(path))
        except Exception as exc:  # fmpy raises plain Exceptions for schema errors
            msg = " ".join(str(exc).split())
            raise SystemError_(f"{path}: invalid SSD: {msg}") from None
        start, stop, step = default_experiment(root)

        budget = _Budget(max_bytes)
        workdir = Path(tempfile.mkdtemp(prefix="ftmanip-ssp-", dir=tmpdir))
        components = {}
        for index, el in enumerate(ssd.system.elements):
            where = f"component {quoted(el.name)}"
            problem = name_problem(el.name)
            if problem:
                raise SystemError_(f"{where}: the name {problem}")
            if el.name in components:
                raise SystemError_(f"{where} is declared twice: component names must be unique")
            if el.source is None:
                raise SystemError_(f"{where} has no source FMU")
            member = archive_member(el.source, names)
            info = z.getinfo(member)
            budget.take(info.file_size, f"{where}: {el.source}")
            fmu = workdir / f"{index}.fmu"     # names of ours: the archive's never choose a path
            with z.open(info) as src, open(fmu, "wb") as dst:
                shutil.copyfileobj(src, dst)
            try:
                with zipfile.ZipFile(fmu) as fz:
                    budget.take(sum(i.file_size for i in fz.infolist()), f"{where}: the contents of {el.source}")
                md = read_model_description(str(fmu))
            except SystemError_:
                raise
            except Exception as exc:
                raise SystemError_(f"{where}: {el.source}: not a readable FMU ({' '.join(str(exc).split())})") from None
            if md.coSimulation is None:
                raise SystemError_(f"{where}: {el.source} does not support co-simulation")
            try:
                unzip = Path(extract(str(fmu), unzipdir=str(workdir / str(index))))
            except Exception as exc:  # fmpy refuses entry names with drive letters or a leading '/'
                raise SystemError_(f"{where}: {el.source}: {' '.join(str(exc).split())}") from None
            variables = variables_of(md)
            comp = Component(el.name, el.source, fmu, unzip, md, variables, feedthrough=feedthrough_of(md))
            for c in el.connectors:
                var = variables.get(c.name)
                if var is None:
                    raise SystemError_(f"{where}: connector {quoted(c.name)} is not a variable of {el.source}")
                if c.kind in ("input", "output") and var.causality != c.kind:
                    raise SystemError_(f"{where}: connector {quoted(c.name)} is declared {c.kind} but is "
                                       f"{var.causality} in {el.source}")
            bound = {}
            for binding in el.parameterBindings:
                origin = binding.source or "the SSD"
                for pset in binding.parameterValues:
                    for prm in pset.parameters:
                        pname = (binding.prefix or "") + prm.name
                        var = variables.get(pname)
                        if var is None or var.causality != "parameter":
                            raise SystemError_(f"{where}: parameter {quoted(pname)} in {origin} "
                                               f"is not a parameter of {el.source}")
                        if pname in bound:
                            raise SystemError_(f"{where}: parameter {quoted(pname)} is bound twice (in {bound[pname]} "
                                               f"and in {origin})")
                        bound[pname] = origin
                        comp.parameters[pname] = (var.type, _convert(prm, var, el.name))
                        comp.origins[pname] = f"SSV {origin}" if binding.source else "the SSD"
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
                    raise SystemError_(f"connection {conn}: unknown component {quoted(end)}")
                v = comp.variables.get(var)
                if v is None:
                    raise SystemError_(f"connection {conn}: {quoted(end)} has no variable {quoted(var)}")
                if v.causality != kind:
                    raise SystemError_(f"connection {conn}: {end}.{var} is {v.causality}, must be {kind} "
                                       f"at the {name} of a connection")
                if v.type != "Real":
                    raise SystemError_(f"connection {conn}: {end}.{var} is {v.type}; only Real is supported")
            if conn.src == conn.dst:
                raise SystemError_(f"connection {conn}: connects {quoted(conn.src)} to itself; a fixed-step master can "
                                   "only run it with a hidden one-step delay (model the loop inside the FMU)")
            connections += expand_connection(conn, components)
        seen = {}
        for conn in connections:
            key = (conn.dst, conn.dst_var)
            if key in seen:
                raise SystemError_(f"connection {conn}: input already connected by {seen[key]}")
            seen[key] = conn
    except BaseException as exc:
        if workdir is not None:
            shutil.rmtree(workdir, ignore_errors=True)
        if isinstance(exc, ValueError) and not isinstance(exc, SystemError_):
            raise SystemError_(f"{path}: {exc}") from None
        raise
    finally:
        z.close()
    return System(path, components, connections, start, stop, step, workdir)
