"""FMU state of an FtSlave as JSON: what fmi2GetFMUstate saves, fmi2SetFMUstate restores and
fmi2(De)SerializeFMUstate turns into bytes and back.

A state is ``{"values", "phase", "time", "internal"}``: the value list, the life-cycle phase, the
time and the model's own ``get_internal_state()``; ``{"invalid": True}`` stands for one that could
not be made or read. FtSlave's methods of the same names call these and log what fails.
"""
from __future__ import annotations

import copy
import json
from typing import Any, Dict

__all__ = ["capture", "check", "restore", "to_bytes", "from_bytes"]


def capture(slave) -> Dict[str, Any]:
    """The state of ``slave``, as fresh objects."""
    st = {"values": slave.values, "phase": slave._phase, "time": slave._time,
          "internal": slave.get_internal_state()}
    # JSON round trip: deep copy, and a state restored in memory is exactly the state that
    # would be restored after serialization (floats round-trip bit-exactly through repr).
    return json.loads(json.dumps(st))


_PYTYPES = {"Real": (float, int), "Integer": (int,), "Boolean": (bool,), "String": (str,)}


def check(slave, state) -> None:
    """Raise ValueError, naming what is wrong, unless ``state`` is one ``slave`` can take: a state of
    this model (as many values as variables, each of its variable's type), a known phase, a finite
    time."""
    import math

    if not isinstance(state, dict) or state.get("invalid"):
        raise ValueError("FMU state is invalid (not made by this FMU, or unreadable)")
    values = state.get("values")
    rows = slave._spec.rows
    if not isinstance(values, list) or len(values) != len(rows):
        raise ValueError("FMU state belongs to another model (its values do not match this FMU's variables)")
    for r, v in zip(rows, values):
        ok = isinstance(v, _PYTYPES[r.type]) and not (r.type in ("Real", "Integer") and isinstance(v, bool))
        if not ok:
            raise ValueError(f"FMU state: {r.name} = {v!r} is not a {r.type}")
    phase, t = state.get("phase"), state.get("time")
    if isinstance(phase, bool) or phase not in range(len(slave._PHASE_NAMES)):
        raise ValueError(f"FMU state: phase {phase!r} is not one of 0 to {len(slave._PHASE_NAMES) - 1}")
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
        raise ValueError(f"FMU state: time {t!r} is not a finite number")
    if "internal" not in state:
        raise ValueError("FMU state has no model state")


def restore(slave, state: Dict[str, Any]) -> None:
    """Put ``slave`` back into ``state``, or, if the state does not fit (``check``) or the model
    refuses it (``setup`` on its parameters, ``set_internal_state``), leave it exactly as it was and
    raise."""
    check(slave, state)
    before = capture(slave) if slave._set_up else None
    attrs = dict(getattr(slave, "__dict__", {}))  # the model objects of the script (setup replaces them)
    old = (list(slave.values), slave._phase, slave._time, slave._set_up, slave.outputs_stale, slave._unchecked)
    try:
        saved = state["values"]
        rebuild = state["phase"] >= 2 and (
            not slave._set_up or any(slave.values[i] != saved[i] for i in slave._spec.parameters))
        slave.values[:] = saved  # in place: the status shim holds this very list
        slave._phase = state["phase"]
        slave._time = float(state["time"])
        if rebuild:
            # restoring into an instance that was never initialised (e.g. a fresh instance after
            # fmi2DeSerializeFMUstate) or was set up with other parameters: build the model
            # from the saved parameters first
            slave.setup()
            slave._set_up = True
            slave.values[:] = state["values"]
        slave.outputs_stale = slave.has_computed_outputs
        slave._unchecked = True
        slave.set_internal_state(copy.deepcopy(state["internal"]))
    except BaseException:
        if hasattr(slave, "__dict__"):
            slave.__dict__.clear()
            slave.__dict__.update(attrs)
        slave.values[:] = old[0]
        slave._phase, slave._time, slave._set_up, slave.outputs_stale, slave._unchecked = old[1:]
        if before is not None:
            slave.set_internal_state(copy.deepcopy(before["internal"]))
        raise


def to_bytes(state: Dict[str, Any]) -> bytes:
    return json.dumps(state, allow_nan=True).encode("utf-8")


def from_bytes(data: bytes) -> Dict[str, Any]:
    """The state serialized in ``data``, or an invalid one."""
    try:
        return json.loads(data.decode("utf-8"))
    except Exception:  # noqa: BLE001
        return {"invalid": True}
