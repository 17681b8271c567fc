"""Shared pythonfmu 0.7.0 slave base for the ftmanip FMUs.

A concrete FMU slave declares its whole interface in ONE table and implements two hooks::

    from ftmanip.fmi.slave import FtSlave, Var, vec

    class Toy(FtSlave):
        description = "damped mass-spring"
        default_experiment = DefaultExperiment(0.0, 10.0, 1e-3)
        VARIABLES = [
            Var("m", "parameter", start=1.0, unit="kg", min=1e-9, description="mass"),
            Var("F", "input", start=0.0, unit="N"),
            Var("x", "output", unit="m"),
            *vec("y", 2, "output", unit="N"),          # y[1], y[2]
        ]
        FEEDTHROUGH = {}          # output -> inputs it depends on directly (default: none)

        def setup(self): ...       # at fmi2ExitInitializationMode; may raise ValueError
        def step(self, t, h): ...  # read inputs / write outputs through self.values[vr]

Status mapping (see docs/notes/fmi-glue.md): pythonfmu 0.7.0 itself can only return fmi2OK,
fmi2Discard (do_step returned False) or fmi2Fatal (any Python exception, after which the C++
wrapper has already released the Python instance). This base therefore never lets an
exception escape; it logs failures with the wanted status (error/discard) and returns False
from do_step. The status shim that ftmanip.fmi.build puts in front of the pythonfmu binary turns
the logged status into the function's return value (fmi2Error, fmi2Warning, ...).
"""
from __future__ import annotations

import copy
import json
import math
import sys
import os
import threading
import traceback
import weakref
from dataclasses import dataclass
from operator import itemgetter
from types import SimpleNamespace
from typing import Any, Dict, Iterable, List, Optional, Sequence
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Slave
from pythonfmu import Boolean as _PBoolean, Integer as _PInteger, Real as _PReal, String as _PString
from pythonfmu.enums import Fmi2Status

__all__ = ["Var", "vec", "vec3", "joints", "span", "JOINT_UNITS", "FtSlave", "StepFailed", "check_range", "UNITS", "Fmi2Status"]

_ISFINITE = math.isfinite

# --------------------------------------------------------------------------------------- units
# unit name -> SI base-unit exponents (FMI 2.0 BaseUnit attributes)
UNITS: Dict[str, Dict[str, int]] = {
    "m": {"m": 1},
    "rad": {"rad": 1},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "m/s": {"m": 1, "s": -1},
    "rad/s": {"rad": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "kg.m2": {"kg": 1, "m": 2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "1": {},
}

_TYPES = ("Real", "Integer", "Boolean", "String")
_CAUSALITIES = ("parameter", "calculatedParameter", "input", "output", "local")


@dataclass(frozen=True)
class Var:
    """One row of the interface table (one FMI ScalarVariable; value reference = row index).

    causality: parameter | calculatedParameter | input | output | local
    variability: default fixed for parameters, continuous for Real inputs/outputs/locals,
        discrete for Integer/Boolean/String inputs/outputs/locals.
    initial: default exact for parameters; for outputs/locals exact if a start is given,
        else calculated; never set for inputs (FMI 2.0 forbids it).
    type: Real | Integer | Boolean | String (default inferred from start, Real if none).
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
        c = self.causality
        if c not in _CAUSALITIES:
            raise ValueError(f"{self.name}: bad causality {c!r}")
        t = self.type
        if t is None:
            s = self.start
            t = ("Boolean" if isinstance(s, bool) else "Integer" if isinstance(s, int)
                 else "String" if isinstance(s, str) else "Real")
        if t not in _TYPES:
            raise ValueError(f"{self.name}: bad type {t!r}")
        v = self.variability
        if v is None:
            if c in ("parameter", "calculatedParameter"):
                v = "fixed"
            else:
                v = "continuous" if t == "Real" else "discrete"
        if v == "continuous" and t != "Real":
            raise ValueError(f"{self.name}: {t} variables cannot be continuous")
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
    """Rows ``name[1] .. name[n]``. ``start`` may be a scalar or a sequence of n values;
    ``description`` may contain ``{i}`` (1-based index)."""
    starts = list(start) if isinstance(start, (list, tuple)) else [start] * n
    if len(starts) != n:
        raise ValueError(f"{name}: {n} start values expected")
    return [Var(f"{name}[{i}]", causality, start=starts[i - 1],
                description=description.format(i=i) if description else None, **kw)
            for i in range(1, n + 1)]


def vec3(name: str, causality: str = "local", **kw) -> List[Var]:
    """``name[1..3]`` in one line."""
    return vec(name, 3, causality, **kw)


# units of the three joints (joint 1 prismatic, joints 2-3 revolute), by quantity
JOINT_UNITS = {
    "position": ("m", "rad", "rad"),
    "velocity": ("m/s", "rad/s", "rad/s"),
    "acceleration": ("m/s2", "rad/s2", "rad/s2"),
    "force": ("N", "N.m", "N.m"),
    "stiffness": ("N/m", "N.m/rad", "N.m/rad"),
    "damping": ("N.s/m", "N.m.s/rad", "N.m.s/rad"),
    "none": (None, None, None),
}


def joints(name: str, causality: str, quantity: str, *, start: Any = None,
           description: Optional[str] = None, **kw) -> List[Var]:
    """``name[1..3]`` with the unit of ``quantity`` for each joint (JOINT_UNITS)."""
    starts = list(start) if isinstance(start, (list, tuple)) else [start] * 3
    return [Var(f"{name}[{i}]", causality, start=starts[i - 1], unit=JOINT_UNITS[quantity][i - 1],
                description=description.format(i=i) if description else None, **kw)
            for i in (1, 2, 3)]


def span(vrs: Sequence[int]) -> slice:
    """The slice of ``FtSlave.values`` holding these value references; they must be consecutive
    (rows declared together), so that a block of inputs or outputs moves in one slice operation."""
    vrs = list(vrs)
    if vrs != list(range(vrs[0], vrs[0] + len(vrs))):
        raise ValueError(f"value references {vrs} are not consecutive")
    return slice(vrs[0], vrs[0] + len(vrs))


def pairwise(outputs: str, inputs: str, n: int) -> Dict[str, List[str]]:
    """FEEDTHROUGH helper: ``outputs[j]`` depends directly on ``inputs[j]`` for j = 1..n."""
    return {f"{outputs}[{j}]": [f"{inputs}[{j}]"] for j in range(1, n + 1)}


def check_range(name: str, value: float, lo: float = -math.inf, hi: float = math.inf,
                lo_open: bool = False, hi_open: bool = False) -> float:
    """Raise ValueError naming the parameter, its value and the allowed range."""
    ok = _ISFINITE(value) if isinstance(value, float) else True
    ok = ok and (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
    if not ok:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise ValueError(f"parameter {name} = {value!r} is outside the allowed range {rng}")
    return value


# Hand-over to the status shim's fast path (ftmanip.fmi.build): the slave that pythonfmu creates
# inside fmi2Instantiate / fmi2Reset is taken by the shim right after, in the same thread.  Keyed
# by the OS thread, not threading.local: in a non-Python host each call into Python gets a fresh
# Python thread state, and a threading.local lives in the thread state.
_PENDING: Dict[int, Any] = {}


def _ft_take_pending():
    """The FtSlave created last in this thread (once), or None."""
    ref = _PENDING.pop(threading.get_ident(), None)
    return ref() if ref is not None else None


class StepFailed(Exception):
    """Raise from step() to fail a step with a given status (Fmi2Status.discard or .error)."""

    def __init__(self, msg: str, status: Fmi2Status = Fmi2Status.error):
        super().__init__(msg)
        self.status = status


def _basename(name: str) -> str:
    return name.split("[", 1)[0].replace(".", "_")


# span flags: the span holds a refreshed output, a lazy output; it is all Real; all settable in
# phase 0, 1, 2 (instantiated, initialization, stepping)
_SPAN_REFRESHED, _SPAN_LAZY, _SPAN_REAL = 1, 2, 4
_SPAN_SETTABLE = (8, 16, 32)


class _Spec:
    """Per-class, precomputed view of the table (built once per slave class)."""

    def __init__(self, cls):
        rows: List[Var] = []

        def flat(items):
            for it in items:
                if isinstance(it, Var):
                    rows.append(it.resolved())
                else:
                    flat(it)

        flat(cls.VARIABLES)
        self.rows = rows
        self.index = {r.name: i for i, r in enumerate(rows)}
        if len(self.index) != len(rows):
            raise ValueError(f"{cls.__name__}: duplicate variable names")
        self.starts = [r.start if r.start is not None else (0.0 if r.type == "Real" else
                       0 if r.type == "Integer" else False if r.type == "Boolean" else "")
                       for r in rows]
        by_type = {t: frozenset(i for i, r in enumerate(rows) if r.type == t) for t in _TYPES}
        self.by_type = by_type
        settable0 = frozenset(i for i, r in enumerate(rows)
                              if r.causality == "input" or
                              (r.causality == "parameter" and r.variability in ("fixed", "tunable")))
        inputs = frozenset(i for i, r in enumerate(rows) if r.causality == "input")
        self.tunable = frozenset(i for i, r in enumerate(rows)
                                 if r.causality == "parameter" and r.variability == "tunable")
        # settable[type][phase]: phase 0 instantiated, 1 initialization, 2 stepping
        self.settable = {t: (by_type[t] & settable0, by_type[t] & settable0, by_type[t] & inputs)
                         for t in _TYPES}
        real = by_type["Real"]
        self.real_inputs = [i for i in sorted(real) if rows[i].causality == "input"]
        self.real_checked = [i for i in sorted(real) if rows[i].causality in ("output", "local")]
        self.parameters = [i for i, r in enumerate(rows) if r.causality == "parameter"]
        # namespace of value references: VR.m -> 0, VR.y -> [vr of y[1], vr of y[2]]
        ns: Dict[str, Any] = {}
        for i, r in enumerate(rows):
            if r.name.endswith("]") and "[" in r.name:
                ns.setdefault(_basename(r.name), []).append(i)
            else:
                ns[_basename(r.name)] = i
        self.VR = SimpleNamespace(**ns)
        self.feedthrough = {k: list(v) for k, v in getattr(cls, "FEEDTHROUGH", {}).items()}
        for o, ins in self.feedthrough.items():
            if o not in self.index or rows[self.index[o]].causality != "output":
                raise ValueError(f"{cls.__name__}.FEEDTHROUGH: {o!r} is not an output")
            for n in ins:
                if n not in self.index or rows[self.index[n]].causality != "input":
                    raise ValueError(f"{cls.__name__}.FEEDTHROUGH[{o!r}]: {n!r} is not an input")
        self.initial_deps = {k: list(v) for k, v in getattr(cls, "INITIAL_DEPENDENCIES", {}).items()}
        # outputs compute_outputs() refreshes: the feedthrough ones and the declared lazy ones
        lazy = list(getattr(cls, "LAZY_OUTPUTS", ()))
        for n in lazy:
            if n not in self.index or rows[self.index[n]].causality != "output":
                raise ValueError(f"{cls.__name__}.LAZY_OUTPUTS: {n!r} is not an output")
        self.refreshed = frozenset(self.index[n] for n in [*self.feedthrough, *lazy])
        self.lazy = frozenset(self.index[n] for n in lazy)

        def mask(idx):  # bytes with 1 at the given value references
            return bytes(1 if i in idx else 0 for i in range(len(rows)))
        self.spans: Dict[int, int] = {}  # span_flags cache: lo << 32 | hi -> flags
        # for the status shim, which reads and writes the value list itself: the Reals getReal
        # hands out as they are (nothing computed on read), then the Real inputs (settable in
        # every state; set_real only marks the computed outputs stale)
        self.direct = mask(by_type["Real"] - self.refreshed) + mask(by_type["Real"] & inputs)
        # finiteness checks where values are made: doStep checks what step() writes (the outputs
        # and locals not computed on read), a refresh what it computes
        self.step_checked = [i for i in self.real_checked if i not in self.refreshed]
        self.refresh_checked = [i for i in self.real_checked if i in self.refreshed and i not in self.lazy]
        self.lazy_checked = [i for i in self.real_checked if i in self.lazy]

    def span_flags(self, lo: int, hi: int) -> int:
        """What _ft_get_span / _ft_set_span need to know of the value references lo .. hi - 1
        (_SPAN_* bits)."""
        key = lo << 32 | hi
        f = self.spans.get(key)
        if f is None:
            idx = range(lo, hi)
            f = ((_SPAN_REFRESHED if not self.refreshed.isdisjoint(idx) else 0)
                 | (_SPAN_LAZY if not self.lazy.isdisjoint(idx) else 0))
            if 0 <= lo < hi <= len(self.rows):
                f |= _SPAN_REAL if self.by_type["Real"].issuperset(idx) else 0
                for bit, ok in zip(_SPAN_SETTABLE, self.settable["Real"]):
                    f |= bit if ok.issuperset(idx) else 0
                self.spans[key] = f  # valid spans only: at most n^2 / 2 entries
        return f

    @staticmethod
    def getter(idx: Sequence[int]):
        if not idx:
            return lambda v: ()
        if len(idx) == 1:
            g = itemgetter(idx[0])
            return lambda v: (g(v),)
        return itemgetter(*idx)


class FtSlave(Fmi2Slave):
    """Base class of the ftmanip FMU slaves (pythonfmu 0.7.0, FMI 2.0 co-simulation).

    Subclass contract
    -----------------
    Class attributes:
      VARIABLES            list of Var rows (nested lists allowed, e.g. ``*vec3(...)``)
      FEEDTHROUGH          {output name: [input names]} direct dependencies; outputs not listed
                           depend on no input (ModelStructure dependencies="")
      LAZY_OUTPUTS         output names computed only when read (outputs that a master reads
                           only when recording), by compute_outputs() or compute_lazy_outputs()
      INITIAL_DEPENDENCIES {output name: [parameter/input names]} for InitialUnknowns; outputs
                           not listed get no dependencies attribute (= depend on all knowns)
      description, author, version, copyright, license, default_experiment  (pythonfmu's)
    Hooks:
      setup(self)                       build the model from parameters; may raise ValueError
      step(self, t, h) -> None|bool     advance [t, t+h]; False = discard; may raise StepFailed
      get_internal_state(self) -> dict  JSON-able, fresh objects (numpy: .tolist())
      set_internal_state(self, d)       inverse of the above
      compute_outputs(self)             optional: recompute the FEEDTHROUGH (and may recompute
                                        the LAZY_OUTPUTS) outputs from the current inputs, state
                                        and time (called when one of them is read after a set
                                        or a step)
      compute_lazy_outputs(self)        optional: publish the LAZY_OUTPUTS (called when one is
                                        read, after compute_outputs() if that was due)
    Runtime helpers:
      self.values   list of current values, index = value reference (fast path); update it in
                    place, never rebind it (the status shim reads Reals from this very list)
      self.VR       namespace of value references (VR.m -> int, VR.y -> [int, int])
      self.get(name), self.set(name, value), self.vr(name)
    """

    VARIABLES: List[Any] = []
    FEEDTHROUGH: Dict[str, List[str]] = {}
    INITIAL_DEPENDENCIES: Dict[str, List[str]] = {}

    _PHASE_NAMES = ("instantiated", "initialization", "stepping", "failed", "terminated")

    # The base's own state in slots: with pythonfmu's and a model's attributes an instance would
    # have about 40 in its __dict__, beyond CPython's 30 for key-sharing dicts, which makes every
    # attribute access a dict lookup (callgrind: 2 % of a closed-loop step)
    __slots__ = ("VR", "values", "_spec", "_phase", "_time", "_dirty", "_tuned", "_unchecked",
                 "_set_up", "_has_ft", "_refreshed", "_lazy", "_lazy_dirty", "_out_get",
                 "_refresh_get", "_lazy_get", "_real", "_set_real_ok", "_spans",
                 "_ft_direct")

    # ------------------------------------------------------------------ class-level machinery
    @classmethod
    def spec(cls) -> _Spec:
        s = cls.__dict__.get("_ftspec")
        if s is None:
            s = _Spec(cls)
            cls._ftspec = s
        return s

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        spec = self.spec()
        self._spec = spec
        self.VR = spec.VR
        self.values: List[Any] = list(spec.starts)
        self._phase = 0
        self._time = 0.0
        self._dirty = False
        self._tuned = False
        self._unchecked = True  # inputs may be non-finite or tunables changed: doStep checks first
        self._set_up = False  # setup() has run: the model objects exist
        self._has_ft = bool(spec.refreshed)
        self._refreshed = spec.refreshed
        self._lazy = spec.lazy
        self._lazy_dirty = False
        self._out_get = spec.getter(spec.step_checked)
        self._refresh_get = spec.getter(spec.refresh_checked)
        self._lazy_get = spec.getter(spec.lazy_checked)
        self._real = spec.by_type["Real"]
        self._set_real_ok = spec.settable["Real"]
        self._spans = spec.spans
        self._ft_direct = spec.direct
        values = self.values
        # keep pythonfmu's registry populated (not used on the hot path)
        for i, r in enumerate(spec.rows):
            cls_ = {"Real": _PReal, "Integer": _PInteger, "Boolean": _PBoolean, "String": _PString}[r.type]
            kw = dict(causality=_enum("Fmi2Causality", r.causality),
                      variability=_enum("Fmi2Variability", r.variability),
                      description=r.description)
            if r.initial is not None:
                kw["initial"] = _enum("Fmi2Initial", r.initial)
            pv = cls_(r.name, start=r.start, getter=(lambda i=i: values[i]),
                      setter=(lambda x, i=i: values.__setitem__(i, x)), **kw)
            self.register_variable(pv, nested=False)
        _PENDING[threading.get_ident()] = weakref.ref(self)  # weak: with the fast path off nobody takes it

    # ----------------------------------------------------------------------- subclass hooks
    def setup(self) -> None:
        raise NotImplementedError

    def step(self, t: float, h: float):
        raise NotImplementedError

    def get_internal_state(self) -> Dict[str, Any]:
        return {}

    def set_internal_state(self, state: Dict[str, Any]) -> None:
        pass

    def compute_outputs(self) -> None:
        pass

    def compute_lazy_outputs(self) -> None:
        pass

    def on_tunable_change(self) -> None:
        """Called at the start of the next doStep after a tunable parameter was set."""

    # ---------------------------------------------------------------------------- helpers
    def vr(self, name: str) -> int:
        return self._spec.index[name]

    def get(self, name: str):
        return self.values[self._spec.index[name]]

    def set(self, name: str, value) -> None:
        self.values[self._spec.index[name]] = value

    def error(self, msg: str, status: Fmi2Status = Fmi2Status.error) -> None:
        """Log msg with the given status; with the build shim that status becomes the call's."""
        self.log(msg, status)

    def _fail(self, msg: str, status: Fmi2Status = Fmi2Status.error) -> bool:
        self.log(msg, status)
        if status >= Fmi2Status.error:
            self._phase = 3
        return False

    # ----------------------------------------------------------------------- FMI life cycle
    def setup_experiment(self, start_time: float = 0.0, stop_time=None, tolerance=None):
        try:
            self._time = float(start_time)
        except Exception:  # noqa: BLE001 - never let an exception reach the C++ wrapper
            self._time = 0.0

    def enter_initialization_mode(self):
        if self._phase == 0:
            self._phase = 1

    def exit_initialization_mode(self):
        try:
            if self._phase not in (0, 1):
                self.log(f"exitInitializationMode in state {self._PHASE_NAMES[self._phase]}", Fmi2Status.error)
                return
            spec = self._spec
            v = self.values
            self.setup()  # the model's own checks first: they state the exact allowed range
            self._set_up = True
            for i in spec.parameters:
                r = spec.rows[i]
                if r.min is not None or r.max is not None:
                    check_range(r.name, v[i], -math.inf if r.min is None else r.min,
                                math.inf if r.max is None else r.max)
            self._dirty = self._has_ft
            bad = self._first_nonfinite(self._spec.real_checked)
            if bad is not None:
                self._fail(f"setup produced non-finite {self._spec.rows[bad].name} = {v[bad]!r}")
                return
            self._phase = 2
        except ValueError as e:
            self._fail(f"{self.instance_name}: initialization failed: {e}")
        except Exception:  # noqa: BLE001
            self._fail(f"{self.instance_name}: initialization failed: {_describe()}")

    def terminate(self):
        self._phase = 4

    def _first_nonfinite(self, idx: Iterable[int]) -> Optional[int]:
        v = self.values
        for i in idx:
            x = v[i]
            if not _ISFINITE(x):
                return i
        return None

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._phase != 2 or self._unchecked:
            return self._do_step_checked(current_time, step_size)
        try:
            r = self.step(current_time, step_size)
        except StepFailed as e:
            return self._fail(f"doStep at t={current_time!r}: {e}", e.status)
        except Exception:  # noqa: BLE001
            return self._fail(f"doStep at t={current_time!r} failed: {_describe()}")
        self._time = current_time + step_size
        self._dirty = self._has_ft  # refreshed outputs follow the new time and state when read
        s = sum(self._out_get(self.values))
        if s - s != 0.0:  # NaN or inf somewhere (or overflow of the sum: re-checked)
            bad = self._first_nonfinite(self._spec.step_checked)
            if bad is not None:
                v = self.values
                return self._fail(f"doStep at t={current_time!r}: {self._spec.rows[bad].name} became "
                                  f"non-finite ({v[bad]!r}) during [{current_time!r}, "
                                  f"{current_time + step_size!r}]")
        if r is False:
            self.log(f"doStep at t={current_time!r}: step discarded by the model", Fmi2Status.discard)
            return False
        return True

    def _do_step_checked(self, current_time: float, step_size: float) -> bool:
        """doStep after something the fast path does not check: not stepping, a set value that
        may be non-finite, a tunable parameter change, a restored state."""
        if self._phase != 2:
            return self._not_stepping(current_time)
        v = self.values
        bad = self._first_nonfinite(self._spec.real_inputs)
        if bad is not None:
            return self._fail(f"doStep at t={current_time!r}: input {self._spec.rows[bad].name} "
                              f"is not finite ({v[bad]!r})")
        self._unchecked = False
        if self._tuned:
            self._tuned = False
            try:
                self.on_tunable_change()
            except Exception:  # noqa: BLE001
                return self._fail(f"doStep at t={current_time!r} failed: {_describe()}")
        return self.do_step(current_time, step_size)

    def _not_stepping(self, t) -> bool:
        p = self._phase
        if p in (0, 1):
            self.log(f"doStep at t={t!r} called before initialization finished "
                     f"(state: {self._PHASE_NAMES[p]}); call fmi2EnterInitializationMode and "
                     f"fmi2ExitInitializationMode first", Fmi2Status.error)
        elif p == 3:
            self.log(f"doStep at t={t!r} refused: the instance is in error state (see earlier messages); "
                     f"reset or free it", Fmi2Status.error)
        else:
            self.log(f"doStep at t={t!r} refused: instance terminated", Fmi2Status.error)
        return False

    # ------------------------------------------------------------------- fast get / set
    def get_real(self, vrs: List[int]) -> List[float]:
        if self._dirty and self._phase == 2 and not self._refreshed.isdisjoint(vrs):
            self._refresh()
        if self._lazy_dirty and not self._lazy.isdisjoint(vrs):
            self._refresh_lazy()
        try:
            if self._real.issuperset(vrs):
                v = self.values
                return [v[i] for i in vrs]
        except Exception:  # noqa: BLE001
            pass
        self.log(f"fmi2GetReal: invalid value reference(s) {list(vrs)}", Fmi2Status.error)
        return [math.nan] * len(vrs)

    def set_real(self, vrs: List[int], values: List[float]):
        if self._set_real_ok[self._phase if self._phase < 3 else 2].issuperset(vrs):
            v = self.values
            for i, x in zip(vrs, values):
                v[i] = x
            self._stored(values)
            return
        self._slow_set("Real", vrs, values)

    # the same for the consecutive value references lo .. hi - 1 (the status shim's fast path)
    def _ft_get_span(self, lo: int, hi: int) -> List[float]:
        f = self._spans.get(lo << 32 | hi)
        if f is None:
            f = self._spec.span_flags(lo, hi)
        if f & _SPAN_REFRESHED and self._dirty and self._phase == 2:
            self._refresh()
        if f & _SPAN_LAZY and self._lazy_dirty:
            self._refresh_lazy()
        if f & _SPAN_REAL:
            return self.values[lo:hi]
        return self.get_real(list(range(lo, hi)))

    def _ft_set_span(self, lo: int, hi: int, values) -> None:
        f = self._spans.get(lo << 32 | hi)
        if f is None:
            f = self._spec.span_flags(lo, hi)
        if f & _SPAN_SETTABLE[self._phase if self._phase < 3 else 2]:
            self.values[lo:hi] = values
            self._stored(values)
            return
        self.set_real(list(range(lo, hi)), values)

    def _stored(self, values):
        """After Reals were stored: the computed outputs are stale, and a non-finite value (or an
        overflowing sum) makes the next doStep check the inputs and name the bad one."""
        self._dirty = self._has_ft
        s = sum(values)
        if s - s != 0.0:
            self._unchecked = True

    def _refresh(self):
        self._dirty = False
        self._lazy_dirty = True
        self._compute(self.compute_outputs, self._refresh_get, self._spec.refresh_checked)

    def _refresh_lazy(self):
        self._lazy_dirty = False
        if self._phase == 2:
            self._compute(self.compute_lazy_outputs, self._lazy_get, self._spec.lazy_checked)

    def _compute(self, hook, getter, idx):
        """Run an output hook; fail naming the first output it left non-finite."""
        try:
            hook()
        except Exception:  # noqa: BLE001
            self._fail(f"computing the outputs at t={self._time!r} failed: {_describe()}")
            return
        s = sum(getter(self.values))
        if s - s != 0.0:
            bad = self._first_nonfinite(idx)
            if bad is not None:
                self._fail(f"computing the outputs at t={self._time!r}: {self._spec.rows[bad].name} "
                           f"is not finite ({self.values[bad]!r})")

    def _slow_set(self, typ: str, vrs, values):
        spec = self._spec
        phase = self._phase if self._phase < 3 else 2
        ok = spec.settable[typ][phase]
        v = self.values
        for i, x in zip(vrs, values):
            if i in ok:
                v[i] = x
            elif phase == 2 and i in spec.tunable and i in spec.by_type[typ]:
                v[i] = x
                self._tuned = True
            else:
                name = spec.rows[i].name if 0 <= i < len(spec.rows) else f"vr={i}"
                self.log(f"fmi2Set{typ}: {name} cannot be set in state {self._PHASE_NAMES[self._phase]}",
                         Fmi2Status.error)
        self._dirty = self._has_ft
        self._unchecked = True

    def _get_typed(self, typ: str, conv, vrs):
        try:
            if self._spec.by_type[typ].issuperset(vrs):
                v = self.values
                return [conv(v[i]) for i in vrs]
        except Exception:  # noqa: BLE001
            pass
        self.log(f"fmi2Get{typ}: invalid value reference(s) {list(vrs)}", Fmi2Status.error)
        return [conv(0)] * len(vrs)

    def get_integer(self, vrs):
        return self._get_typed("Integer", int, vrs)

    def get_boolean(self, vrs):
        return self._get_typed("Boolean", bool, vrs)

    def get_string(self, vrs):
        return self._get_typed("String", str, vrs)

    def set_integer(self, vrs, values):
        self._slow_set("Integer", vrs, values)

    def set_boolean(self, vrs, values):
        self._slow_set("Boolean", vrs, values)

    def set_string(self, vrs, values):
        self._slow_set("String", vrs, values)

    # ------------------------------------------------------------------------- FMU state
    def _get_fmu_state(self) -> Dict[str, Any]:
        try:
            st = {"values": self.values, "phase": self._phase, "time": self._time, "tuned": self._tuned,
                  "internal": self.get_internal_state()}
            # JSON round trip: deep copy, and a state restored in memory is exactly the state that
            # would be restored after serialization (floats round-trip bit-exactly through repr).
            return json.loads(json.dumps(st))
        except Exception:  # noqa: BLE001
            self.log(f"fmi2GetFMUstate failed: {_describe()}", Fmi2Status.error)
            return {"invalid": True}

    def _set_fmu_state(self, state: Dict[str, Any]):
        try:
            if state.get("invalid") or len(state["values"]) != len(self.values):
                raise ValueError("FMU state is invalid or belongs to another model")
            saved = state["values"]
            rebuild = state["phase"] >= 2 and (
                not self._set_up or any(self.values[i] != saved[i] for i in self._spec.parameters))
            self.values[:] = saved
            self._phase = state["phase"]
            self._time = state["time"]
            self._tuned = state["tuned"]
            if rebuild:
                # restoring into an instance that was never initialised (e.g. a fresh instance after
                # fmi2DeSerializeFMUstate) or was set up with other parameters: build the model
                # from the saved parameters first
                self.setup()
                self._set_up = True
                self.values[:] = state["values"]
            self._dirty = self._has_ft
            self._unchecked = True
            self.set_internal_state(copy.deepcopy(state["internal"]))
        except Exception:  # noqa: BLE001
            self.log(f"fmi2SetFMUstate failed: {_describe()}", Fmi2Status.error)

    @staticmethod
    def _fmu_state_to_bytes(state: Dict[str, Any]) -> bytes:
        return json.dumps(state, allow_nan=True).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> Dict[str, Any]:
        try:
            return json.loads(state.decode("utf-8"))
        except Exception:  # noqa: BLE001
            return {"invalid": True}

    # -------------------------------------------------------------- modelDescription.xml
    def to_xml(self, model_options: Dict[str, str] = dict()) -> Element:
        """Complete modelDescription: units, min/max, causality/variability/initial from the table,
        ModelStructure with Outputs / InitialUnknowns and dependencies, DefaultExperiment.
        (pythonfmu's FmuBuilder writes what this returns; ftmanip.fmi.build adds the FMU options.)"""
        root = super().to_xml(model_options)
        spec = self._spec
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


def _describe() -> str:
    """The exception being handled in one line: type, message and the innermost frame."""
    exc = sys.exc_info()[1]
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" ({os.path.basename(tb[-1].filename)}:{tb[-1].lineno} in {tb[-1].name})" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _enum(kind: str, name: str):
    from pythonfmu import enums
    return getattr(getattr(enums, kind), name)
