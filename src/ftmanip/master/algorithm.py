"""The stepping algorithm: fixed communication step, Gauss-Seidel (from the FMUs' declared direct
feedthrough) or Jacobi, over FMI 2.0 and FMI 3.0 co-simulation slaves (adapters: the fmpy FMU
instances behind one interface, the versions mixed in one system).

Per communication point t_k (Gauss-Seidel): in dependency order, every component gets the inputs
whose sources are already at t_k and its outputs are read (the controller's u(t_k) is computed from
x(t_k)); then the remaining inputs are set (the plant's u(t_k)) and every component steps over
[t_k, t_k + h].  Jacobi: all outputs are read, all inputs set, all step (one-step delay through
direct feedthrough).

The hot path calls the FMUs' functions directly (the adapters' raw functions) with value-reference
and value arrays built once, and checks the status itself (fmpy's wrappers allocate arrays on
every call).  The points run as programs of FMI calls and copies in C (kernel.py: one program for
recorded points, one for the others) when a C compiler is there, else the same calls from Python.
"""

from __future__ import annotations

import ctypes
from ctypes import byref

from ftmanip.core import graph
from ftmanip.master import kernel
from ftmanip.master.adapters import Slave
from ftmanip.master.system import System

_memmove = ctypes.memmove
_NO_STOP = ctypes.c_int(0)  # never set

GAUSS_SEIDEL = "gauss-seidel"
JACOBI = "jacobi"
ALGORITHMS = (GAUSS_SEIDEL, JACOBI)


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
            st = slave.raw_set(slave.instance_p, self.vr, self.nvr, self.values, self.n)
        else:
            st = slave.raw_set(slave.instance_p, self.vr, self.n, self.values)
        if st > 1:
            slave.check(st, slave.SET, t)


def dependency_order(system: System) -> list[str]:
    """Components ordered so that every direct-feedthrough input's source comes first (Kahn's
    algorithm, stable in SSD order: ftmanip.graph).  Raises ValueError on an algebraic loop."""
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
            ops.append(Op(kernel.OP_SET_F64 if sl.fmi3 else kernel.OP_SET_REAL, fn(sl.raw_set), sl.instance,
                          ctypes.addressof(g.vr), g.n.value, ctypes.addressof(g.values), None, g.nvr.value))
            calls.append((sl, sl.SET))

        for sl, g in zip(self._ordered, self.early):
            if g is not None:
                group_ops(g)
            n = (sl.size_all if full else sl.size_connected).value
            if n:
                nvr = (sl.nvr_all if full else sl.nvr_connected).value if sl.fmi3 else 0
                ops.append(Op(kernel.OP_GET_F64 if sl.fmi3 else kernel.OP_GET_REAL, fn(sl.raw_get), sl.instance,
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
            ops.append(Op(kernel.OP_DO_STEP3 if sl.fmi3 else kernel.OP_DO_STEP, fn(sl.raw_step), sl.instance, None, 0,
                          None, None, 0))
            calls.append((sl, sl.STEP))
        return (Op * len(ops))(*ops), calls

    def run(self, k_begin: int, k_end: int, t0: float, h: float, every: int, observer, stop=None) -> int:
        """Points k_begin .. k_end - 1 at t = t0 + k h, each followed by step(t, h): every
        ``every``-th point (k % every == 0) makes all outputs consistent and is recorded by
        ``observer`` (an OutputRecorder), the others only the connected ones.  ``stop``, a
        ctypes.c_int (ftmanip.interrupt.Deferred.flag), is read before every point: set, the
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
