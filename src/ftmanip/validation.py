"""Parameter checks shared by the library, the FMUs and the CLI.

Every check raises ``ValueError`` with one line naming the parameter, its value and the
allowed range, e.g. ``m2 = -1 is out of range: must be > 0``.
"""

from __future__ import annotations

import math
from typing import Iterable, Sequence


def _fail(name: str, value, rule: str):
    raise ValueError(f"{name} = {value!r} is out of range: must be {rule}")


def finite(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        _fail(name, value, "a real number")
    if not math.isfinite(v):
        _fail(name, value, "finite")
    return v


def positive(name: str, value) -> float:
    v = finite(name, value)
    if not v > 0.0:
        _fail(name, value, "> 0")
    return v


def nonnegative(name: str, value) -> float:
    v = finite(name, value)
    if not v >= 0.0:
        _fail(name, value, ">= 0")
    return v


def open_unit(name: str, value) -> float:
    v = finite(name, value)
    if not 0.0 < v < 1.0:
        _fail(name, value, "in (0, 1), i.e. 0 < value < 1")
    return v


def vector3(name: str, values: Sequence, check=finite) -> tuple:
    """A 3-vector checked element-wise; elements are named ``name[1]`` .. ``name[3]``."""
    vals = list(values) if isinstance(values, Iterable) else [values] * 3
    if len(vals) != 3:
        raise ValueError(f"{name} has {len(vals)} elements: must have 3")
    return tuple(check(f"{name}[{j + 1}]", v) for j, v in enumerate(vals))


def choice(name: str, value, allowed: Sequence[str]) -> str:
    if value not in allowed:
        raise ValueError(f"{name} = {value!r} is not allowed: must be one of {', '.join(map(repr, allowed))}")
    return value
