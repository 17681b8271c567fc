"""The FMI 3.0 adapter: an array variable is read and set whole (FMI 3.0 has no access to one
element) and its elements are outputs, columns and connection ends of their own (``x[1]``, ...);
the Float64 calls take the value count after the arrays, fmi3DoStep reports its flags, and the
parameters are set by FMI 3.0 type."""

from __future__ import annotations

import ctypes
from ctypes import byref

from fmpy.fmi3 import FMU3Slave

from ftmanip.core.names import recorded_order
from ftmanip.master.adapters.base import STATUS, FMUError, Slave

_double = ctypes.c_double


def _boolean(x):
    return x in (True, 1, "true", "1")


class Slave3(Slave):
    """One instantiated FMI 3.0 FMU (see :class:`Slave`); ``nvr_all`` / ``nvr_connected``
    (c_size_t) are the number of value references of all outputs / of the connected ones."""

    FMU = FMU3Slave
    GET, SET, STEP, INSTANTIATE = "fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep", "fmi3InstantiateCoSimulation"
    PLATFORM = "platform_tuple"
    fmi3 = True

    def instantiate(self, logging_on):
        log = self.log

        def log_message(env, status, category, message):
            label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
            log.append(f"[{label}] {message.decode('utf-8', 'replace') if message else ''}")

        self.fmu.instantiate(loggingOn=logging_on, logMessage=log_message)

    def layout(self, comp, connected):
        self._flags = [ctypes.c_bool() for _ in range(3)]
        self._last = ctypes.c_double()
        variables = comp.variables
        # the Float64 outputs (scalars and arrays), the arrays with a connected element first
        arrays = [v for v in variables.values() if v.causality == "output" and v.fmi_type == "Float64"
                  and v.index is None]
        elements = {a.vr: [e.name for e in variables.values() if e.vr == a.vr and (e.index is not None or
                                                                                    not a.is_array)]
                    for a in arrays}
        read = {a.vr for a in arrays if any(n in connected for n in elements[a.vr])}
        ordered = recorded_order(arrays, lambda a: a.vr in read)
        conn = [a for a in ordered if a.vr in read]
        self.outputs = [n for a in ordered for n in elements[a.vr]]
        self.n_connected = sum(len(elements[a.vr]) for a in conn)
        self.out_vr = (ctypes.c_uint * len(arrays))(*[a.vr for a in ordered])
        self.out = (ctypes.c_double * len(self.outputs))()
        self.size_all, self.size_connected = ctypes.c_size_t(len(self.outputs)), ctypes.c_size_t(self.n_connected)
        self.nvr_all, self.nvr_connected = ctypes.c_size_t(len(arrays)), ctypes.c_size_t(len(conn))

    def _whole(self, names):
        """The arrays (or scalars) holding ``names``: (vrs, their values with the start values
        where no name sets them, index of each name's value)."""
        variables = self.comp.variables
        vrs = sorted({variables[n].vr for n in names})
        by_vr = {}
        for v in variables.values():
            if v.vr in by_vr or v.vr not in vrs:
                continue
            by_vr[v.vr] = v if not v.is_array else None
        values, base = [], {}
        for vr in vrs:
            base[vr] = len(values)
            elems = ([by_vr[vr]] if by_vr[vr] is not None else
                     sorted((e for e in variables.values() if e.vr == vr and e.index is not None),
                            key=lambda e: e.index))
            values += [e.start for e in elems]
        where = [base[variables[n].vr] + (variables[n].index or 0) for n in names]
        return vrs, values, where

    def inputs(self, names):
        """(vr array, value array, index of each name's value) for setting ``names`` with one
        call: the whole arrays holding them, the other elements at their start values."""
        vrs, starts, where = self._whole(names)
        values = (ctypes.c_double * len(starts))(*[float(x) if x is not None else 0.0 for x in starts])
        return (ctypes.c_uint * len(vrs))(*vrs), values, where

    def initialize(self, start_time: float, stop_time: float | None):
        self._set_parameters()
        self.call("fmi3EnterInitializationMode", False, 0.0, start_time, stop_time is not None,
                  0.0 if stop_time is None else stop_time)
        self.call("fmi3ExitInitializationMode")

    def _set_parameters(self):
        variables = self.comp.variables
        by_type = {}
        for name in self.comp.parameters:
            by_type.setdefault(variables[name].fmi_type, []).append(name)
        for fmi_type, names in by_type.items():
            ctype = {"Float64": ctypes.c_double, "Int32": ctypes.c_int32, "Boolean": ctypes.c_bool}.get(fmi_type)
            if ctype is None:
                raise FMUError(self.name, f"fmi3Set{fmi_type}", 3, None,
                               [f"parameters of type {fmi_type} are not supported by this master"])
            vrs, values, where = self._whole(names)
            for n, i in zip(names, where):
                values[i] = self.comp.parameters[n][1]
            conv = float if fmi_type == "Float64" else int if fmi_type == "Int32" else _boolean
            vals = (ctype * len(values))(*[conv(x) for x in values])
            self.call(f"fmi3Set{fmi_type}", (ctypes.c_uint * len(vrs))(*vrs), len(vrs), vals, len(values))

    def read(self, t, full=True):
        n = self.size_all if full else self.size_connected
        if n.value:
            st = self.raw_get(self.instance_p, self.out_vr, self.nvr_all if full else self.nvr_connected, self.out, n)
            if st > 1:
                self.check(st, self.GET, t)

    def write(self, vr, values, t):
        self.check(self.raw_set(self.instance_p, vr, ctypes.c_size_t(len(vr)), values, ctypes.c_size_t(len(values))),
                   self.SET, t)

    def do_step(self, t, h):
        f = self._flags
        st = self.raw_step(self.instance_p, _double(t), _double(h), True, byref(f[0]), byref(f[1]), byref(f[2]),
                           byref(self._last))
        if st <= 1 and f[1].value:  # terminateSimulation: this master cannot go on
            self.log.append("[error] the FMU asked to terminate the simulation (fmi3DoStep terminateSimulation)")
            st = 3
        if st > 1:
            self.check(st, self.STEP, t)

    def teardown(self):
        dll, instance = self.fmu.dll, self.instance
        return (lambda: dll.fmi3Terminate(instance)), (lambda: dll.fmi3FreeInstance(instance))
