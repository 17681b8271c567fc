"""The FMI 3.0 edition of an FtSlave: its variables as FMI 3.0 declares them (joint vectors as
arrays) and :class:`Instance`, what the FMI 3.0 front end (``_shim/fmi3_*.c``) drives.

The front end implements the FMI 3.0 C API itself (no pythonfmu3): it starts Python as the FMI 2.0
status shim does, imports the FMU's slave module (``resources/<Name>.py``, the same guarded module
as in the FMI 2.0 edition) and calls :func:`instantiate`.  Each FMI 3.0 call then goes to the SAME
FtSlave methods the FMI 2.0 edition runs (``get_real``, ``set_real``, ``do_step``, the FMU state
...), with the array value references expanded into the FMI 2.0 rows they stand for: one set of
semantics, one set of checks and messages, bit-identical results.

Value references: an FMI 3.0 variable (scalar or array) has the value reference of its first row
in the FMI 2.0 table, so its elements are rows ``vr .. vr + size - 1`` of ``FtSlave.values``; the
independent variable ``time`` gets ``len(rows)``.

The contract with the front end, version :data:`FMI3_CONTRACT` (compiled into it; a mismatch
fails fmi3Instantiate... with one line logged):

1. ``instantiate(module, instance_name, resources)`` -> (Instance, None), or (None, why).
2. The Instance has ``values`` (the slave's value list, never rebound), ``direct`` (the slave's
   ``direct_masks`` bytes: 2 n, read then write masks per row, as in the FMI 2.0 shim's contract,
   ftmanip.fmi.handover), ``sizes`` (bytes of n + 1: the number of elements of the Float64
   variable starting at each row, 0 elsewhere; the last for ``time``), ``has_computed_outputs``,
   ``slave`` (its ``outputs_stale`` is set to True after a direct store when has_computed_outputs),
   ``queue`` (the slave's log queue, messages with ``status``, ``category``, ``msg``), ``step``
   (the slave's bound ``do_step``) and the methods below; none raises.  A request for Float64
   variables that lie one after the other in the table goes to the slave's ``get_span`` /
   ``set_span`` (ftmanip.fmi.handover's contract), any other to ``get_float64`` / ``set_float64``.
3. ``drain()`` -> list of (status, category, message), and the queue emptied.  The messages name
   the FMI 3.0 functions: the Instance gives its slave ``fmi_calls = FMI3_CALLS``
   (:mod:`ftmanip.fmi.slave`, beside the FMI 2.0 names), so the slave words them for FMI 3.0.
"""
from __future__ import annotations

from typing import Dict, List, Optional

from ftmanip.core import names
from ftmanip.fmi import state as fmu_state

__all__ = ["FMI3_CONTRACT", "Array", "arrays", "instantiate", "Instance", "FMI3_TYPES"]

FMI3_CONTRACT = 1

# FtSlave row types as FMI 3.0 types
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


class Array:
    """One FMI 3.0 variable over rows ``vr .. vr + size - 1`` of the table (``size`` 1: a scalar)."""

    __slots__ = ("name", "vr", "size", "rows")

    def __init__(self, name: str, vr: int, rows: list):
        self.name, self.vr, self.size, self.rows = name, vr, len(rows), rows

    @property
    def is_array(self) -> bool:
        return self.rows[0].name != self.name


def arrays(spec, kind=None) -> List[Array]:
    """The FMI 3.0 variables of a slave's table.  With the slave's component kind
    (ftmanip.models.kind.Kind, ``KindSlave.KIND``), each signal of size n is an array of dimension n over
    the rows the FMI 2.0 edition expands it into (a signal of size 0 a scalar); the other rows (the
    parameters; every row of a slave without a kind) by their names: each run ``name[1] .. name[n]``
    of consecutive rows of one causality, type and variability (a vector parameter, expanded the
    same way) is an array of dimension n, any other row a scalar."""
    out: List[Array] = []
    rows = spec.rows
    taken = set()
    if kind is not None:
        for sig in kind.connectors:
            idx = [spec.index[n] for n in names.elements(sig.name, sig.size)]
            if idx != list(range(idx[0], idx[0] + len(idx))):
                raise ValueError(f"signal {sig.name}: its rows are not consecutive")
            out.append(Array(sig.name, idx[0], [rows[i] for i in idx]))
            taken.update(idx)
    i = 0
    while i < len(rows):
        if i in taken:
            i += 1
            continue
        base, idx = names.split(rows[i].name)
        j = i + 1
        if idx == 1:
            r0 = rows[i]
            while (j < len(rows) and j not in taken and names.split(rows[j].name) == (base, j - i + 1)
                   and (rows[j].causality, rows[j].type, rows[j].variability) == (r0.causality, r0.type,
                                                                                  r0.variability)):
                j += 1
            out.append(Array(base, i, rows[i:j]))
        else:
            out.append(Array(rows[i].name, i, [rows[i]]))
        i = j
    return sorted(out, key=lambda a: a.vr)


def instantiate(module, instance_name: str, resources: str):
    """The Instance of the slave class of ``module`` (the FMU's slave module), or (None, why)."""
    try:
        name = getattr(module, "_FTMANIP_SLAVE_NAME", None)
        cls = getattr(module, name, None) if name else None
        if cls is None:
            return None, f"{getattr(module, '__name__', module)} defines no ftmanip slave class"
        return Instance(cls, instance_name, resources), None
    except Exception as exc:  # noqa: BLE001 - the front end logs it with fmi3Fatal
        return None, f"{type(exc).__name__}: {exc}"


class Instance:
    """An FtSlave behind the FMI 3.0 API (see the module docstring)."""

    def __init__(self, cls, instance_name: str, resources: str):
        from ftmanip.fmi import handover

        self._cls, self._name, self._resources = cls, instance_name, resources
        self._new()
        handover.take_pending()  # the FMI 2.0 shim's hand-over: nobody else takes it here

    def _new(self):
        from ftmanip.fmi import handover
        from ftmanip.fmi.slave import FMI3_CALLS

        slave = self._cls(instance_name=self._name, resources=self._resources, visible=False)
        handover.take_pending()
        slave.fmi_calls = FMI3_CALLS  # its messages name the FMI 3.0 functions
        self.slave = slave
        spec = slave.spec()
        self._spec = spec
        self.values = slave.values
        self.direct = slave.direct_masks
        self.has_computed_outputs = slave.has_computed_outputs
        self.queue = slave.log_queue
        self.step = slave.do_step
        self.arrays = arrays(spec, getattr(self._cls, "KIND", None))
        n = len(spec.rows)
        self.time_vr = n
        sizes = bytearray(n + 1)
        self._by_vr: Dict[int, Array] = {}
        for a in self.arrays:
            self._by_vr[a.vr] = a
            if a.rows[0].type == "Real":
                sizes[a.vr] = a.size
        sizes[n] = 1
        self.sizes = bytes(sizes)

    # --------------------------------------------------------------------------- messages
    def drain(self) -> list:
        q = self.queue
        out = [(int(m.status), m.category, m.msg) for m in q]
        del q[:]
        return out

    def _error(self, msg: str):
        from pythonfmu.enums import Fmi2Status

        self.slave.log(msg, Fmi2Status.error)

    # ------------------------------------------------------------------------ life cycle
    def enter_initialization_mode(self, tolerance, start: float, stop) -> None:
        self.slave.setup_experiment(start, stop, tolerance)
        self.slave.enter_initialization_mode()

    def exit_initialization_mode(self) -> None:
        self.slave.exit_initialization_mode()

    def terminate(self) -> None:
        self.slave.terminate()

    def reset(self) -> None:
        """A fresh slave, as after instantiation (the front end re-reads every attribute)."""
        q = self.queue
        try:
            self._new()
        except Exception as exc:  # noqa: BLE001
            from pythonfmu.logmsg import LogMsg
            from pythonfmu.enums import Fmi2Status

            q.append(LogMsg(Fmi2Status.error, "logStatusError", f"fmi3Reset failed: {type(exc).__name__}: {exc}"))
            return
        self.queue[:0] = q

    # ---------------------------------------------------------------------- get and set
    def _rows(self, call: str, vrs, kind: str, n_values: int):
        """The table rows of ``vrs`` (FMI 3.0 value references of variables of ``kind``), or None
        after logging why not."""
        rows: List[int] = []
        for vr in vrs:
            a = self._by_vr.get(vr)
            if a is None or a.rows[0].type != kind:
                if vr == self.time_vr and kind == "Real":
                    rows.append(-1)
                    continue
                what = ("is unknown" if a is None else
                        f"is {a.name}, of type {FMI3_TYPES[a.rows[0].type]}")
                self._error(f"{call}: value reference {vr} {what}: "
                            f"{call} takes the {FMI3_TYPES[kind]} variables of this FMU")
                return None
            rows.extend(range(a.vr, a.vr + a.size))
        if len(rows) != n_values:
            self._error(f"{call}: nValues = {n_values} does not match the {len(rows)} elements of the "
                        f"{len(vrs)} variable(s) given")
            return None
        return rows

    def get_float64(self, vrs, n_values: int):
        rows = self._rows("fmi3GetFloat64", vrs, "Real", n_values)
        if rows is None:
            return None
        if -1 in rows:  # time
            t = self.slave.time
            rest = [r for r in rows if r >= 0]
            got = iter(self.slave.get_real(rest) if rest else [])
            return [t if r < 0 else next(got) for r in rows]
        return self.slave.get_real(rows)

    def set_float64(self, vrs, values) -> None:
        rows = self._rows("fmi3SetFloat64", vrs, "Real", len(values))
        if rows is not None:
            if -1 in rows:
                self._error("fmi3SetFloat64: time (the independent variable) cannot be set")
                return
            self.slave.set_real(rows, list(values))

    _GETTERS = {"Integer": "get_integer", "Boolean": "get_boolean", "String": "get_string"}
    _SETTERS = {"Integer": "set_integer", "Boolean": "set_boolean", "String": "set_string"}

    def get_typed(self, kind: str, vrs, n_values: int):
        rows = self._rows(f"fmi3Get{FMI3_TYPES[kind]}", vrs, kind, n_values)
        return None if rows is None else getattr(self.slave, self._GETTERS[kind])(rows)

    def set_typed(self, kind: str, vrs, values) -> None:
        rows = self._rows(f"fmi3Set{FMI3_TYPES[kind]}", vrs, kind, len(values))
        if rows is not None:
            getattr(self.slave, self._SETTERS[kind])(rows, list(values))

    # ------------------------------------------------------------------------- FMU state
    def get_state(self):
        return self.slave._get_fmu_state()

    def set_state(self, st) -> None:
        self.slave._set_fmu_state(st)

    def serialize(self, st) -> Optional[bytes]:
        try:
            return fmu_state.to_bytes(st)
        except Exception as exc:  # noqa: BLE001
            self._error(f"fmi3SerializeFMUState failed: {type(exc).__name__}: {exc}")
            return None

    def deserialize(self, data: bytes):
        try:
            return fmu_state.from_bytes(bytes(data))
        except Exception as exc:  # noqa: BLE001
            self._error(f"fmi3DeserializeFMUState failed: {type(exc).__name__}: {exc}")
            return None

