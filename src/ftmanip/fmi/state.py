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

__all__ = ["capture", "restore", "to_bytes", "from_bytes"]


def capture(slave) -> Dict[str, Any]:
    """The state of ``slave``, as fresh objects."""
    st = {"values": slave.values, "phase": slave._phase, "time": slave._time,
          "internal": slave.get_internal_state()}
    # JSON round trip: deep copy, and a state restored in memory is exactly the state that
    # would be restored after serialization (floats round-trip bit-exactly through repr).
    return json.loads(json.dumps(st))


def restore(slave, state: Dict[str, Any]) -> None:
    """Put ``slave`` back into ``state``; raises if the state does not fit."""
    if state.get("invalid") or len(state["values"]) != len(slave.values):
        raise ValueError("FMU state is invalid or belongs to another model")
    saved = state["values"]
    rebuild = state["phase"] >= 2 and (
        not slave._set_up or any(slave.values[i] != saved[i] for i in slave._spec.parameters))
    slave.values[:] = saved  # in place: the status shim holds this very list
    slave._phase = state["phase"]
    slave._time = state["time"]
    if rebuild:
        # restoring into an instance that was never initialised (e.g. a fresh instance after
        # fmi2DeSerializeFMUstate) or was set up with other parameters: build the model
        # from the saved parameters first
        slave.setup()
        slave._set_up = True
        slave.values[:] = state["values"]
    slave._dirty = slave._has_ft
    slave._unchecked = True
    slave.set_internal_state(copy.deepcopy(state["internal"]))


def to_bytes(state: Dict[str, Any]) -> bytes:
    return json.dumps(state, allow_nan=True).encode("utf-8")


def from_bytes(data: bytes) -> Dict[str, Any]:
    """The state serialized in ``data``, or an invalid one."""
    try:
        return json.loads(data.decode("utf-8"))
    except Exception:  # noqa: BLE001
        return {"invalid": True}
