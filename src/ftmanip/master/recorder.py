"""Result observers: what the master records, decoupled from how it steps."""

from __future__ import annotations

from ..results import Recorder


class OutputRecorder:
    """Records every Real output of every component as ``component.variable`` every ``every``-th
    communication point (rows preallocated, written once at the end)."""

    def __init__(self, slaves: dict, n_rows: int, every: int = 1):
        self.every = every
        self._sources = [(s.out, len(s.outputs)) for s in slaves.values()]
        columns = [f"{name}.{v}" for name, s in slaves.items() for v in s.outputs]
        self._rec = Recorder(n_rows, columns)

    def observe(self, k: int, t: float):
        """Record the row of communication point k (the caller reads every output first)."""
        row = []
        for arr, n in self._sources:
            row.extend(arr[:n])
        self._rec.record(t, row)

    def result(self):
        return self._rec.result()
