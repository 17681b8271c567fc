"""The life cycle of the ftmanip FMU slaves: FtSlave, the pythonfmu 0.7.0 slave base.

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
from do_step. The status shim that ftmanip.build.fmu puts in front of the pythonfmu binary turns
the logged status into the function's return value (fmi2Error, fmi2Warning, ...).

The rest of the glue is in the sibling modules: the table rows (variables), units, the per-class
table view (spec), the shim's spans (spans) and hand-over (handover), the FMU state (state) and
the modelDescription writer (model_description). The table helpers are re-exported here, for
the slave scripts.
"""
from __future__ import annotations

import math
import os
import sys
import traceback
from typing import Any, Dict, Iterable, List, Optional
from xml.etree.ElementTree import Element

from pythonfmu import Fmi2Slave
from pythonfmu import Boolean as _PBoolean, Integer as _PInteger, Real as _PReal, String as _PString
from pythonfmu.enums import Fmi2Status

from ftmanip.fmi import handover, model_description, spans
from ftmanip.fmi import state as fmu_state
from ftmanip.fmi.spans import LAZY as _SPAN_LAZY, REAL as _SPAN_REAL, REFRESHED as _SPAN_REFRESHED
from ftmanip.fmi.spans import SETTABLE as _SPAN_SETTABLE
from ftmanip.fmi.spec import Spec
from ftmanip.fmi.units import JOINT_UNITS, UNITS
from ftmanip.fmi.variables import Var, check_range, joints, pairwise, span, vec

__all__ = ["FtSlave", "Var", "vec", "joints", "pairwise", "span", "check_range", "JOINT_UNITS", "UNITS",
           "Fmi2Status", "FMI2_CALLS", "FMI3_CALLS"]

_ISFINITE = math.isfinite
_INF = math.inf

# The FMI calls the slave's messages name, by role, as each FMI version's API names them: an FtSlave
# words its messages for FMI 2.0 (``fmi_calls``); ftmanip.fmi.fmi3.Instance gives the slave of an
# FMI 3.0 edition FMI3_CALLS, so that its messages name the FMI 3.0 calls (where FMI 3.0 has no
# fmi2SetupExperiment, its arguments come with fmi3EnterInitializationMode).
FMI2_CALLS = {
    "setup_experiment": "fmi2SetupExperiment",
    "enter_initialization_mode": "fmi2EnterInitializationMode",
    "exit_initialization_mode": "fmi2ExitInitializationMode",
    "get_Real": "fmi2GetReal", "set_Real": "fmi2SetReal",
    "get_Integer": "fmi2GetInteger", "set_Integer": "fmi2SetInteger",
    "get_Boolean": "fmi2GetBoolean", "set_Boolean": "fmi2SetBoolean",
    "get_String": "fmi2GetString", "set_String": "fmi2SetString",
    "get_state": "fmi2GetFMUstate", "set_state": "fmi2SetFMUstate",
}
FMI3_CALLS = {
    "setup_experiment": "fmi3EnterInitializationMode",
    "enter_initialization_mode": "fmi3EnterInitializationMode",
    "exit_initialization_mode": "fmi3ExitInitializationMode",
    "get_Real": "fmi3GetFloat64", "set_Real": "fmi3SetFloat64",
    "get_Integer": "fmi3GetInt32", "set_Integer": "fmi3SetInt32",
    "get_Boolean": "fmi3GetBoolean", "set_Boolean": "fmi3SetBoolean",
    "get_String": "fmi3GetString", "set_String": "fmi3SetString",
    "get_state": "fmi3GetFMUState", "set_state": "fmi3SetFMUState",
}


class FtSlave(Fmi2Slave):
    """Base class of the ftmanip FMU slaves (pythonfmu 0.7.0, FMI 2.0 co-simulation).

    Subclass contract
    -----------------
    Class attributes:
      VARIABLES            list of Var rows (nested lists allowed, e.g. ``joints(...)``)
      FEEDTHROUGH          {output name: [input names]} direct dependencies; outputs not listed
                           depend on no input (ModelStructure dependencies="")
      LAZY_OUTPUTS         output names computed only when read (outputs that a master reads
                           only when recording), by compute_outputs() or compute_lazy_outputs()
      INITIAL_DEPENDENCIES {output name: [parameter/input names]} for InitialUnknowns; outputs
                           not listed get no dependencies attribute (= depend on all knowns)
      description, author, version, copyright, license, default_experiment  (pythonfmu's)
    Hooks:
      setup(self)                       build the model from parameters; may raise ValueError
      step(self, t, h) -> None|bool     advance [t, t+h]; False = discard; an exception fails
                                        the step with fmi2Error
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
      self.outputs_stale  True when an input or the time changed since the outputs were last
                    computed (a step() that needs the outputs of t_k computes them first)
    The status shim's native contract (ftmanip.fmi.handover) also uses native_contract,
    has_computed_outputs, direct_masks, get_span and set_span.  ``fmi_calls`` (FMI2_CALLS, or
    FMI3_CALLS in an FMI 3.0 edition) names the FMI calls in the slave's messages.
    """

    VARIABLES: List[Any] = []
    FEEDTHROUGH: Dict[str, List[str]] = {}
    native_contract = handover.NATIVE_CONTRACT  # what the status shim checks at instantiation
    INITIAL_DEPENDENCIES: Dict[str, List[str]] = {}

    _PHASE_NAMES = ("instantiated", "initialization", "stepping", "failed", "terminated")

    # The base's own state in slots: with pythonfmu's and a model's attributes an instance would
    # have about 40 in its __dict__, beyond CPython's 30 for key-sharing dicts, which makes every
    # attribute access a dict lookup (callgrind: 2 % of a closed-loop step)
    __slots__ = ("VR", "values", "_spec", "_phase", "_time", "outputs_stale", "_unchecked",
                 "_set_up", "has_computed_outputs", "_refreshed", "_lazy", "_lazy_dirty", "_out_get",
                 "_refresh_get", "_lazy_get", "_real", "_set_real_ok", "_spans",
                 "direct_masks", "fmi_calls")

    # ------------------------------------------------------------------ class-level machinery
    @classmethod
    def spec(cls) -> Spec:
        """The table view of this class (built at the first call)."""
        s = cls.__dict__.get("_ftspec")
        if s is None:
            s = Spec(cls)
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
        self.outputs_stale = False
        self._unchecked = True  # inputs may be non-finite: doStep checks first
        self._set_up = False  # setup() has run: the model objects exist
        self.has_computed_outputs = bool(spec.refreshed)
        self._refreshed = spec.refreshed
        self._lazy = spec.lazy
        self._lazy_dirty = False
        self._out_get = spec.getter(spec.step_checked)
        self._refresh_get = spec.getter(spec.refresh_checked)
        self._lazy_get = spec.getter(spec.lazy_checked)
        self._real = spec.by_type["Real"]
        self._set_real_ok = spec.settable["Real"]
        self._spans = spec.spans
        self.direct_masks = spec.direct
        self.fmi_calls = FMI2_CALLS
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
        handover.register(self)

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

    # ---------------------------------------------------------------------------- helpers
    def vr(self, name: str) -> int:
        return self._spec.index[name]

    def get(self, name: str):
        return self.values[self._spec.index[name]]

    def set(self, name: str, value) -> None:
        self.values[self._spec.index[name]] = value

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
        if not _ISFINITE(self._time):
            self._fail(f"{self.fmi_calls['setup_experiment']}: startTime = {start_time!r} is out of range: "
                       "must be finite")
        elif stop_time is not None and not stop_time >= self._time:
            self._fail(f"{self.fmi_calls['setup_experiment']}: stopTime = {stop_time!r} is out of range: "
                       f"must be >= startTime = {self._time!r}")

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
            self.outputs_stale = self.has_computed_outputs
            bad = self._first_nonfinite(self._spec.real_checked)
            if bad is not None:
                self._fail(f"setup produced non-finite {self._spec.rows[bad].name} = {v[bad]!r}")
                return
            self._phase = 2
        except ValueError as e:
            self._fail(f"{self.instance_name}: initialization failed: {e}")
        except Exception:  # noqa: BLE001
            self._fail(f"{self.instance_name}: initialization failed: {_describe()}")

    @property
    def time(self) -> float:
        """The FMU's current time: the start time, then the end of the last doStep."""
        return self._time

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
        if not 0.0 < step_size < _INF:  # also NaN
            return self._fail(f"doStep at t={current_time!r}: communicationStepSize = {step_size!r} is out of range: "
                              "must be finite and > 0")
        t = self._time
        if current_time != t and not abs(current_time - t) <= 1e-9 * max(1.0, abs(t)):
            return self._fail(f"doStep: currentCommunicationPoint = {current_time!r} is not the FMU's time {t!r} "
                              "(FMI 2.0: each step starts where the last one ended; use "
                              f"{self.fmi_calls['set_state']} to go back)")
        if self._phase != 2 or self._unchecked:
            return self._do_step_checked(current_time, step_size)
        try:
            r = self.step(current_time, step_size)
        except Exception:  # noqa: BLE001
            return self._fail(f"doStep at t={current_time!r} failed: {_describe()}")
        self._time = current_time + step_size
        self.outputs_stale = self.has_computed_outputs  # refreshed outputs follow the new time and state when read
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
        may be non-finite, a restored state."""
        if self._phase != 2:
            return self._not_stepping(current_time)
        v = self.values
        bad = self._first_nonfinite(self._spec.real_inputs)
        if bad is not None:
            return self._fail(f"doStep at t={current_time!r}: input {self._spec.rows[bad].name} "
                              f"is not finite ({v[bad]!r})")
        self._unchecked = False
        return self.do_step(current_time, step_size)

    def _not_stepping(self, t) -> bool:
        p = self._phase
        if p in (0, 1):
            calls = self.fmi_calls
            self.log(f"doStep at t={t!r} called before initialization finished "
                     f"(state: {self._PHASE_NAMES[p]}); call {calls['enter_initialization_mode']} and "
                     f"{calls['exit_initialization_mode']} first", Fmi2Status.error)
        elif p == 3:
            self.log(f"doStep at t={t!r} refused: the instance is in error state (see earlier messages); "
                     f"reset or free it", Fmi2Status.error)
        else:
            self.log(f"doStep at t={t!r} refused: instance terminated", Fmi2Status.error)
        return False

    # ------------------------------------------------------------------- fast get / set
    def get_real(self, vrs: List[int]) -> List[float]:
        if self.outputs_stale and self._phase == 2 and not self._refreshed.isdisjoint(vrs):
            self._refresh()
        if self._lazy_dirty and not self._lazy.isdisjoint(vrs):
            self._refresh_lazy()
        try:
            if self._real.issuperset(vrs):
                v = self.values
                return [v[i] for i in vrs]
        except Exception:  # noqa: BLE001
            pass
        self.log(f"{self.fmi_calls['get_Real']}: {self._why_not('Real', vrs)}", Fmi2Status.error)
        return [math.nan] * len(vrs)

    def _why_not(self, typ: str, vrs) -> str:
        """Why value references cannot be read as ``typ``: unknown ones, or variables of another type."""
        rows = self._spec.rows
        bad = [i for i in vrs if not (isinstance(i, int) and 0 <= i < len(rows))]
        if bad:
            return f"value reference(s) {bad} unknown (this FMU has 0 to {len(rows) - 1})"
        return ", ".join(f"{rows[i].name} is of type {rows[i].type}" for i in vrs if rows[i].type != typ)

    def set_real(self, vrs: List[int], values: List[float]):
        if self._set_real_ok[self._phase if self._phase < 3 else 2].issuperset(vrs):
            v = self.values
            for i, x in zip(vrs, values):
                v[i] = x
            self._stored(values)
            return
        self._slow_set("Real", vrs, values)

    # the same for the consecutive value references lo .. hi - 1 (the status shim's fast path)
    def get_span(self, lo: int, hi: int) -> List[float]:
        f = self._spans.get(lo << 32 | hi)
        if f is None:
            f = spans.flags(self._spec, lo, hi)
        if f & _SPAN_REFRESHED and self.outputs_stale and self._phase == 2:
            self._refresh()
        if f & _SPAN_LAZY and self._lazy_dirty:
            self._refresh_lazy()
        if f & _SPAN_REAL:
            return self.values[lo:hi]
        return self.get_real(list(range(lo, hi)))

    def set_span(self, lo: int, hi: int, values) -> None:
        f = self._spans.get(lo << 32 | hi)
        if f is None:
            f = spans.flags(self._spec, lo, hi)
        if f & _SPAN_SETTABLE[self._phase if self._phase < 3 else 2]:
            self.values[lo:hi] = values
            self._stored(values)
            return
        self.set_real(list(range(lo, hi)), values)

    def _stored(self, values):
        """After Reals were stored: the computed outputs are stale, and a non-finite value (or an
        overflowing sum) makes the next doStep check the inputs and name the bad one."""
        self.outputs_stale = self.has_computed_outputs
        s = sum(values)
        if s - s != 0.0:
            self._unchecked = True

    def _refresh(self):
        self.outputs_stale = False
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
        calls = self.fmi_calls
        for i, x in zip(vrs, values):
            if i in ok:
                v[i] = x
            elif not (isinstance(i, int) and 0 <= i < len(spec.rows)):
                self.log(f"{calls['set_' + typ]}: value reference {i} is unknown (this FMU has 0 to "
                         f"{len(spec.rows) - 1})", Fmi2Status.error)
            elif spec.rows[i].type != typ:
                self.log(f"{calls['set_' + typ]}: {spec.rows[i].name} is of type {spec.rows[i].type}; set it with "
                         f"{calls['set_' + spec.rows[i].type]}", Fmi2Status.error)
            else:
                r = spec.rows[i]
                self.log(f"{calls['set_' + typ]}: {r.name} ({r.causality}) cannot be set in state "
                         f"{self._PHASE_NAMES[self._phase]}", Fmi2Status.error)
        self.outputs_stale = self.has_computed_outputs
        self._unchecked = True

    def _get_typed(self, typ: str, conv, vrs):
        try:
            if self._spec.by_type[typ].issuperset(vrs):
                v = self.values
                return [conv(v[i]) for i in vrs]
        except Exception:  # noqa: BLE001
            pass
        self.log(f"{self.fmi_calls['get_' + typ]}: {self._why_not(typ, vrs)}", Fmi2Status.error)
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
    # pythonfmu's wrapper calls these four by name; what a state holds is fmi/state.py's
    def _get_fmu_state(self) -> Dict[str, Any]:
        try:
            return fmu_state.capture(self)
        except Exception:  # noqa: BLE001
            self.log(f"{self.fmi_calls['get_state']} failed: {_describe()}", Fmi2Status.error)
            return {"invalid": True}

    def _set_fmu_state(self, state: Dict[str, Any]):
        try:
            fmu_state.restore(self, state)
        except Exception:  # noqa: BLE001
            self.log(f"{self.fmi_calls['set_state']} failed: {_describe()}", Fmi2Status.error)

    _fmu_state_to_bytes = staticmethod(fmu_state.to_bytes)
    _fmu_state_from_bytes = staticmethod(fmu_state.from_bytes)

    # -------------------------------------------------------------- modelDescription.xml
    def to_xml(self, model_options: Dict[str, str] = dict()) -> Element:
        """Complete modelDescription: units, min/max, causality/variability/initial from the table,
        ModelStructure with Outputs / InitialUnknowns and dependencies, DefaultExperiment.
        (pythonfmu's FmuBuilder writes what this returns; ftmanip.build.fmu adds the FMU options.)"""
        return model_description.from_table(super().to_xml(model_options), self._spec)


def _describe() -> str:
    """The exception being handled in one line: type, message and the innermost frame."""
    exc = sys.exc_info()[1]
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" ({os.path.basename(tb[-1].filename)}:{tb[-1].lineno} in {tb[-1].name})" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _enum(kind: str, name: str):
    from pythonfmu import enums
    return getattr(getattr(enums, kind), name)
