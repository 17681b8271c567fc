"""Results: the recorder shared by ``ftmanip in-process`` and ``ftmanip run``, the one rule for
their columns, and CSV files.

A row at time t holds every signal at t, in columns ``component.variable[j]``; ``controller.u``
is the command applied from t on.  The columns: ftmanip.core.names.columns.
"""

from __future__ import annotations

import numpy as np

from ftmanip.core import names

class Recorder:
    """Preallocated rows, written once at the end (fmpy's CSV writer)."""

    def __init__(self, n_rows: int, columns):
        self.columns = tuple(columns)
        self.data = np.empty((n_rows, 1 + len(self.columns)))
        self.n = 0

    def record(self, t: float, values):
        row = self.data[self.n]
        row[0] = t
        row[1:] = values
        self.n += 1

    def result(self) -> np.ndarray:
        """The rows so far as a structured array with a ``time`` field."""
        dtype = [("time", np.float64)] + [(c, np.float64) for c in self.columns]
        out = np.empty(self.n, dtype=dtype)
        for i, name in enumerate(out.dtype.names):
            out[name] = self.data[: self.n, i]
        return out


def write_csv(path, result: np.ndarray, commit=None):
    """Write ``result`` with fmpy's CSV writer, atomically (:func:`ftmanip.core.files.atomic_path`, which
    takes ``commit``): an interrupted or failed write leaves any previous file at ``path`` intact."""
    from fmpy.util import write_csv as _write

    from ftmanip.core.files import atomic_path

    with atomic_path(path, commit=commit) as tmp:
        _write(str(tmp), result)


def read_csv(path) -> np.ndarray:
    from fmpy.util import read_csv as _read

    return _read(str(path))


def vector(result: np.ndarray, name: str) -> np.ndarray:
    """(n, 3) array of ``name[1..3]``, e.g. ``vector(r, "plant.x")``."""
    return np.column_stack([result[e] for e in names.elements(name)])
