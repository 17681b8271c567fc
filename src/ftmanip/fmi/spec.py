"""The per-class view of a slave's table: everything FtSlave derives from ``VARIABLES`` and the
dependency declarations, computed once per slave class (``FtSlave.spec()``)."""
from __future__ import annotations

from operator import itemgetter
from types import SimpleNamespace
from typing import Any, Dict, List, Sequence

from ftmanip.fmi import spans
from ftmanip.fmi.variables import TYPES, Var

__all__ = ["Spec"]


def _basename(name: str) -> str:
    return name.split("[", 1)[0].replace(".", "_")


class Spec:
    """Precomputed view of the table of one slave class.

    Parameters
    ----------
    cls : type
        The FtSlave subclass: its ``VARIABLES`` (nested lists allowed), ``FEEDTHROUGH``,
        ``LAZY_OUTPUTS`` and ``INITIAL_DEPENDENCIES``. ValueError if they are inconsistent.
    """

    def __init__(self, cls):
        rows: List[Var] = []

        def flat(items):
            for it in items:
                if isinstance(it, Var):
                    rows.append(it.resolved())
                else:
                    flat(it)

        flat(cls.VARIABLES)
        self.rows = rows
        self.index = {r.name: i for i, r in enumerate(rows)}
        if len(self.index) != len(rows):
            raise ValueError(f"{cls.__name__}: duplicate variable names")
        self.starts = [r.start if r.start is not None else (0.0 if r.type == "Real" else
                       0 if r.type == "Integer" else False if r.type == "Boolean" else "")
                       for r in rows]
        by_type = {t: frozenset(i for i, r in enumerate(rows) if r.type == t) for t in TYPES}
        self.by_type = by_type
        settable0 = frozenset(i for i, r in enumerate(rows)
                              if r.causality == "input" or
                              (r.causality == "parameter" and r.variability == "fixed"))
        inputs = frozenset(i for i, r in enumerate(rows) if r.causality == "input")
        # settable[type][phase]: phase 0 instantiated, 1 initialization, 2 stepping
        self.settable = {t: (by_type[t] & settable0, by_type[t] & settable0, by_type[t] & inputs)
                         for t in TYPES}
        real = by_type["Real"]
        self.real_inputs = [i for i in sorted(real) if rows[i].causality == "input"]
        self.real_checked = [i for i in sorted(real) if rows[i].causality in ("output", "local")]
        self.parameters = [i for i, r in enumerate(rows) if r.causality == "parameter"]
        # namespace of value references: VR.m -> 0, VR.y -> [vr of y[1], vr of y[2]]
        ns: Dict[str, Any] = {}
        for i, r in enumerate(rows):
            if r.name.endswith("]") and "[" in r.name:
                ns.setdefault(_basename(r.name), []).append(i)
            else:
                ns[_basename(r.name)] = i
        self.VR = SimpleNamespace(**ns)
        self.feedthrough = {k: list(v) for k, v in getattr(cls, "FEEDTHROUGH", {}).items()}
        for o, ins in self.feedthrough.items():
            if o not in self.index or rows[self.index[o]].causality != "output":
                raise ValueError(f"{cls.__name__}.FEEDTHROUGH: {o!r} is not an output")
            for n in ins:
                if n not in self.index or rows[self.index[n]].causality != "input":
                    raise ValueError(f"{cls.__name__}.FEEDTHROUGH[{o!r}]: {n!r} is not an input")
        self.initial_deps = {k: list(v) for k, v in getattr(cls, "INITIAL_DEPENDENCIES", {}).items()}
        # outputs compute_outputs() refreshes: the feedthrough ones and the declared lazy ones
        lazy = list(getattr(cls, "LAZY_OUTPUTS", ()))
        for n in lazy:
            if n not in self.index or rows[self.index[n]].causality != "output":
                raise ValueError(f"{cls.__name__}.LAZY_OUTPUTS: {n!r} is not an output")
        self.refreshed = frozenset(self.index[n] for n in [*self.feedthrough, *lazy])
        self.lazy = frozenset(self.index[n] for n in lazy)
        # for the status shim's fast path (spans.py)
        self.spans: Dict[int, int] = {}  # spans.flags cache: lo << 32 | hi -> flags
        self.direct = spans.direct_masks(self)
        # finiteness checks where values are made: doStep checks what step() writes (the outputs
        # and locals not computed on read), a refresh what it computes
        self.step_checked = [i for i in self.real_checked if i not in self.refreshed]
        self.refresh_checked = [i for i in self.real_checked if i in self.refreshed and i not in self.lazy]
        self.lazy_checked = [i for i in self.real_checked if i in self.lazy]

    @staticmethod
    def getter(idx: Sequence[int]):
        """A function of the value list returning the values at ``idx`` as a tuple."""
        if not idx:
            return lambda v: ()
        if len(idx) == 1:
            g = itemgetter(idx[0])
            return lambda v: (g(v),)
        return itemgetter(*idx)
