"""Changes to a loaded system before it runs: parameter overrides, a component's FMU replaced by
another, a feedthrough declared by the user.  One mechanism for ``ftmanip run --set/--set-file/
--replace/--no-feedthrough`` and for the samples of a sweep (a sample is a set of overrides).

Every function works on a :class:`~ftmanip.master.system.System` from ``load_ssp`` and raises
``SystemError_`` with one line naming the component, the variable or the file; warnings are
returned as lines for the caller to print.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from fmpy import extract, read_model_description

from ftmanip.core.validation import number, quoted
from ftmanip.master.system import Component, SystemError_, feedthrough_of, variables_of


@dataclass(frozen=True)
class Override:
    """``component.name = value`` (value as text, converted to the variable's type), and where it
    came from (``--set``, an SSV file)."""

    component: str
    name: str
    value: str
    origin: str

    def __str__(self):
        return f"{self.component}.{self.name}={self.value}"


_SET = re.compile(r"^([^.=\s]+)\.([^=]+?)=(.*)$")


def parse_set(text: str, origin: str = "--set") -> Override:
    """``component.variable=value`` -> Override (``ValueError`` naming the expected form)."""
    m = _SET.match(text.strip())
    if not m or not m.group(3).strip():
        raise ValueError(f"--set {quoted(text)}: expected component.variable=value, e.g. plant.m1=1.2")
    return Override(m.group(1), m.group(2).strip(), m.group(3).strip(), origin)


def read_set_file(path) -> list[Override]:
    """The parameters of an SSV file as overrides; names are ``component.variable``."""
    from fmpy.ssp.ssd import read_ssv

    path = Path(path)
    if not path.is_file():
        raise SystemError_(f"--set-file {path}: no such file")
    try:
        pset = read_ssv(str(path))
    except Exception as exc:  # fmpy raises plain Exceptions for schema errors
        raise SystemError_(f"--set-file {path}: not a valid SSV ({' '.join(str(exc).split())[:200]})") from None
    out = []
    for p in pset.parameters:
        comp, _, name = p.name.partition(".")
        if not name:
            raise SystemError_(f"--set-file {path}: parameter {quoted(p.name)} must be named component.variable")
        out.append(Override(comp, name, str(p.value), f"SSV {path.name}"))
    return out


def _convert(text: str, var, where: str):
    try:
        if var.type == "Real":
            v = number(text)
            if not math.isfinite(v):
                raise ValueError(text)
            return v
        if var.type == "Integer":
            v = number(text)
            if not v.is_integer():
                raise ValueError(text)
            return int(v)
        if var.type == "Boolean":
            if text.lower() not in ("true", "false", "1", "0"):
                raise ValueError(text)
            return text.lower() in ("true", "1")
    except ValueError:
        raise SystemError_(f"{where} = {quoted(text)} is not a valid {var.type}") from None
    raise SystemError_(f"{where}: {var.type} variables cannot be set")


def apply_overrides(system, overrides) -> None:
    """Set each override as the variable's value before initialisation, after the SSP's own
    bindings (the later override wins); checks the FMU's declared range."""
    for o in overrides:
        where = f"{o.origin} {quoted(f'{o.component}.{o.name}', plain=True)}"
        comp = system.components.get(o.component)
        if comp is None:
            raise SystemError_(f"{where}: no component {quoted(o.component)} (the system has {', '.join(system.components)})")
        var = comp.variables.get(o.name)
        if var is None:
            raise SystemError_(f"{where}: {comp.source} has no variable {quoted(o.name)}")
        if var.causality not in ("parameter", "input"):
            raise SystemError_(f"{where}: {o.name} is an {var.causality}; only parameters and inputs can be set")
        value = _convert(o.value, var, where)
        if var.type in ("Real", "Integer") and ((var.min is not None and value < var.min)
                                                 or (var.max is not None and value > var.max)):
            lo = "-inf" if var.min is None else f"{var.min:g}"
            hi = "inf" if var.max is None else f"{var.max:g}"
            raise SystemError_(f"{where} = {quoted(value)} is out of the FMU's range [{lo}, {hi}]")
        comp.parameters[o.name] = (var.type, value)
        comp.origins[o.name] = o.origin


def replace_component(system, name: str, fmu, index: int) -> list[str]:
    """Run component ``name`` with the FMU at ``fmu`` (a file the user gave): its connections are
    kept by connector name, its parameters where the new FMU declares them.  Returns warning lines;
    raises SystemError_ listing every connection the new FMU cannot take."""
    comp = system.components.get(name)
    where = f"--replace {name}={fmu}"
    if comp is None:
        raise SystemError_(f"{where}: no component {quoted(name)} (the system has {', '.join(system.components)})")
    fmu = Path(fmu)
    if not fmu.is_file():
        raise SystemError_(f"{where}: no such file")
    try:
        md = read_model_description(str(fmu))
    except Exception as exc:
        raise SystemError_(f"{where}: not a readable FMU ({' '.join(str(exc).split())[:200]})") from None
    if md.coSimulation is None:
        raise SystemError_(f"{where}: the FMU does not support co-simulation")
    variables = variables_of(md)
    problems, warnings = [], []
    for c in system.connections:
        for end, var, kind in ((c.src, c.src_var, "output"), (c.dst, c.dst_var, "input")):
            if end != name:
                continue
            v = variables.get(var)
            if v is None:
                problems.append(f"connection {c}: {fmu.name} has no {kind} {quoted(var)}")
            elif v.causality != kind:
                problems.append(f"connection {c}: {var} is {v.causality} in {fmu.name}, must be {kind}")
            elif v.type != "Real":
                problems.append(f"connection {c}: {var} is {v.type} in {fmu.name}; only Real is supported")
    if problems:
        raise SystemError_(f"{where}: {len(problems)} connection(s) the new FMU cannot take: " + "; ".join(problems))
    fed = {c.dst_var for c in system.connections if c.dst == name}
    for v in variables.values():
        if v.causality == "input" and not v.is_array and v.name not in fed:
            warnings.append(f"{where}: input {v.name} is not connected; it keeps its start value {v.start}")
    kept = {k: p for k, p in comp.parameters.items()
            if k in variables and variables[k].causality == "parameter" and variables[k].type == p[0]}
    dropped = sorted(set(comp.parameters) - set(kept))
    if dropped:
        warnings.append(f"{where}: {len(dropped)} parameter(s) of the old component not bound (the new FMU does not "
                        f"declare them): {', '.join(dropped)}")
    unzip = Path(extract(str(fmu), unzipdir=str(system.workdir / f"replaced{index}")))
    system.components[name] = Component(
        name, str(fmu), fmu, unzip, md, variables, dict(kept), feedthrough_of(md),
        {k: comp.origins.get(k, "SSV") for k in kept})
    return warnings


def declare_no_feedthrough(system, name: str) -> str:
    """Declare that no output of ``name`` depends directly on its inputs (for an FMU that declares
    no dependencies, which FMI 2.0 reads as all of them); returns the warning line."""
    comp = system.components.get(name)
    if comp is None:
        raise SystemError_(f"--no-feedthrough {name}: no component {quoted(name)} (the system has "
                           f"{', '.join(system.components)})")
    comp.feedthrough = {o: set() for o in comp.feedthrough}
    return (f"--no-feedthrough {name}: its outputs are taken not to depend directly on its inputs; that is your "
            "declaration, not the FMU's (a wrong one delays the loop by one step unseen)")


def edit(system, replace=None, overrides=(), no_feedthrough=()) -> list[str]:
    """All the changes, in this order: replaced FMUs ({component: path}), overrides, declared
    feedthrough; returns the warning lines."""
    notes = []
    for i, (name, fmu) in enumerate((replace or {}).items()):
        notes += replace_component(system, name, fmu, i)
    apply_overrides(system, overrides)
    notes += [declare_no_feedthrough(system, name) for name in no_feedthrough]
    return notes


def describe(system) -> str:
    """The system as Markdown tables: components, connections, parameters with value and origin."""
    lines = ["| component | FMU | model | GUID |", "|---|---|---|---|"]
    for c in system.components.values():
        lines.append(f"| {c.name} | {c.source} | {c.model_description.modelName} | {c.model_description.guid} |")
    lines += ["", "| connection |", "|---|"] + [f"| {c} |" for c in system.connections]
    lines += ["", "| component | parameter | value | from |", "|---|---|---|---|"]
    for c in system.components.values():
        for v in c.variables.values():
            if v.causality != "parameter":
                continue
            if v.name in c.parameters:
                value, origin = c.parameters[v.name][1], c.origins.get(v.name, "SSV")
            else:
                value, origin = v.start, "FMU default"
            lines.append(f"| {c.name} | {v.name} | {value} | {origin} |")
    return "\n".join(lines)


def provenance(system) -> dict:
    """What ran, for the record kept beside a result: the SSP, each component's FMU (source and
    GUID), the connections and every parameter value that is not the FMU's default, with its origin."""
    return {
        "ssp": str(system.path),
        "components": {c.name: {"fmu": c.source, "model": c.model_description.modelName,
                                "guid": c.model_description.guid} for c in system.components.values()},
        "connections": [str(c) for c in system.connections],
        "parameters": {c.name: {k: {"value": v, "from": c.origins.get(k, "SSV")} for k, (_, v) in c.parameters.items()}
                       for c in system.components.values()},
    }
