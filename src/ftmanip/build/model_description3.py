"""The FMI 3.0 modelDescription.xml of an FtSlave, from its class: the same table and kind as the
FMI 2.0 one, and the FMI 2.0 edition's guid as the instantiation token.

Joint vectors (rows ``x[1] .. x[3]``, :func:`ftmanip.fmi.fmi3.arrays`) become Float64 arrays of
dimension 3; each variable has the value reference of its first row (``ftmanip.fmi.fmi3``).  FMI
3.0 gives a variable one unit: an array whose joints share a unit carries it; a vector of a P-R-R
arm's mixed quantities (m for joint 1, rad for joints 2 and 3) has no unit attribute and names
its elements' units in its description.  min and max are written where all elements share them
(the slave checks each element's range, with the same messages, in both editions).  Dependencies
are those of the FMI 2.0 edition at the level of variables.
"""
from __future__ import annotations

from typing import Dict, List, Optional
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

from ftmanip.fmi.fmi3 import FMI3_TYPES, arrays
from ftmanip.fmi.units import UNITS

__all__ = ["model_description3", "array_unit"]


def array_unit(a) -> Optional[str]:
    """The unit of an FMI 3.0 variable: its rows' common unit, or None."""
    units = {r.unit for r in a.rows}
    return units.pop() if len(units) == 1 else None


def _common(values):
    s = set(values)
    return s.pop() if len(s) == 1 else None


def _start(r) -> str:
    s = r.start
    if r.type == "Real":
        return repr(float(s))
    if r.type == "Boolean":
        return "true" if s else "false"
    return str(s)


def model_description3(cls, spec, token: str, generated: str, kind=None) -> bytes:
    """The FMI 3.0 modelDescription.xml (bytes) of the slave class ``cls`` (its model identifier,
    description, author, version, copyright, license, log categories and default experiment),
    whose table view is ``spec`` and whose component kind, if it has one, is ``kind`` (its signals
    are the arrays: :func:`ftmanip.fmi.fmi3.arrays`); ``token`` is the FMI 2.0 edition's guid and
    ``generated`` its generationDateAndTime, so that both editions name one build."""
    from pythonfmu import __version__ as pythonfmu_version

    model_identifier = cls.__name__
    attrs = {"fmiVersion": "3.0", "modelName": model_identifier}
    for k in ("description", "author", "version", "copyright", "license"):
        value = getattr(cls, k, None)
        if value is not None:
            attrs[k] = value
    attrs.update(generationTool=f"PythonFMU {pythonfmu_version}", generationDateAndTime=generated,
                 instantiationToken=token)
    root = Element("fmiModelDescription", attrs)
    SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
        "canHandleVariableCommunicationStepSize": "true", "hasEventMode": "false"})
    groups = arrays(spec, kind)
    units = sorted({u for a in groups for u in [array_unit(a)] if u} | {"s"})
    ud = SubElement(root, "UnitDefinitions")
    for u in units:
        ue = SubElement(ud, "Unit", name=u)
        exps = UNITS.get(u)
        if exps is not None:
            SubElement(ue, "BaseUnit", {k: str(e) for k, e in exps.items()})
    if cls.log_categories:
        lc = SubElement(root, "LogCategories")
        for name, description in cls.log_categories.items():
            SubElement(lc, "Category", {"name": name, **({"description": description} if description else {})})
    de = getattr(cls, "default_experiment", None)
    if de is not None:
        SubElement(root, "DefaultExperiment", {k: str(v) for k, v in (
            ("startTime", de.start_time), ("stopTime", de.stop_time), ("stepSize", de.step_size),
            ("tolerance", de.tolerance)) if v is not None})
    mv = SubElement(root, "ModelVariables")
    time_vr = len(spec.rows)
    SubElement(mv, "Float64", {"name": "time", "valueReference": str(time_vr), "causality": "independent",
                               "variability": "continuous", "unit": "s",
                               "description": "simulation time"})
    vr_of: Dict[str, int] = {}
    for a in groups:
        for r in a.rows:
            vr_of[r.name] = a.vr
    for a in groups:
        r0 = a.rows[0]
        at = {"name": a.name, "valueReference": str(a.vr)}
        desc = r0.description
        if a.is_array:
            desc = _array_description([r.description for r in a.rows])
        unit = array_unit(a) if r0.type == "Real" else None
        if r0.type == "Real" and a.is_array and unit is None and any(r.unit for r in a.rows):
            desc = f"{desc} [units: {', '.join(r.unit or '1' for r in a.rows)}]" if desc else \
                f"units: {', '.join(r.unit or '1' for r in a.rows)}"
        if desc:
            at["description"] = desc
        at["causality"] = r0.causality
        at["variability"] = r0.variability
        if r0.initial is not None:
            at["initial"] = r0.initial
        if r0.type == "Real":
            if unit:
                at["unit"] = unit
            lo, hi = _common(r.min for r in a.rows), _common(r.max for r in a.rows)
            if lo is not None:
                at["min"] = repr(float(lo))
            if hi is not None:
                at["max"] = repr(float(hi))
        elif r0.type == "Integer":
            lo, hi = _common(r.min for r in a.rows), _common(r.max for r in a.rows)
            if lo is not None:
                at["min"] = str(int(lo))
            if hi is not None:
                at["max"] = str(int(hi))
        starts = [r.start for r in a.rows]
        if r0.type != "String" and all(s is not None for s in starts):
            at["start"] = " ".join(_start(r) for r in a.rows)
        el = SubElement(mv, FMI3_TYPES[r0.type], at)
        if r0.type == "String" and r0.start is not None:
            SubElement(el, "Start", value=str(r0.start))
        if a.is_array:
            SubElement(el, "Dimension", start=str(a.size))
    ms = SubElement(root, "ModelStructure")
    for a in groups:
        r0 = a.rows[0]
        if r0.causality != "output":
            continue
        deps = sorted({vr_of[n] for r in a.rows for n in spec.feedthrough.get(r.name, [])})
        SubElement(ms, "Output", {"valueReference": str(a.vr), "dependencies": " ".join(map(str, deps))})
    for a in groups:
        r0 = a.rows[0]
        if (r0.causality == "output" and r0.initial in ("approx", "calculated")) or r0.causality == "calculatedParameter":
            at = {"valueReference": str(a.vr)}
            named: List[Optional[list]] = [spec.initial_deps.get(r.name) for r in a.rows]
            if all(d is not None for d in named):
                at["dependencies"] = " ".join(map(str, sorted({vr_of[n] for d in named for n in d})))
            SubElement(ms, "InitialUnknown", at)
    return parseString(tostring(root, "UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _array_description(descs) -> Optional[str]:
    """One description for the elements' ``... joint 1 ...``, ``... joint 2 ...``: the first with
    its joint number made generic."""
    if not descs or descs[0] is None:
        return None
    if len(set(descs)) == 1:
        return descs[0]
    d = descs[0]
    for word in ("joint 1", "joint {i}"):
        if word in d:
            return d.replace(word, "each joint")
    return d.replace("1", "i", 1) if "1" in d else d
