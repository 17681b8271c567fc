"""The FMI 2.0 adapter: instantiation with fmpy's callback structure and one process-wide logger,
the Real outputs as scalars, fmi2SetupExperiment and the FMI 2.0 call signatures."""

from __future__ import annotations

import ctypes
import itertools
from ctypes import byref

from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2Boolean, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Integer, fmi2Real)

from ftmanip.core.names import recorded_order
from ftmanip.master.adapters.base import STATUS, Slave

_double = ctypes.c_double

# fmpy's logger proxy keeps ONE Python logger for the whole process, so every slave uses the same
# function and is told apart by its componentEnvironment: the key of its log here
_LOGS: dict = {}
_KEYS = itertools.count(1)


def _log_message(env, instance, status, category, message):
    log = _LOGS.get(env)
    if log is not None:
        label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        log.append(f"[{label}] {message.decode('utf-8', 'replace') if message else ''}")


def _make_logger():
    return fmi2CallbackLoggerTYPE(_log_message)


_LOGGER = None


class Slave2(Slave):
    """One instantiated FMI 2.0 FMU (see :class:`Slave`)."""

    FMU = FMU2Slave
    GET, SET, STEP, INSTANTIATE = "fmi2GetReal", "fmi2SetReal", "fmi2DoStep", "fmi2Instantiate"
    PLATFORM = "platform"

    def load(self, comp):
        global _LOGGER
        if _LOGGER is None:
            _LOGGER = _make_logger()
        super().load(comp)
        key = next(_KEYS)
        _LOGS[key] = self.log
        self._key = key
        cb = fmi2CallbackFunctions()
        cb.logger = _LOGGER
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        cb.componentEnvironment = key
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(byref(cb))
        except Exception:  # noqa: BLE001 - messages then come unformatted
            pass
        self._callbacks = cb  # keep alive

    def instantiate(self, logging_on):
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)

    def layout(self, comp, connected):
        # all Real outputs, the connected ones first (read alone between recordings)
        reals = [v.name for v in comp.outputs if v.type == "Real"]
        self.outputs = recorded_order(reals, connected.__contains__)
        self.n_connected = sum(n in connected for n in reals)
        self.out_vr = (ctypes.c_uint * len(self.outputs))(*[comp.variables[n].vr for n in self.outputs])
        self.out = (ctypes.c_double * len(self.outputs))()
        self.size_all = ctypes.c_size_t(len(self.outputs))
        self.size_connected = ctypes.c_size_t(self.n_connected)

    def initialize(self, start_time: float, stop_time: float | None):
        self.call("fmi2SetupExperiment", 0, 0.0, start_time, stop_time is not None,
                  0.0 if stop_time is None else stop_time)
        self._set_parameters()
        self.call("fmi2EnterInitializationMode")
        self.call("fmi2ExitInitializationMode")

    def _set_parameters(self):
        by_type = {"Real": ([], []), "Integer": ([], []), "Boolean": ([], [])}
        for name, (typ, value) in self.comp.parameters.items():
            vrs, vals = by_type[typ]
            vrs.append(self.comp.variables[name].vr)
            vals.append(value)
        for typ, ctype in (("Real", fmi2Real), ("Integer", fmi2Integer), ("Boolean", fmi2Boolean)):
            vrs, vals = by_type[typ]
            if vrs:
                self.call(f"fmi2Set{typ}", (ctypes.c_uint * len(vrs))(*vrs), len(vrs), (ctype * len(vrs))(*vals))

    def read(self, t, full=True):
        n = self.size_all if full else self.size_connected
        if n.value:
            st = self.raw_get(self.instance_p, self.out_vr, n, self.out)
            if st > 1:
                self.check(st, self.GET, t)

    def inputs(self, names):
        """(vr array, value array, index of each name's value) for setting ``names`` with one call."""
        vr = (ctypes.c_uint * len(names))(*[self.comp.variables[n].vr for n in names])
        return vr, (ctypes.c_double * len(names))(), list(range(len(names)))

    def write(self, vr, values, t):
        self.check(self.raw_set(self.instance_p, vr, ctypes.c_size_t(len(vr)), values), self.SET, t)

    def do_step(self, t, h):
        st = self.raw_step(self.instance_p, _double(t), _double(h), 1)
        if st > 1:
            self.check(st, self.STEP, t)

    def teardown(self):
        fmu, instance = self.fmu, self.instance
        return (lambda: fmu.fmi2Terminate(instance)), fmu.freeInstance

    def free(self):
        super().free()
        _LOGS.pop(self._key, None)
