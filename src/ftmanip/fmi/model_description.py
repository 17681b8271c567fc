"""The modelDescription.xml of an FtSlave, written from its table (``FtSlave.to_xml``)."""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from ftmanip.fmi.units import UNITS

__all__ = ["from_table"]


def from_table(root: Element, spec) -> Element:
    """Complete pythonfmu's modelDescription ``root`` from the table view ``spec``.

    Replaces pythonfmu's ModelVariables and ModelStructure: units with their base units, min/max,
    causality/variability/initial from the table, ModelStructure with Outputs / InitialUnknowns
    and their dependencies. The rest (CoSimulation, LogCategories, DefaultExperiment, ...) stays.
    Returns ``root``, changed in place.
    """
    for tag in ("ModelVariables", "ModelStructure"):
        for el in root.findall(tag):
            root.remove(el)
    # UnitDefinitions must come before LogCategories / DefaultExperiment
    used = sorted({r.unit for r in spec.rows if r.unit})
    pos = 1  # after CoSimulation
    if used:
        uds = Element("UnitDefinitions")
        for u in used:
            ue = SubElement(uds, "Unit", name=u)
            exps = UNITS.get(u)
            if exps is not None:
                SubElement(ue, "BaseUnit", {k: str(e) for k, e in exps.items()})
        root.insert(pos, uds)
    mv = SubElement(root, "ModelVariables")
    for i, r in enumerate(spec.rows):
        a = {"name": r.name, "valueReference": str(i)}
        if r.description:
            a["description"] = r.description
        a["causality"] = r.causality
        a["variability"] = r.variability
        if r.initial is not None:
            a["initial"] = r.initial
        sv = SubElement(mv, "ScalarVariable", a)
        ta = {}
        if r.type == "Real":
            if r.unit:
                ta["unit"] = r.unit
            if r.min is not None:
                ta["min"] = repr(float(r.min))
            if r.max is not None:
                ta["max"] = repr(float(r.max))
        elif r.type == "Integer":
            if r.min is not None:
                ta["min"] = str(int(r.min))
            if r.max is not None:
                ta["max"] = str(int(r.max))
        if r.start is not None:
            s = r.start
            ta["start"] = (repr(float(s)) if r.type == "Real" else ("true" if s else "false")
                           if r.type == "Boolean" else str(s))
        SubElement(sv, r.type, ta)
    ms = SubElement(root, "ModelStructure")
    outs = [i for i, r in enumerate(spec.rows) if r.causality == "output"]
    if outs:
        oe = SubElement(ms, "Outputs")
        for i in outs:
            deps = sorted(spec.index[n] + 1 for n in spec.feedthrough.get(spec.rows[i].name, []))
            SubElement(oe, "Unknown", {"index": str(i + 1), "dependencies": " ".join(map(str, deps))})
    inits = [i for i, r in enumerate(spec.rows)
             if (r.causality == "output" and r.initial in ("approx", "calculated"))
             or r.causality == "calculatedParameter"]
    if inits:
        ie = SubElement(ms, "InitialUnknowns")
        for i in inits:
            a = {"index": str(i + 1)}
            d = spec.initial_deps.get(spec.rows[i].name)
            if d is not None:
                a["dependencies"] = " ".join(str(j) for j in sorted(spec.index[n] + 1 for n in d))
            SubElement(ie, "Unknown", a)
    return root
