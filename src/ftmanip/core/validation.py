"""Parameter checks shared by the library, the FMUs and the CLI.

Every check raises ``ValueError`` with one line naming the parameter, its value and the
allowed range, e.g. ``m2 = -1 is out of range: must be > 0``.
"""

from __future__ import annotations

import math
import re
from typing import Iterable, Sequence

from ftmanip.core import names

QUOTE_LIMIT = 200  # characters of a value from outside that an error line repeats
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:inf|infinity|nan)", re.I | re.A)


def quoted(value, limit: int = QUOTE_LIMIT, plain: bool = False) -> str:
    """``repr(value)`` (``plain``: a string as it is), cut to its first ``limit`` characters and
    its length: the one way an error line names a value from outside, without echoing all of it."""
    text = value if isinstance(value, str) else repr(value)
    if len(text) <= limit:
        return text if plain and isinstance(value, str) else repr(value)
    return f"{text[:limit]!r}... ({len(text)} characters)"


def number(text: str) -> float:
    """A decimal number written as in TOML, C or the FMI XML (``1.5``, ``-2e-3``, ``inf``); Python's
    extras (``1_000``, surrounding blanks, ``0x10`` via int) are refused.  ValueError quoting a
    prefix of ``text``."""
    if not isinstance(text, str) or not _NUMBER.fullmatch(text):
        raise ValueError(f"{quoted(text)} is not a number")
    return float(text)


def _fail(name: str, value, rule: str):
    raise ValueError(f"{name} = {quoted(value)} is out of range: must be {rule}")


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
    return tuple(check(names.element(name, j + 1), v) for j, v in enumerate(vals))


def choice(name: str, value, allowed: Sequence[str]) -> str:
    if value not in allowed:
        raise ValueError(f"{name} = {quoted(value)} is not allowed: must be one of {', '.join(map(repr, allowed))}")
    return value


# --- run sizes ---------------------------------------------------------------------------------

MAX_STEPS = 10**9               # communication steps per run: about 7 h at 25 us per step
MAX_RECORD_BYTES = 4 * 2**30    # memory for the recorded rows (float64), 4 GiB
DEFAULT_OUTPUT_INTERVAL = 1e-3  # s; raised to the next multiple of the step when the step is longer


def steps_between(interval: float, step: float, what: str = "output_interval") -> int:
    """``interval / step`` as a whole number of steps, at most :data:`MAX_STEPS`, or a ValueError
    naming ``what``."""
    interval, step = finite(what, interval), positive("step", step)
    ratio = interval / step
    if not math.isfinite(ratio) or ratio > MAX_STEPS + 0.5:
        raise ValueError(f"{what} = {interval:g} is {ratio:.3g} steps of {step:g} s: the limit is {MAX_STEPS:.0e} "
                         "steps per run")
    n = round(ratio)
    if n < 1 or abs(n * step - interval) > 1e-9 * max(interval, 1.0):
        raise ValueError(f"{what} = {interval:g} is out of range: must be a positive multiple of the step {step:g}")
    return n


def sampling(duration: float, step: float, output_interval: float | None = None,
             what: str = "stop_time") -> tuple[int, int]:
    """(number of steps over ``duration``, steps between recorded rows).

    ``output_interval`` None means :data:`DEFAULT_OUTPUT_INTERVAL`, or the next multiple of the step
    above it; an explicit interval must be a multiple of the step, not shorter than it."""
    n = steps_between(duration, step, what)
    if output_interval is None:
        every = max(1, math.ceil(DEFAULT_OUTPUT_INTERVAL / step * (1 - 1e-9)))
    else:
        output_interval = positive("output_interval", output_interval)
        if output_interval < step * (1 - 1e-9):
            raise ValueError(f"output_interval = {output_interval:g} is out of range: must be >= the step {step:g} "
                             "(a row per step at most)")
        every = steps_between(output_interval, step)
    return n, every


def check_recording(rows: int, columns: int):
    """Refuse a recording that would need more than :data:`MAX_RECORD_BYTES`."""
    need = rows * (columns + 1) * 8
    if need > MAX_RECORD_BYTES:
        raise ValueError(f"recording {rows:,} rows of {columns + 1} values needs {need / 2**30:.3g} GiB: the limit is "
                         f"{MAX_RECORD_BYTES / 2**30:g} GiB (use a longer --output-interval or a shorter --stop-time)")
