"""Parameters declared once: a dataclass field with its unit, range, description and equation.

::

    @dataclass(frozen=True)
    class DisturbanceParams(Parameters):
        dist_amp: float = param(1.0, unit="N", min=0.0, description="amplitude", eq="Section V")
        x0: tuple = param((0.0, 0.0, 0.0), quantity="position", description="initial position")

From these fields come the range checks (:class:`Parameters`), the FMI variables of the FMUs
(``ftmanip.fmi.parameters.parameter_variables``) and the SSV bindings (:func:`flatten`), with one naming
rule: nested parameter sets inline, 3-vectors as ``name[1]`` .. ``name[3]``, choices as an
Integer index, booleans as Booleans, everything else Real.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Sequence

from ftmanip.core import names

# units of the three joints (joint 1 prismatic, joints 2-3 revolute), by quantity
POSITIVE = dict(min=0.0, min_open=True)  # the range of a parameter that must be > 0

JOINT_UNITS = {
    "position": ("m", "rad", "rad"),
    "velocity": ("m/s", "rad/s", "rad/s"),
    "acceleration": ("m/s2", "rad/s2", "rad/s2"),
    "force": ("N", "N.m", "N.m"),
    "force rate": ("N/s", "N.m/s", "N.m/s"),
    "stiffness": ("N/m", "N.m/rad", "N.m/rad"),
    "damping": ("N.s/m", "N.m.s/rad", "N.m.s/rad"),
    "1/s2": ("1/s2", "1/s2", "1/s2"),
    "1/s": ("1/s", "1/s", "1/s"),
    "none": (None, None, None),
}


def param(default, *, description: str, unit: str | None = None, quantity: str | None = None,
          min: float | None = None, max: float | None = None, min_open: bool = False,
          max_open: bool = False, eq: str | None = None, choices: Sequence[str] | None = None):
    """A dataclass field declaring one parameter (a 3-vector if ``default`` is a tuple).

    ``unit`` is the unit of a scalar or of every element; ``quantity`` (a key of JOINT_UNITS)
    gives a vector the units of the three joints.  ``min``/``max`` bound the value (``*_open``:
    strictly); ``eq`` names the paper's equation or section; ``choices`` makes a string parameter
    an index into them (an FMI Integer)."""
    if quantity is not None and quantity not in JOINT_UNITS:
        raise ValueError(f"quantity {quantity!r} is not one of {', '.join(JOINT_UNITS)}")
    meta = dict(description=description, unit=unit, quantity=quantity, min=min, max=max, min_open=min_open,
                max_open=max_open, eq=eq, choices=tuple(choices) if choices else None)
    return dataclasses.field(default=default, metadata={"ftmanip": meta})


def nested(cls, prefix: str = ""):
    """A field holding a nested parameter set (its FMI names are inlined); ``prefix`` goes in front
    of its descriptions, e.g. "internal model: " for a controller's copy of the plant's model."""
    return dataclasses.field(default_factory=cls, metadata={"ftmanip_nested": prefix})


def spec(f: dataclasses.Field) -> dict | None:
    """The declaration of a field made with :func:`param`, or None."""
    return f.metadata.get("ftmanip")


def rule(m: dict) -> str:
    """The allowed range of a declaration, as it reads in an error message."""
    lo, hi = m["min"], m["max"]
    if lo is not None and hi is not None:
        a, b = ("(" if m["min_open"] else "["), (")" if m["max_open"] else "]")
        lt_a, lt_b = ("<" if m["min_open"] else "<="), ("<" if m["max_open"] else "<=")
        return f"in {a}{lo:g}, {hi:g}{b}, i.e. {lo:g} {lt_a} value {lt_b} {hi:g}"
    if lo is not None:
        return f"{'>' if m['min_open'] else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if m['max_open'] else '<='} {hi:g}"
    return "finite"


def _fail(name, value, what):
    raise ValueError(f"{name} = {value!r} is out of range: must be {what}")


def check(name: str, value, m: dict):
    """``value`` checked against the declaration ``m``: a float, a bool, or a choice."""
    if m["choices"] is not None:
        if value not in m["choices"]:
            raise ValueError(f"{name} = {value!r} is not allowed: must be one of {', '.join(map(repr, m['choices']))}")
        return value
    if isinstance(value, bool):
        return value
    try:
        v = float(value)
    except (TypeError, ValueError):
        _fail(name, value, "a real number")
    lo, hi = m["min"], m["max"]
    ok = math.isfinite(v)
    if ok and lo is not None:
        ok = v > lo if m["min_open"] else v >= lo
    if ok and hi is not None:
        ok = v < hi if m["max_open"] else v <= hi
    if not ok:
        bounded = lo is not None or hi is not None
        _fail(name, value, rule(m) if math.isfinite(v) else "finite" + (f" and {rule(m)}" if bounded else ""))
    return v


class Parameters:
    """Base of frozen parameter dataclasses: every declared field is checked at construction
    (one line naming the parameter, its value and the allowed range); 3-vectors become tuples of
    floats, named ``name[j]`` in messages."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            m = spec(f)
            if m is None:
                continue
            value = getattr(self, f.name)
            if isinstance(f.default, tuple):
                vals = list(value) if isinstance(value, (tuple, list)) else [value] * 3
                if len(vals) != 3:
                    raise ValueError(f"{f.name} has {len(vals)} elements: must have 3")
                value = tuple(check(names.element(f.name, j), x, m) for j, x in enumerate(vals, 1))
            else:
                value = check(f.name, value, m)
            object.__setattr__(self, f.name, value)

    def replace(self, **changes):
        """A copy with ``changes`` (checked like the original)."""
        return dataclasses.replace(self, **changes)


@dataclasses.dataclass(frozen=True)
class Declaration:
    """One FMI-level parameter: its name, type (Real, Integer, Boolean), start value and metadata."""

    name: str
    type: str
    start: Any
    unit: str | None
    description: str
    min: float | None
    max: float | None


def _is_params(x) -> bool:
    return dataclasses.is_dataclass(x) and isinstance(x, type) and issubclass(x, Parameters)


def _nested_type(f, owner):
    t = f.type
    if isinstance(t, str):  # from __future__ import annotations: resolve in the declaring class's module
        import sys

        declaring = next((c for c in owner.__mro__ if f.name in vars(c).get("__annotations__", {})), owner)
        t = getattr(sys.modules[declaring.__module__], t, None)
    return t if _is_params(t) else None


def declarations(cls, defaults=None, prefix: str = "") -> list[Declaration]:
    """The FMI-level parameters of a :class:`Parameters` dataclass, in field order, with the start
    values of ``defaults`` (an instance; default ``cls()``)."""
    obj = cls() if defaults is None else defaults
    out = []
    for f in dataclasses.fields(cls):
        inner = _nested_type(f, cls)
        if inner is not None:
            out += declarations(inner, getattr(obj, f.name), prefix + f.metadata.get("ftmanip_nested", ""))
            continue
        m = spec(f)
        if m is None:
            continue
        value = getattr(obj, f.name)
        text = prefix + m["description"] + (f" ({m['eq']})" if m["eq"] else "")
        lo = m["min"]
        hi = m["max"]
        if m["choices"] is not None:
            text += "; " + ", ".join(f"{i}: {c}" for i, c in enumerate(m["choices"]))
            out.append(Declaration(f.name, "Integer", m["choices"].index(value), None, text, 0, len(m["choices"]) - 1))
        elif isinstance(value, bool):
            out.append(Declaration(f.name, "Boolean", value, None, text, None, None))
        elif isinstance(value, tuple):
            units = JOINT_UNITS[m["quantity"]] if m["quantity"] else (m["unit"],) * 3
            for j, x in enumerate(value, 1):
                out.append(Declaration(names.element(f.name, j), "Real", float(x), units[j - 1],
                                       f"{text}, joint {j}", lo, hi))
        else:
            out.append(Declaration(f.name, "Real", float(value), m["unit"], text, lo, hi))
    return out


def flatten(params) -> dict[str, Any]:
    """{FMI name: value} of a parameter set (what an SSV binds)."""
    return {d.name: d.start for d in declarations(type(params), params)}


def unflatten(cls, get: Callable[[str], Any]):
    """An instance of ``cls`` from FMI-level values, ``get(name)`` (the inverse of :func:`flatten`);
    raises ValueError naming a bad value."""
    kw = {}
    for f in dataclasses.fields(cls):
        nested = _nested_type(f, cls)
        if nested is not None:
            kw[f.name] = unflatten(nested, get)
            continue
        m = spec(f)
        if m is None:
            continue
        if m["choices"] is not None:
            i = get(f.name)
            if i not in range(len(m["choices"])):
                raise ValueError(f"{f.name} = {i!r} is out of range: must be one of "
                                 + ", ".join(f"{k} ({c})" for k, c in enumerate(m["choices"])))
            kw[f.name] = m["choices"][i]
        elif isinstance(f.default, tuple):
            kw[f.name] = tuple(get(e) for e in names.elements(f.name))
        else:
            kw[f.name] = get(f.name)
    return cls(**kw)
