"""The stepping algorithm: fixed communication step, Gauss-Seidel (from the FMUs' declared direct
feedthrough) or Jacobi, over FMI 2.0 and FMI 3.0 co-simulation slaves loaded with fmpy (mixed in
one system: :func:`slave_for` picks :class:`Slave` or :class:`Slave3` by the model description).

Per communication point t_k (Gauss-Seidel): in dependency order, every component gets the inputs
whose sources are already at t_k and its outputs are read (the controller's u(t_k) is computed from
x(t_k)); then the remaining inputs are set (the plant's u(t_k)) and every component steps over
[t_k, t_k + h].  Jacobi: all outputs are read, all inputs set, all step (one-step delay through
direct feedthrough).

The hot path calls fmpy's loaded ctypes functions directly with value-reference and value arrays
built once, and checks the status itself (fmpy's wrappers allocate arrays on every call).  The
points run as programs of FMI calls and copies in C (kernel.py: one program for recorded points,
one for the others) when a C compiler is there, else the same calls from Python.
"""

from __future__ import annotations

import ctypes
import itertools
from ctypes import byref

from fmpy.fmi1 import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2Boolean, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Integer, fmi2Real)

from ftmanip.core import graph
from ftmanip.master import kernel
from ftmanip.master.system import Component, System

_memmove = ctypes.memmove
_NO_STOP = ctypes.c_int(0)  # never set
_double = ctypes.c_double

GAUSS_SEIDEL = "gauss-seidel"
JACOBI = "jacobi"
ALGORITHMS = (GAUSS_SEIDEL, JACOBI)
_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class FMUError(Exception):
    """An FMU call failed; the message names the time, the component, the call and its log."""

    def __init__(self, component: str, call: str, status: int, t: float | None, log):
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        when = "" if t is None else f" at t = {t:.6g} s"
        last = f": {log[-1]}" if log else ""
        super().__init__(f"{component}: {call}{when} returned {label}{last}")
        self.component, self.call, self.status, self.t, self.log = component, call, status, t, list(log)


_LOGS: dict = {}
_KEYS = itertools.count(1)


def _log_message(env, instance, status, category, message):
    log = _LOGS.get(env)
    if log is not None:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        log.append(f"[{label}] {message.decode('utf-8', 'replace') if message else ''}")


def _make_logger():
    return fmi2CallbackLoggerTYPE(_log_message)


_LOGGER = None


class Slave:
    """One instantiated FMI 2.0 FMU with pre-built arrays for its outputs and connected inputs."""

    GET, SET, STEP = "fmi2GetReal", "fmi2SetReal", "fmi2DoStep"

    def __init__(self, comp: Component, logging_on: bool = True, connected=()):
        global _LOGGER
        if _LOGGER is None:
            _LOGGER = _make_logger()
        self.name = comp.name
        self.comp = comp
        self.log: list[str] = []
        md = comp.model_description
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(comp.unzip_dir),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=comp.name)

        # fmpy's logger proxy keeps ONE Python logger for the whole process, so every slave uses
        # the same function and is told apart by its componentEnvironment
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
        try:
            self.fmu.instantiate(callbacks=cb, loggingOn=logging_on)
        except Exception:
            raise FMUError(self.name, "fmi2Instantiate", 4, None, self.log) from None
        self._c = self.fmu.component
        # the per-step calls go through the same functions without argtypes, with ctypes
        # arguments built by us: that skips ctypes' per-call conversion (0.5 us of 1.9 us per
        # getReal, measured)
        lib = ctypes.PyDLL(self._library_path(comp))  # the library fmpy loaded: dlopen returns its handle
        self._getReal, self._setReal, self._doStepRaw = lib.fmi2GetReal, lib.fmi2SetReal, lib.fmi2DoStep
        self._getReal.restype = self._setReal.restype = self._doStepRaw.restype = ctypes.c_int
        self._cp = ctypes.c_void_p(self._c)
        # outputs: all Real outputs, the connected ones first (read alone between recordings)
        reals = [v.name for v in comp.outputs if v.type == "Real"]
        self.outputs = [n for n in reals if n in connected] + [n for n in reals if n not in connected]
        self.n_connected = sum(n in connected for n in reals)
        self.out_vr = (ctypes.c_uint * len(self.outputs))(*[comp.variables[n].vr for n in self.outputs])
        self.out = (ctypes.c_double * len(self.outputs))()
        self._n_all = ctypes.c_size_t(len(self.outputs))
        self._n_conn = ctypes.c_size_t(self.n_connected)
        self.out_index = {n: i for i, n in enumerate(self.outputs)}
        self.dead = False

    @staticmethod
    def _library_path(comp) -> str:
        """The FMU's binary for this platform, where fmpy loads it from."""
        from fmpy import platform, sharedLibraryExtension

        md = comp.model_description
        return str(comp.unzip_dir / "binaries" / platform / (md.coSimulation.modelIdentifier + sharedLibraryExtension))

    def check(self, status, call, t=None):
        if status > 1:
            if status >= 4:
                self.dead = True  # fmi2Fatal: no further call is allowed (pythonfmu freed it)
            raise FMUError(self.name, call, status, t, self.log)

    def call(self, name, *args, t=None):
        """Call an fmi2 function through its loaded ctypes pointer; FMUError above warning."""
        self.check(getattr(self.fmu.dll, name)(self._c, *args), name, t)  # fmpy set its argtypes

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
        n = self._n_all if full else self._n_conn
        if n.value:
            st = self._getReal(self._cp, self.out_vr, n, self.out)
            if st > 1:
                self.check(st, self.GET, t)

    fmi3 = False

    def inputs(self, names):
        """(vr array, value array, index of each name's value) for setting ``names`` with one call."""
        vr = (ctypes.c_uint * len(names))(*[self.comp.variables[n].vr for n in names])
        return vr, (ctypes.c_double * len(names))(), list(range(len(names)))

    def write(self, vr, values, t):
        self.check(self._setReal(self._cp, vr, ctypes.c_size_t(len(vr)), values), self.SET, t)

    def do_step(self, t, h):
        st = self._doStepRaw(self._cp, _double(t), _double(h), 1)
        if st > 1:
            self.check(st, self.STEP, t)

    def free(self):
        if self.dead:
            _LOGS.pop(self._key, None)
            return
        fmu = self.fmu
        try:
            fmu.fmi2Terminate(self._c)
        except Exception:  # noqa: BLE001 - already in error; still free
            pass
        try:
            fmu.freeInstance()
        except Exception:  # noqa: BLE001
            pass
        _LOGS.pop(self._key, None)


class Slave3(Slave):
    """One instantiated FMI 3.0 FMU, the same interface as :class:`Slave` over scalars: an array
    variable is read and set whole (FMI 3.0 has no access to one element), its elements are
    columns and connection ends of their own (``x[1]``, ...)."""

    GET, SET, STEP = "fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep"
    fmi3 = True

    def __init__(self, comp: Component, logging_on: bool = True, connected=()):
        from fmpy.fmi3 import FMU3Slave

        self.name = comp.name
        self.comp = comp
        self.log: list[str] = []
        md = comp.model_description
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(comp.unzip_dir),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=comp.name)
        log = self.log

        def log_message(env, status, category, message):
            label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
            log.append(f"[{label}] {message.decode('utf-8', 'replace') if message else ''}")

        try:
            self.fmu.instantiate(loggingOn=logging_on, logMessage=log_message)
        except Exception:
            raise FMUError(self.name, "fmi3InstantiateCoSimulation", 4, None, self.log) from None
        self._c = self.fmu.component
        lib = ctypes.PyDLL(self._library_path(comp))
        self._getReal, self._setReal, self._doStepRaw = lib.fmi3GetFloat64, lib.fmi3SetFloat64, lib.fmi3DoStep
        self._getReal.restype = self._setReal.restype = self._doStepRaw.restype = ctypes.c_int
        self._cp = ctypes.c_void_p(self._c)
        self._flags = [ctypes.c_bool() for _ in range(3)]
        self._last = ctypes.c_double()
        variables = comp.variables
        # outputs: the Float64 outputs (scalars and arrays), the arrays with a connected element first
        arrays = [v for v in variables.values() if v.causality == "output" and v.fmi_type == "Float64"
                  and v.index is None]
        elements = {a.vr: [e.name for e in variables.values() if e.vr == a.vr and (e.index is not None or
                                                                                    not a.is_array)]
                    for a in arrays}
        conn = [a for a in arrays if any(n in connected for n in elements[a.vr])]
        rest = [a for a in arrays if a not in conn]
        self.outputs = [n for a in conn + rest for n in elements[a.vr]]
        self.n_connected = sum(len(elements[a.vr]) for a in conn)
        self.out_vr = (ctypes.c_uint * len(arrays))(*[a.vr for a in conn + rest])
        self.out = (ctypes.c_double * len(self.outputs))()
        self._n_all, self._n_conn = ctypes.c_size_t(len(self.outputs)), ctypes.c_size_t(self.n_connected)
        self._nvr_all, self._nvr_conn = ctypes.c_size_t(len(arrays)), ctypes.c_size_t(len(conn))
        self.out_index = {n: i for i, n in enumerate(self.outputs)}
        self.dead = False

    @staticmethod
    def _library_path(comp) -> str:
        from fmpy import platform_tuple, sharedLibraryExtension

        md = comp.model_description
        return str(comp.unzip_dir / "binaries" / platform_tuple / (md.coSimulation.modelIdentifier +
                                                                   sharedLibraryExtension))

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
        n = self._n_all if full else self._n_conn
        if n.value:
            st = self._getReal(self._cp, self.out_vr, self._nvr_all if full else self._nvr_conn, self.out, n)
            if st > 1:
                self.check(st, self.GET, t)

    def write(self, vr, values, t):
        self.check(self._setReal(self._cp, vr, ctypes.c_size_t(len(vr)), values, ctypes.c_size_t(len(values))),
                   self.SET, t)

    def do_step(self, t, h):
        f = self._flags
        st = self._doStepRaw(self._cp, _double(t), _double(h), True, byref(f[0]), byref(f[1]), byref(f[2]),
                             byref(self._last))
        if st <= 1 and f[1].value:  # terminateSimulation: this master cannot go on
            self.log.append("[error] the FMU asked to terminate the simulation (fmi3DoStep terminateSimulation)")
            st = 3
        if st > 1:
            self.check(st, self.STEP, t)

    def free(self):
        if not self.dead:
            for call in ("fmi3Terminate", "fmi3FreeInstance"):
                try:
                    getattr(self.fmu.dll, call)(self._c)
                except Exception:  # noqa: BLE001 - already in error; still free
                    pass
        _LOGS.pop(getattr(self, "_key", None), None)


def _boolean(x):
    return x in (True, 1, "true", "1")


def slave_for(comp: Component, logging_on: bool = True, connected=()) -> Slave:
    """The slave of ``comp``'s FMI version."""
    cls = Slave3 if comp.fmi_version.startswith("3.") else Slave
    return cls(comp, logging_on=logging_on, connected=connected)


class _InputGroup:
    """Inputs of one component set together: copied from the source output arrays in contiguous
    runs (one memmove each), then set with one call, in value-reference order (an FMU can take
    consecutive value references as one block)."""

    __slots__ = ("slave", "vr", "values", "runs", "n", "nvr")  # n (values), nvr (FMI 3.0 refs): c_size_t

    def __init__(self, slave: Slave, conns, slaves):
        self.slave = slave
        variables = slave.comp.variables
        conns = sorted(conns, key=lambda c: (variables[c.dst_var].vr, variables[c.dst_var].index or 0))
        self.vr, self.values, where = slave.inputs([c.dst_var for c in conns])
        self.n = ctypes.c_size_t(len(self.values))
        self.nvr = ctypes.c_size_t(len(self.vr))
        size = ctypes.sizeof(ctypes.c_double)
        runs = []  # [dst index, src array, src index, length]
        for i, c in zip(where, conns):
            src = slaves[c.src].out
            j = slaves[c.src].out_index[c.src_var]
            last = runs[-1] if runs else None
            if last and last[1] is src and last[0] + last[3] == i and last[2] + last[3] == j:
                last[3] += 1
            else:
                runs.append([i, src, j, 1])
        base = ctypes.addressof(self.values)
        self.runs = tuple((base + i * size, ctypes.addressof(src) + j * size, n * size) for i, src, j, n in runs)

    def apply(self, t):
        for dst, src, nbytes in self.runs:
            _memmove(dst, src, nbytes)
        slave = self.slave
        if slave.fmi3:
            st = slave._setReal(slave._cp, self.vr, self.nvr, self.values, self.n)
        else:
            st = slave._setReal(slave._cp, self.vr, self.n, self.values)
        if st > 1:
            slave.check(st, slave.SET, t)


def dependency_order(system: System) -> list[str]:
    """Components ordered so that every direct-feedthrough input's source comes first (Kahn's
    algorithm, stable in SSD order: ftmanip.core.graph).  Raises ValueError on an algebraic loop."""
    names = list(system.components)
    edges = []
    for c in system.connections:
        ft = system.components[c.dst].feedthrough
        if any(deps is None or c.dst_var in deps for deps in ft.values()):
            edges.append((c.src, c.dst))
    order, left = graph.dependency_order(names, edges)
    if left:
        loop = left
        undeclared = [n for n in loop if any(d is None for d in system.components[n].feedthrough.values())]
        why = (f"; {', '.join(undeclared)} declare(s) no output dependencies, which FMI 2.0 reads as every output "
               "depending on every input" if undeclared else "")
        raise ValueError(f"algebraic loop through direct feedthrough between {', '.join(loop)}{why}: run it with "
                         "--algorithm jacobi (the loop then has a one-step delay), or, if you know a component's "
                         "outputs do not depend on its inputs, declare it with --no-feedthrough COMPONENT")
    return order


class FixedStepAlgorithm:
    """Fixed-step master algorithm over the slaves of a system."""

    def __init__(self, system: System, slaves: dict, algorithm: str = GAUSS_SEIDEL):
        if algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm = {algorithm!r} is not allowed: must be one of {', '.join(ALGORITHMS)}")
        self.algorithm = algorithm
        self.slaves = slaves
        self.order = dependency_order(system) if algorithm == GAUSS_SEIDEL else list(system.components)
        pos = {n: i for i, n in enumerate(self.order)}
        self.early, self.late = [], []   # (per component in order) input groups
        for name in self.order:
            conns = [c for c in system.connections if c.dst == name]
            if algorithm == GAUSS_SEIDEL:
                e = [c for c in conns if pos[c.src] < pos[name]]
                l_ = [c for c in conns if pos[c.src] >= pos[name]]
            else:
                e, l_ = [], conns
            self.early.append(_InputGroup(slaves[name], e, slaves) if e else None)
            self.late.append(_InputGroup(slaves[name], l_, slaves) if l_ else None)
        self._ordered = [slaves[n] for n in self.order]
        self._late = [g for g in self.late if g is not None]
        self._kernel = kernel.load()  # None: no C compiler, or FTMANIP_MASTER_KERNEL=0
        if self._kernel is not None:
            self._plain, self._plain_calls = self._program(full=False)
            self._fail_k, self._fail_op, self._rows = ctypes.c_longlong(), ctypes.c_longlong(), ctypes.c_longlong()
            self._full_for, self._full = None, None  # the recorded points' program, for that observer

    def _program(self, full: bool, record=()):
        """One point of communicate(t, full), the observer's copy plan ``record`` ((source array,
        byte offset in the row, bytes), for points that are recorded) and step(t, h) as kernel
        ops, and for each op the (slave, call) it reports failures as."""
        ops, calls = [], []
        Op = kernel.Op

        def fn(f):
            return ctypes.cast(f, ctypes.c_void_p).value

        def group_ops(g):
            for dst, src, nbytes in g.runs:
                ops.append(Op(kernel.OP_COPY, None, None, None, nbytes, dst, src, 0))
                calls.append((g.slave, "copy"))
            sl = g.slave
            ops.append(Op(kernel.OP_SET_F64 if sl.fmi3 else kernel.OP_SET_REAL, fn(sl._setReal), sl._c,
                          ctypes.addressof(g.vr), g.n.value, ctypes.addressof(g.values), None, g.nvr.value))
            calls.append((sl, sl.SET))

        for sl, g in zip(self._ordered, self.early):
            if g is not None:
                group_ops(g)
            n = (sl._n_all if full else sl._n_conn).value
            if n:
                nvr = (sl._nvr_all if full else sl._nvr_conn).value if sl.fmi3 else 0
                ops.append(Op(kernel.OP_GET_F64 if sl.fmi3 else kernel.OP_GET_REAL, fn(sl._getReal), sl._c,
                              ctypes.addressof(sl.out_vr), n, ctypes.addressof(sl.out), None, nvr))
                calls.append((sl, sl.GET))
        for g in self._late:
            group_ops(g)
        if full:
            for src, offset, nbytes in record:
                ops.append(Op(kernel.OP_RECORD, None, None, None, nbytes, None, ctypes.addressof(src), offset))
                calls.append((None, "record"))
            ops.append(Op(kernel.OP_RECORD_TIME, None, None, None, 0, None, None, 0))
            calls.append((None, "record"))
        for sl in self._ordered:
            ops.append(Op(kernel.OP_DO_STEP3 if sl.fmi3 else kernel.OP_DO_STEP, fn(sl._doStepRaw), sl._c, None, 0,
                          None, None, 0))
            calls.append((sl, sl.STEP))
        return (Op * len(ops))(*ops), calls

    def run(self, k_begin: int, k_end: int, t0: float, h: float, every: int, observer, stop=None) -> int:
        """Points k_begin .. k_end - 1 at t = t0 + k h, each followed by step(t, h): every
        ``every``-th point (k % every == 0) makes all outputs consistent and is recorded by
        ``observer`` (an OutputRecorder), the others only the connected ones.  ``stop``, a
        ctypes.c_int (ftmanip.core.interrupt.Deferred.flag), is read before every point: set, the
        run ends there.  Returns the first point not run (k_end if all ran).  FMUError as from
        the FMI calls."""
        if k_end <= k_begin:
            return k_end
        stop = _NO_STOP if stop is None else stop
        if self._kernel is None:
            communicate, step, observe = self.communicate, self.step, observer.observe
            for k in range(k_begin, k_end):
                if stop.value:
                    return k
                t = t0 + k * h
                full = k % every == 0
                communicate(t, full)
                if full:
                    observe(k, t)
                step(t, h)
            return k_end
        if self._full_for is not observer:
            self._full_for, self._full = observer, self._program(full=True, record=observer.copy_plan())
        full, full_calls = self._full
        plain = self._plain
        buf, row_len, capacity = observer.buffer()
        self._rows.value = observer.n
        st = self._kernel.ftm_run(plain, len(plain), full, len(full), t0, h, k_begin, k_end, every,
                                  buf, row_len, capacity, byref(self._rows),
                                  byref(self._fail_k), byref(self._fail_op),
                                  byref(stop), kernel.CHECK_SIGNALS, kernel.CHECK_EVERY)
        observer.n = self._rows.value
        if st == kernel.STOPPED:
            return self._fail_k.value
        if st:
            i = self._fail_op.value
            slave, call = self._plain_calls[i] if i < len(plain) else full_calls[i - len(plain)]
            slave.check(st, call, t0 + self._fail_k.value * h)
        return k_end

    def communicate(self, t, full=True):
        """Make every output and input consistent at t (read outputs, set inputs); ``full``
        reads every output (for recording), otherwise only the connected ones."""
        for slave, group in zip(self._ordered, self.early):
            if group is not None:
                group.apply(t)
            slave.read(t, full)
        for group in self._late:
            group.apply(t)

    def step(self, t, h):
        for slave in self._ordered:
            slave.do_step(t, h)
