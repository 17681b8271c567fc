"""What a sweep is, checked before its first sample runs: the spec (the TOML of docs/notes/sweep-spec.md)
and the systems it names (a table it would resume: ftmanip.analysis.sweep.storage).

Every check raises :class:`SpecError` (a ValueError) with one line naming the key, the value (a
bounded prefix, ftmanip.core.validation.quoted) and what is allowed; ``ftmanip sweep`` prints it and
exits 2 before anything is written.

Systems: a shipped system's name (``"Manipulator_encoder"``: no slash, no ``.ssp``) is that
system's built SSP (:func:`system_path`, the one place that knows where it is); anything else is
a path, relative to the spec's folder.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from ftmanip.core.validation import quoted, steps_between

KINDS = ("grid", "uniform", "normal")
# the designs of a global sensitivity analysis (ftmanip.analysis.sensitivity; drawn by ftmanip.analysis.sweep.sampling)
METHODS = ("sobol", "morris")
DEFAULT_SYSTEM = "Manipulator_corrected"
MAX_SAMPLES = 100_000          # rows of one sweep (samples x systems): days of computing already
TOP_KEYS = ("ssp", "systems", "samples", "seed", "stop_time", "window", "tolerance", "factor", "method")
FACTOR_KEYS = ("name", "variable", "variables", "relative", "weights", "powers", *KINDS)


class SpecError(ValueError):
    """A sweep spec, or a table to resume, that cannot run; the message is one line."""


class ResumeError(ValueError):
    """A table that this sweep cannot resume (another spec or other inputs, malformed rows)."""


@dataclass(frozen=True)
class Factor:
    label: str
    variables: tuple
    kind: str
    values: tuple
    relative: bool = False
    weights: tuple | None = None
    powers: tuple | None = None


@dataclass(frozen=True)
class Spec:
    ssp: Path
    factors: tuple
    samples: int = 1
    seed: int = 0
    stop_time: float | None = None
    window: tuple | None = None
    tolerance: float = 1e-2
    text: str = field(default="", repr=False)
    systems: tuple = ()   # the SSPs every sample runs on; () means (ssp,)
    names: tuple = ()     # the systems as the spec names them
    source: Path | None = None  # the spec file
    method: str = "random"  # or a sensitivity design of METHODS

    def __post_init__(self):
        if not self.systems:
            object.__setattr__(self, "systems", (self.ssp,))
        if not self.names:
            object.__setattr__(self, "names", tuple(str(p) for p in self.systems))

    @property
    def digest(self) -> str:
        """What identifies the sweep: everything but the number of draws and the list of systems
        (a rerun with more draws, or another system, extends the same sweep: rows are keyed by
        system and sample).  The systems' contents are checked apart (:func:`check_table`).  A
        sensitivity design (``method``) includes its size: its rows depend on it."""
        factors = [{k: v for k, v in vars(f).items() if not (k in ("weights", "powers") and v is None)}
                   for f in self.factors]
        what = [system_name(self.ssp) if len(self.systems) == 1 else "systems", factors, self.seed,
                self.stop_time, self.window, self.tolerance] + ([self.method, self.samples] if self.method != "random"
                                                                  else [])
        return hashlib.sha256(json.dumps(what, default=str).encode()).hexdigest()[:16]

    def count(self) -> int:
        """Samples per system."""
        if self.method != "random":  # Saltelli's N (D + 2) without second-order terms, Morris's r (D + 1)
            return self.samples * (len(varied(self)) + (2 if self.method == "sobol" else 1))
        grid = math.prod(len(f.values) for f in self.factors if f.kind == "grid")
        return grid * (self.samples if any(f.kind != "grid" for f in self.factors) else 1)


def system_name(ssp) -> str:
    """The column value naming a system: the SSP's file stem (``Manipulator_corrected``)."""
    return Path(ssp).stem


def system_path(name: str, folder) -> Path:
    """The SSP that ``name`` in a spec stands for: a shipped system's name (no slash, no
    ``.ssp``) is its built archive (ftmanip.core.layout.ssp_path); anything else is a path, relative to
    ``folder`` (the spec's)."""
    if "/" not in name and "\\" not in name and not name.endswith(".ssp"):
        from ftmanip.systems.catalogue import SYSTEMS

        if name not in SYSTEMS:
            raise SpecError(f"system {quoted(name)} is not a shipped system ({', '.join(SYSTEMS)}); "
                            "a path needs a slash or the .ssp suffix")
        from ftmanip.core.layout import ssp_path

        return ssp_path(name)
    p = Path(name)
    return p if p.is_absolute() else Path(folder) / p


def varied(spec: Spec) -> list:
    """The factors a sensitivity method varies (the uniform ones), in spec order."""
    return [f for f in spec.factors if f.kind == "uniform"]


def check_method(spec: Spec, where: str) -> None:
    """SpecError (one line, naming the factor) if ``spec`` cannot be analysed by its method: uniform
    factors only (a single-level grid is a setting), at least one, and a power of 2 of base samples
    for Saltelli's design."""
    for f in spec.factors:
        if f.kind == "normal" or (f.kind == "grid" and len(f.values) > 1):
            raise SpecError(f"{where}: factor {f.label!r}: method = {spec.method!r} takes uniform factors "
                            "(and single-level grid settings) only")
    if not varied(spec):
        raise SpecError(f"{where}: method = {spec.method!r} needs at least one uniform factor")
    if spec.method == "sobol" and spec.samples & (spec.samples - 1):
        raise SpecError(f"{where}: samples = {spec.samples} is not allowed with method = 'sobol': must be a power "
                        "of 2 (the base samples of Saltelli's design)")


def _toml(text: str) -> dict:
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    return tomllib.loads(text)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _num(where: str, v, rule: str = "finite", low: float | None = None) -> float:
    """A TOML number, finite, and > ``low`` if given."""
    if not _is_number(v) or not math.isfinite(v) or (low is not None and not v > low):
        raise SpecError(f"{where} = {quoted(v)} is out of range: must be a {rule} number")
    return float(v)


def _int(where: str, v, low: int, high: int) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or not low <= v <= high:
        raise SpecError(f"{where} = {quoted(v)} is out of range: must be a whole number in [{low}, {high:,}]")
    return v


def _numbers(where: str, v) -> tuple:
    if not isinstance(v, list) or not v:
        raise SpecError(f"{where} = {quoted(v)}: must be a non-empty list of numbers")
    return tuple(_num(f"{where}[{i}]", x) for i, x in enumerate(v))


def _factor(fw: str, f) -> Factor:
    if not isinstance(f, dict):
        raise SpecError(f"{fw} = {quoted(f)}: must be a table ([[factor]] with variable = ... and grid/uniform/normal)")
    extra = set(f) - set(FACTOR_KEYS)
    if extra:
        raise SpecError(f"{fw}: unknown key(s) {quoted(', '.join(sorted(extra)), plain=True)}; "
                        f"known: {', '.join(FACTOR_KEYS)}")
    variables = f.get("variables") if "variables" in f else ([f["variable"]] if "variable" in f else None)
    if (not isinstance(variables, list) or not variables
            or not all(isinstance(v, str) and (("." in v and v.index(".") > 0) or v == "step") for v in variables)):
        raise SpecError(f"{fw}: give variable = \"component.variable\" (or variables = [...], or \"step\")")
    if len(set(variables)) != len(variables):
        raise SpecError(f"{fw}: a variable is listed twice")
    kinds = [k for k in KINDS if k in f]
    if len(kinds) != 1:
        raise SpecError(f"{fw}: give exactly one of {', '.join(KINDS)}")
    kind = kinds[0]
    values = _numbers(f"{fw}: {kind}", f[kind])
    if kind in ("uniform", "normal") and len(values) != 2:
        raise SpecError(f"{fw}: {kind} takes two numbers, got {len(values)}")
    if kind == "uniform" and not values[0] < values[1]:
        raise SpecError(f"{fw}: uniform = [low, high] needs low < high")
    if kind == "normal" and not values[1] > 0:
        raise SpecError(f"{fw}: normal = [mean, sd] needs sd > 0")
    if "step" in variables:
        if kind == "normal" or not all(v > 0 for v in values):
            raise SpecError(f"{fw}: the communication step takes grid or uniform values > 0")
    weights = f.get("weights")
    if weights is not None:
        if not isinstance(weights, list) or len(weights) != len(variables):
            raise SpecError(f"{fw}: weights needs one finite number per variable")
        weights = tuple(_num(f"{fw}: weights[{i}]", w) for i, w in enumerate(weights))
    powers = f.get("powers")
    if powers is not None:
        if not isinstance(powers, list) or len(powers) != len(variables):
            raise SpecError(f"{fw}: powers needs one finite number per variable")
        powers = tuple(_num(f"{fw}: powers[{i}]", w) for i, w in enumerate(powers))
    relative = f.get("relative", False)
    if not isinstance(relative, bool):
        raise SpecError(f"{fw}: relative = {quoted(relative)}: must be true or false")
    name = f.get("name", variables[0])
    if not isinstance(name, str) or not name.strip():
        raise SpecError(f"{fw}: name = {quoted(name)}: must be a non-empty string")
    return Factor(name, tuple(variables), kind, values, relative, weights, powers)


def load_spec(path, samples: int | None = None, stop_time: float | None = None) -> Spec:
    """Read and check a spec (everything that needs no SSP); ``samples``/``stop_time`` override
    it.  :class:`SpecError` with one line naming the key."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"{path}: no such file")
    if path.stat().st_size > 1 << 20:
        raise SpecError(f"{path}: {path.stat().st_size:,} bytes: a spec is at most 1 MiB")
    try:
        text = path.read_text()
        d = _toml(text)
    except Exception as exc:  # tomllib.TOMLDecodeError, UnicodeDecodeError
        raise SpecError(f"{path}: not valid TOML ({quoted(' '.join(str(exc).split()), 200, plain=True)})") from None
    where = f"{path}"
    unknown = set(d) - set(TOP_KEYS)
    if unknown:
        raise SpecError(f"{where}: unknown key(s) {quoted(', '.join(sorted(unknown)), plain=True)}; "
                        f"known: {', '.join(sorted(TOP_KEYS))}")
    if "ssp" in d and "systems" in d:
        raise SpecError(f"{where}: give ssp or systems, not both")
    names = d["systems"] if "systems" in d else [d.get("ssp", DEFAULT_SYSTEM)]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise SpecError(f"{where}: systems = [\"Manipulator_corrected\", \"my/A.ssp\", ...] needs a non-empty list "
                        "of system names or SSP paths")
    systems = tuple(system_path(n, path.parent) for n in names)
    if len({system_name(n) for n in systems}) != len(systems):
        raise SpecError(f"{where}: two systems have the same file name")
    raw = d.get("factor", [])
    if not isinstance(raw, list):
        raise SpecError(f"{where}: factor = {quoted(raw)}: give each factor as a [[factor]] table")
    factors = tuple(_factor(f"{where}: factor {i}", f) for i, f in enumerate(raw, 1))
    if len({f.label for f in factors}) != len(factors):
        raise SpecError(f"{where}: two factors have the same name")
    n = _int(f"{where}: samples", samples if samples is not None else d.get("samples", 1), 1, MAX_SAMPLES)
    seed = _int(f"{where}: seed", d.get("seed", 0), 0, 2**63 - 1)
    st = stop_time if stop_time is not None else d.get("stop_time")
    st = None if st is None else _num(f"{where}: stop_time", st, "finite positive", 0.0)
    window = d.get("window")
    if window is not None:
        if not isinstance(window, list) or len(window) != 2:
            raise SpecError(f"{where}: window = {quoted(window)}: must be [start, end] in s")
        lo, hi = (_num(f"{where}: window[{i}]", w) for i, w in enumerate(window))
        if not 0 <= lo < hi or (st is not None and hi > st):
            raise SpecError(f"{where}: window = [{lo:g}, {hi:g}] is out of range: must be 0 <= start < end"
                            + ("" if st is None else f" <= stop_time {st:g}"))
        window = (lo, hi)
    tol = _num(f"{where}: tolerance", d.get("tolerance", 1e-2), "finite positive", 0.0)
    grid = math.prod(len(f.values) for f in factors if f.kind == "grid")
    if grid > MAX_SAMPLES:
        raise SpecError(f"{where}: the grid has {grid:,} points: the limit is {MAX_SAMPLES:,} samples per sweep")
    method = d.get("method", "random")
    if not isinstance(method, str):
        raise SpecError(f"{where}: method = {quoted(method)}: must be a string")
    spec = Spec(systems[0], factors, n, seed, st, window, tol, text, systems, tuple(names), path, method)
    if method != "random":
        if method not in METHODS:
            raise SpecError(f"{where}: method = {quoted(method)} is not allowed: must be 'random' or one of "
                            f"{', '.join(map(repr, METHODS))}")
        check_method(spec, where)
    total = spec.count() * len(systems)
    if total > MAX_SAMPLES:
        raise SpecError(f"{where}: {total:,} samples ({spec.count():,} on each of {len(systems)} system(s)): "
                        f"the limit is {MAX_SAMPLES:,} samples per sweep")
    return spec


def check_systems(spec: Spec) -> dict:
    """Check ``spec`` against its SSPs (each loaded once, then closed): every factor variable a
    parameter or input of an FMU of every system, the run lengths within the step limit, and
    one base value per relatively scaled variable.  Returns those base values
    ({"comp.var": value}); SpecError naming the system and the variable otherwise."""
    from ftmanip.master import SystemError_, load_ssp

    base = None
    for ssp in spec.systems:
        try:
            system = load_ssp(ssp)
        except SystemError_ as exc:
            raise SpecError(str(exc)) from None
        try:
            here = _check_system(spec, system, ssp)
        finally:
            system.close()
        if base is not None:
            for v, x in here.items():
                if x != base[v]:
                    raise SpecError(f"factor variable {v}: {x!r} in {system_name(ssp)} but {base[v]!r} in "
                                    f"{system_name(spec.systems[0])}; a relative factor needs one base value")
        base = here
    return base


def _check_system(spec: Spec, system, ssp) -> dict:
    name = system_name(ssp)
    steps = [x for f in spec.factors if "step" in f.variables for x in f.values]
    relative_step = any(f.relative for f in spec.factors if "step" in f.variables)
    h = system.step
    hs = [x * h for x in steps] if relative_step and h else steps or [h]
    stop = spec.stop_time if spec.stop_time is not None else system.stop_time
    if stop is None:
        raise SpecError(f"{name}: the SSP has no stop time: give stop_time in the spec")
    if spec.window is not None and spec.window[1] > stop:
        raise SpecError(f"window = [{spec.window[0]:g}, {spec.window[1]:g}] ends after the stop time {stop:g} of {name}")
    for x in hs:
        if x is None:
            raise SpecError(f"{name}: the SSP has no communication step: give a \"step\" factor")
        try:
            steps_between(stop - system.start_time, x, "stop_time")
        except ValueError as exc:
            raise SpecError(f"{name}: {exc}") from None
    out = {}
    for f in spec.factors:
        for v in f.variables:
            if v == "step":
                if f.relative:
                    out[v] = h
                continue
            comp, _, var = v.partition(".")
            c = system.components.get(comp)
            if c is None or var not in c.variables:
                raise SpecError(f"factor {quoted(f.label)}: variable {quoted(v)} is not declared by any FMU of {name} "
                                f"(components: {', '.join(system.components)})")
            decl = c.variables[var]
            if decl.causality not in ("parameter", "input") or decl.type not in ("Real", "Integer"):
                raise SpecError(f"factor {quoted(f.label)}: {v} is a {decl.type} {decl.causality} of {name}: a factor "
                                "sets Real or Integer parameters and inputs")
            if f.relative:
                out[v] = c.parameters[var][1] if var in c.parameters else float(decl.start)
    return out


__all__ = ["DEFAULT_SYSTEM", "Factor", "KINDS", "MAX_SAMPLES", "METHODS", "ResumeError", "Spec", "SpecError",
           "check_method", "check_systems", "load_spec", "system_name", "system_path", "varied"]
