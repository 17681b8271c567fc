"""The SSP 1.0 systems of ftmanip.systems.catalogue, one archive each.

Layout (sources committed, archives built by ``ftmanip build``, not committed)::

    ssp/<System>/SystemStructure.ssd
    ssp/<System>/resources/<component>.ssv
    ssp/<System>.ssp      zip: the above + resources/<FMU>.fmu from fmus/

The sources are generated from ftmanip.systems.catalogue (the one description of each system) by
:func:`write_sources` (``python -m ftmanip.build.ssp``); :func:`build_ssps` refuses to pack stale sources
and rebuilds an archive when the sha256 of its inputs (stored in the zip comment) changes.

Conventions that the masters (libcosim, ecos, fmpy, ftmanip.master) need: the literal prefixes
ssd/ssc/ssv/osp; the step in the OSP FixedStepAlgorithm annotation; every SSV named ``default``;
only connected connectors declared; no system-level connectors.
"""

from __future__ import annotations

import hashlib
import posixpath
import tempfile
import zipfile
from functools import lru_cache
from pathlib import Path
from xml.sax.saxutils import quoteattr

from ftmanip.core import names
from ftmanip.core import layout
from ftmanip.core.layout import FMI3_DIR, ssp3_path
from ftmanip.core.files import atomic_path
from ftmanip.core.layout import DIGEST_PREFIX, ssp_path, stored_digest  # noqa: F401 (ssp_path: also ftmanip.build.ssp.ssp_path)
from ftmanip.systems.catalogue import SYSTEMS

SSD = "SystemStructure.ssd"

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}


# --- sources -----------------------------------------------------------------------------------

def _ssv(params: dict) -> str:
    def value(v):
        if isinstance(v, bool):
            return f'<ssv:Boolean value="{str(v).lower()}"/>'
        if isinstance(v, int):
            return f'<ssv:Integer value="{v}"/>'
        return f'<ssv:Real value="{v!r}"/>'

    rows = "".join(f"    <ssv:Parameter name={quoteattr(k)}>{value(v)}</ssv:Parameter>\n" for k, v in params.items())
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<ssv:ParameterSet version="1.0" name="default" xmlns:ssv="{NS["ssv"]}">\n'
            f"  <ssv:Parameters>\n{rows}  </ssv:Parameters>\n</ssv:ParameterSet>\n")


def _ssd(system, connections=None, fmu_dir="resources") -> str:
    connections = system.connections if connections is None else connections
    kinds = {c.name: [] for c in system.components}  # component -> [(connector, kind)]
    for a, ca, b, cb in connections:
        kinds[a].append((ca, "output"))
        kinds[b].append((cb, "input"))
    comps = ""
    for comp in system.components:
        conns = "".join(f'          <ssd:Connector name={quoteattr(n)} kind="{k}"><ssc:Real/></ssd:Connector>\n'
                        for n, k in sorted(kinds[comp.name], key=lambda nk: (nk[1], nk[0])))
        comps += (f'      <ssd:Component name="{comp.name}" source="{fmu_dir}/{comp.fmu}.fmu" '
                  'type="application/x-fmu-sharedlibrary">\n'
                  f"        <ssd:Connectors>\n{conns}        </ssd:Connectors>\n"
                  f'        <ssd:ParameterBindings>\n          <ssd:ParameterBinding source="resources/{comp.name}.ssv"/>\n'
                  f"        </ssd:ParameterBindings>\n      </ssd:Component>\n")
    cons = "".join(f'      <ssd:Connection startElement="{a}" startConnector={quoteattr(ca)} '
                   f'endElement="{b}" endConnector={quoteattr(cb)}/>\n' for a, ca, b, cb in connections)
    xmlns = "".join(f'\n    xmlns:{p}="{u}"' for p, u in NS.items())
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<ssd:SystemStructureDescription version="1.0" name="{system.name}"{xmlns}>\n'
            f'  <ssd:System name="Manipulator" description={quoteattr(system.description)}>\n'
            f"    <ssd:Elements>\n{comps}    </ssd:Elements>\n"
            f"    <ssd:Connections>\n{cons}    </ssd:Connections>\n  </ssd:System>\n"
            f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{float(system.stop_time)!r}">\n'
            '    <ssd:Annotations>\n      <ssc:Annotation type="com.opensimulationplatform">\n'
            f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{float(system.step)!r}"/></osp:Algorithm>\n'
            "      </ssc:Annotation>\n    </ssd:Annotations>\n  </ssd:DefaultExperiment>\n"
            "</ssd:SystemStructureDescription>\n")


def sources() -> dict[str, bytes]:
    """{path relative to ssp/: content} of every committed source, generated now."""
    out = {}
    for system in SYSTEMS.values():
        out[f"{system.name}/{SSD}"] = _ssd(system).encode()
        for comp, params in system.parameters().items():
            out[f"{system.name}/resources/{comp}.ssv"] = _ssv(params).encode()
    return out


def write_sources(dest=None) -> list[Path]:
    """Write the SSD/SSV sources under ``dest`` (default: the checkout's ssp/); returns the paths."""
    dest = layout.ssp_dir() if dest is None else Path(dest)
    paths = []
    for rel, data in sources().items():
        p = dest / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
        paths.append(p)
    return paths


# --- archives ----------------------------------------------------------------------------------

def _write_archive(out: Path, data: dict, force: bool) -> bool:
    """Write the archive ``out`` of ``data`` ({member: bytes}) atomically, with fixed member times and
    the inputs' digest as its comment, unless ``out`` already holds that digest (and not ``force``).
    True if it was written."""
    h = hashlib.sha256()
    for arc, b in data.items():
        h.update(arc.encode() + b"\0" + hashlib.sha256(b).digest())
    if not force and stored_digest(out) == h.hexdigest():
        return False
    with atomic_path(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for arc, b in data.items():
            z.writestr(zipfile.ZipInfo(arc, (1980, 1, 1, 0, 0, 0)), b, zipfile.ZIP_DEFLATED)
        z.comment = DIGEST_PREFIX + h.hexdigest().encode()
    return True


def build_ssps(force: bool = False):
    """Yield (path, built) for ssp/<System>.ssp of every system; rebuilds when the SSD, an SSV or
    an FMU changed (sha256 of all inputs kept in the zip comment)."""
    ssp_dir, fmu_dir = layout.ssp_dir(), layout.fmu_dir()
    stale = [rel for rel, data in sources().items()
             if not (ssp_dir / rel).is_file() or (ssp_dir / rel).read_bytes() != data]
    if stale:
        raise ValueError(f"ssp sources are stale (differ from ftmanip.systems.catalogue): {', '.join(stale)}; "
                         "regenerate them with: python -m ftmanip.build.ssp")
    for system in SYSTEMS.values():
        src = ssp_dir / system.name
        members = {SSD: src / SSD, **{f"resources/{c.name}.ssv": src / "resources" / f"{c.name}.ssv"
                                      for c in system.components},
                   **{f"resources/{c.fmu}.fmu": fmu_dir / f"{c.fmu}.fmu" for c in system.components}}
        data = {arc: p.read_bytes() for arc, p in members.items()}
        out = ssp_dir / f"{system.name}.ssp"
        yield out, _write_archive(out, data, force)


# --- FMI 3.0 editions --------------------------------------------------------------------------



def array_connections(connections) -> list:
    """The connections of a system between FMI 3.0 editions: each set ``a.x[1..n] -> b.y[1..n]``
    (the joint vectors) as one connection of the arrays ``a.x -> b.y``; others as they are."""
    import re

    elem = re.compile(r"^(.*)\[(\d+)\]$")
    groups, order = {}, []
    for a, ca, b, cb in connections:
        ma, mb = elem.match(ca), elem.match(cb)
        key = (a, ma.group(1), b, mb.group(1)) if ma and mb and ma.group(2) == mb.group(2) else (a, ca, b, cb)
        if key not in groups:
            groups[key] = []
            order.append(key)
        groups[key].append(int(ma.group(2)) if ma and mb and ma.group(2) == mb.group(2) else None)
    out = []
    for key in order:
        idx = groups[key]
        if None not in idx and sorted(idx) == list(range(1, len(idx) + 1)) and len(idx) > 1:
            out.append(key)
        else:
            a, ca, b, cb = key
            out += ([(a, names.element(ca, i), b, names.element(cb, i)) for i in idx] if None not in idx else [key])
    return out


def ssd3(system) -> str:
    """The SSD of ``system`` with FMI 3.0 components: array connections; the SSVs stay (each
    element of an array parameter bound by its name ``name[i]``)."""
    return _ssd(system, array_connections(system.connections))


def build_ssps3(force: bool = False):
    """Yield (path, built) for ssp/3.0/<System>.ssp of every system: its SSD with array connections
    (:func:`ssd3`), the same SSVs, the FMI 3.0 editions (built, not committed: made from
    ftmanip.systems.catalogue at every build, rebuilt when an input changes)."""
    ssp_dir, fmu_dir = layout.ssp_dir(), layout.fmu_dir() / FMI3_DIR
    for system in SYSTEMS.values():
        src = ssp_dir / system.name
        data = {SSD: ssd3(system).encode(),
                **{f"resources/{c.name}.ssv": (src / "resources" / f"{c.name}.ssv").read_bytes()
                   for c in system.components},
                **{f"resources/{c.fmu}.fmu": (fmu_dir / f"{c.fmu}.fmu").read_bytes() for c in system.components}}
        out = ssp3_path(system)
        out.parent.mkdir(parents=True, exist_ok=True)
        yield out, _write_archive(out, data, force)


# --- validation --------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def _schema(name: str):
    from lxml import etree
    import fmpy.ssp.ssd

    return etree.XMLSchema(file=str(Path(fmpy.ssp.ssd.__file__).parent / "schema" / name))


def _xml(z: zipfile.ZipFile, name: str, xsd: str, findings: list):
    """Parse ``name`` from the zip and validate it against ``xsd``; returns the tree or None."""
    from lxml import etree

    try:
        tree = etree.fromstring(z.read(name)).getroottree()
    except etree.XMLSyntaxError as e:
        findings.append(f"{name}: not well-formed XML: {e}")
        return None
    schema = _schema(xsd)
    if not schema.validate(tree):
        findings += [f"{name} line {e.line}: schema: {e.message}" for e in schema.error_log]
    return tree


def validate_ssp(path) -> list[str]:
    """Findings (one line each, empty when clean) for the .ssp at ``path``: archive, XSD schemas of the
    SSD and every SSV, fmpy's reader, the components' FMUs, connectors (existence, kind = causality,
    type), connections (known ends, output -> input, one source per input, no self-loop) and bound
    parameters (each once); every file reference inside the archive and the unpacked size within
    ftmanip.master.system.MAX_EXTRACT_BYTES; component names unique and usable as labels."""
    from fmpy import read_model_description
    from fmpy.ssp.ssd import Component, read_ssd

    from ftmanip.master.system import MAX_EXTRACT_BYTES, SystemError_, default_experiment, member_problem, name_problem, references, variables_of

    path = Path(path)
    if not zipfile.is_zipfile(path):
        return ["not a zip archive"]
    findings = []
    with zipfile.ZipFile(path) as z, tempfile.TemporaryDirectory() as tmp:
        names = set(z.namelist())
        if SSD not in names:
            return [f"{SSD} missing from the archive root"]
        tree = _xml(z, SSD, "SystemStructureDescription.xsd", findings)
        if tree is None:
            return findings
        bad_refs = False
        for kind, label, src in references(tree.getroot()):
            problem = member_problem(src, names)
            if problem:
                findings.append(f"{label} source {src!r} {problem}")
                bad_refs = bad_refs or kind != "Component"
        for n in sorted(names):
            if n.endswith(".ssv") and z.getinfo(n).file_size <= MAX_EXTRACT_BYTES:
                _xml(z, n, "SystemStructureParameterValues.xsd", findings)
        if bad_refs:  # fmpy's reader would open them
            return findings
        try:
            default_experiment(tree.getroot())
        except SystemError_ as e:
            findings.append(str(e))
        try:
            ssd = read_ssd(str(path), validate=False)  # the SSD schema is checked above
        except Exception as e:  # noqa: BLE001 - any reader failure is a finding
            return findings + [f"fmpy read_ssd failed: {type(e).__name__}: " + " | ".join(str(e).splitlines())]
        # connector types: fmpy does not keep them
        ctype = {(c.get("name"), k.get("name")): next((t.tag.split("}")[1] for t in k), None)
                 for c in tree.iterfind("ssd:System/ssd:Elements/ssd:Component", NS)
                 for k in c.iterfind("ssd:Connectors/ssd:Connector", NS)}
        comps = {}
        for c in ssd.system.elements:
            if not isinstance(c, Component):
                continue
            problem = name_problem(c.name)
            if problem:
                findings.append(f"component {c.name!r}: the name {problem}")
            if c.name in comps:
                findings.append(f"component {c.name!r} is declared twice: component names must be unique")
            comps.setdefault(c.name, c)
        unpacked = 0
        for name, c in comps.items():
            src = posixpath.normpath(c.source or "")
            where = f"component '{name}'"
            if member_problem(c.source, names):
                continue  # reported above
            unpacked += z.getinfo(src).file_size
            if unpacked > MAX_EXTRACT_BYTES:
                findings.append(f"{where}: {src} takes the FMUs past the limit of {MAX_EXTRACT_BYTES / 2**20:g} MiB "
                                "unpacked per SSP")
                continue
            try:
                fmu = z.extract(src, tmp)
                with zipfile.ZipFile(fmu) as fz:
                    unpacked += sum(i.file_size for i in fz.infolist())
                if unpacked > MAX_EXTRACT_BYTES:
                    findings.append(f"{where}: the contents of {src} take the FMUs past the limit of "
                                    f"{MAX_EXTRACT_BYTES / 2**20:g} MiB unpacked per SSP")
                    continue
                md = read_model_description(fmu, validate=False)
            except Exception as e:  # noqa: BLE001
                findings.append(f"{where}: cannot read the modelDescription of {src}: {e}")
                continue
            try:  # FMI 3.0: types as SSP names them (Float64 Real, ...), array elements as name[i]
                var = variables_of(md)
            except ValueError as e:
                findings.append(f"{where}: {src}: {e}")
                continue
            for k in c.connectors:
                v = var.get(k.name)
                t = ctype.get((name, k.name))
                if v is None:
                    findings.append(f"{where}: connector '{k.name}' is not a variable of {src}")
                elif k.kind != v.causality:
                    findings.append(f"{where}: connector '{k.name}' has kind {k.kind}, the FMU variable "
                                    f"has causality {v.causality}")
                elif t is not None and t != v.type:
                    findings.append(f"{where}: connector '{k.name}' has type {t}, the FMU variable is {v.type}")
            bound = {}
            for b in c.parameterBindings:
                for ps in b.parameterValues:
                    for p in ps.parameters:
                        pname = (b.prefix or "") + p.name
                        v = var.get(pname)
                        origin = b.source or "inline ParameterValues"
                        what = f"{where}: parameter '{pname}' in {origin}"
                        if pname in bound:
                            findings.append(f"{what} is bound twice (also in {bound[pname]})")
                        bound.setdefault(pname, origin)
                        if v is None:
                            findings.append(f"{what} is not a variable of {src}")
                        elif v.causality != "parameter":
                            findings.append(f"{what} is not a parameter of {src} (causality {v.causality})")
                        elif p.type != v.type:
                            findings.append(f"{what} has type {p.type}, the FMU variable is {v.type}")
        system_kinds = {k.name: k.kind for k in ssd.system.connectors}
        fed = {}
        for n in ssd.system.connections:
            label = f"connection {n.startElement}.{n.startConnector} -> {n.endElement}.{n.endConnector}"
            for elem, conn, role, want in ((n.startElement, n.startConnector, "source", "output"),
                                           (n.endElement, n.endConnector, "destination", "input")):
                if elem is None:  # a system connector: its direction is the other way round
                    kinds, want, what = system_kinds, {"output": "input", "input": "output"}[want], "the system"
                elif elem in comps:
                    kinds, what = {k.name: k.kind for k in comps[elem].connectors}, f"component '{elem}'"
                else:
                    findings.append(f"{label}: unknown component '{elem}'")
                    continue
                if conn not in kinds:
                    findings.append(f"{label}: {what} has no connector '{conn}'")
                elif kinds[conn] not in (want, "inout"):
                    findings.append(f"{label}: {role} {elem}.{conn} has kind {kinds[conn]}, must be {want}")
            if n.startElement is not None and n.startElement == n.endElement:
                findings.append(f"{label}: connects '{n.startElement}' to itself (a self-loop, which a fixed-step "
                                "master runs with a hidden one-step delay)")
            end = (n.endElement, n.endConnector)
            if end in fed:
                findings.append(f"{label}: {n.endElement}.{n.endConnector} is already fed by {fed[end]}")
            fed.setdefault(end, f"{n.startElement}.{n.startConnector}")
    return findings


if __name__ == "__main__":
    for p in write_sources():
        print(f"wrote {p}")
