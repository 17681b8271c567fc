"""Rows of a slave's interface table (``FtSlave.VARIABLES``) and the helpers that write them."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence

from ftmanip.core import names
from ftmanip.fmi.units import JOINT_UNITS

__all__ = ["Var", "vec", "joints", "pairwise", "span", "check_range", "TYPES", "CAUSALITIES"]

TYPES = ("Real", "Integer", "Boolean", "String")
CAUSALITIES = ("parameter", "calculatedParameter", "input", "output", "local")


@dataclass(frozen=True)
class Var:
    """One row of the interface table (one FMI ScalarVariable; value reference = row index).

    Attributes
    ----------
    causality : str
        parameter | calculatedParameter | input | output | local.
    variability : str, optional
        Default fixed for parameters (the only variability a parameter may have), continuous for
        Real inputs/outputs/locals, discrete for Integer/Boolean/String inputs/outputs/locals.
    initial : str, optional
        Default exact for parameters; for outputs/locals exact if a start is given, else
        calculated; never set for inputs (FMI 2.0 forbids it).
    type : str, optional
        Real | Integer | Boolean | String (default inferred from start, Real if none).
    """
    name: str
    causality: str = "local"
    variability: Optional[str] = None
    initial: Optional[str] = None
    start: Any = None
    unit: Optional[str] = None
    description: Optional[str] = None
    min: Optional[float] = None
    max: Optional[float] = None
    type: Optional[str] = None

    def resolved(self) -> "Var":
        """The row with every default filled in; ValueError if it is inconsistent."""
        c = self.causality
        if c not in CAUSALITIES:
            raise ValueError(f"{self.name}: bad causality {c!r}")
        t = self.type
        if t is None:
            s = self.start
            t = ("Boolean" if isinstance(s, bool) else "Integer" if isinstance(s, int)
                 else "String" if isinstance(s, str) else "Real")
        if t not in TYPES:
            raise ValueError(f"{self.name}: bad type {t!r}")
        v = self.variability
        if v is None:
            if c in ("parameter", "calculatedParameter"):
                v = "fixed"
            else:
                v = "continuous" if t == "Real" else "discrete"
        if v == "continuous" and t != "Real":
            raise ValueError(f"{self.name}: {t} variables cannot be continuous")
        if v == "tunable":  # the base has no way to hand a change during stepping to the model
            raise ValueError(f"{self.name}: variability 'tunable' is not supported")
        i = self.initial
        if i is None:
            if c == "parameter":
                i = "exact"
            elif c == "calculatedParameter":
                i = "calculated"
            elif c in ("output", "local"):
                i = "exact" if self.start is not None else "calculated"
        if c == "input":
            i = None
        start = self.start
        if start is None and (c in ("parameter", "input") or i in ("exact", "approx")):
            raise ValueError(f"{self.name}: a {c} with initial={i} needs a start value")
        if start is not None and t == "Real":
            start = float(start)
        return Var(self.name, c, v, i, start, self.unit, self.description, self.min, self.max, t)


def vec(name: str, n: int, causality: str = "local", *, start: Any = None, description: Optional[str] = None,
        **kw) -> List[Var]:
    """Rows ``name[1] .. name[n]``.

    ``start`` may be a scalar or a sequence of n values; ``description`` may contain ``{i}``
    (1-based index).
    """
    starts = list(start) if isinstance(start, (list, tuple)) else [start] * n
    if len(starts) != n:
        raise ValueError(f"{name}: {n} start values expected")
    return [Var(names.element(name, i), causality, start=starts[i - 1],
                description=description.format(i=i) if description else None, **kw)
            for i in range(1, n + 1)]


def joints(name: str, causality: str, quantity: str, *, start: Any = None,
           description: Optional[str] = None, **kw) -> List[Var]:
    """``name[1..3]`` with the unit of ``quantity`` for each joint (JOINT_UNITS)."""
    starts = list(start) if isinstance(start, (list, tuple)) else [start] * 3
    return [Var(names.element(name, i), causality, start=starts[i - 1], unit=JOINT_UNITS[quantity][i - 1],
                description=description.format(i=i) if description else None, **kw)
            for i in (1, 2, 3)]


def span(vrs: Sequence[int]) -> slice:
    """The slice of ``FtSlave.values`` holding these value references.

    They must be consecutive (rows declared together), so that a block of inputs or outputs
    moves in one slice operation.
    """
    vrs = list(vrs)
    if vrs != list(range(vrs[0], vrs[0] + len(vrs))):
        raise ValueError(f"value references {vrs} are not consecutive")
    return slice(vrs[0], vrs[0] + len(vrs))


def pairwise(outputs: str, inputs: str, n: int) -> Dict[str, List[str]]:
    """FEEDTHROUGH helper: ``outputs[j]`` depends directly on ``inputs[j]`` for j = 1..n."""
    return {names.element(outputs, j): [names.element(inputs, j)] for j in range(1, n + 1)}


def check_range(name: str, value: float, lo: float = -math.inf, hi: float = math.inf,
                lo_open: bool = False, hi_open: bool = False) -> float:
    """Return ``value``, or raise ValueError naming the parameter, its value and the allowed range."""
    ok = math.isfinite(value) if isinstance(value, float) else True
    ok = ok and (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
    if not ok:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise ValueError(f"parameter {name} = {value!r} is outside the allowed range {rng}")
    return value
