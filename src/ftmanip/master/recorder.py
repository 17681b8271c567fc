"""Result observers: what the master records, decoupled from how it steps."""

from __future__ import annotations

import ctypes

from ftmanip.core.names import columns
from ftmanip.core.results import Recorder


class OutputRecorder:
    """Records every Real output of every component as ``component.variable`` every ``every``-th
    communication point (rows preallocated, written once at the end)."""

    def __init__(self, slaves: dict, n_rows: int, every: int = 1):
        self.every = every
        self._sources = [(s.out, len(s.outputs)) for s in slaves.values()]
        self._rec = Recorder(n_rows, columns((name, s.outputs) for name, s in slaves.items()))

    def observe(self, k: int, t: float):
        """Record the row of communication point k (the caller reads every output first)."""
        row = []
        for arr, n in self._sources:
            row.extend(arr[:n])
        self._rec.record(t, row)

    # for the C kernel (algorithm.py), which writes the rows itself
    @property
    def n(self) -> int:
        """Rows recorded so far."""
        return self._rec.n

    @n.setter
    def n(self, value: int):
        self._rec.n = value

    def buffer(self):
        """(address of the row buffer, values per row, capacity in rows); C-contiguous float64."""
        data = self._rec.data
        return data.ctypes.data, data.shape[1], data.shape[0]

    def copy_plan(self):
        """What a row is made of: (source output array, byte offset in the row, bytes); the time
        goes first."""
        size = ctypes.sizeof(ctypes.c_double)
        plan, col = [], 1
        for arr, n in self._sources:
            if n:
                plan.append((arr, col * size, n * size))
            col += n
        return plan

    def result(self):
        return self._rec.result()
