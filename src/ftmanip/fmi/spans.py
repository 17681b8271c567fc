"""Spans for the status shim's fast path (C): what it may do with the slave's value list.

Two things, both derived once per slave class from its table (:class:`~ftmanip.fmi.spec.Spec`):

* the direct masks (``Spec.direct``, handed to the shim as ``FtSlave.direct_masks``): the Reals the
  shim may read from and write into ``FtSlave.values`` itself, without calling Python;
* the flags of a block of consecutive value references lo .. hi - 1 (:func:`flags`), which tell
  ``FtSlave.get_span`` / ``set_span`` whether the block can move as one slice.
"""
from __future__ import annotations

__all__ = ["REFRESHED", "LAZY", "REAL", "SETTABLE", "direct_masks", "flags"]

# span flags: the span holds a refreshed output, a lazy output; it is all Real; all settable in
# phase 0, 1, 2 (instantiated, initialization, stepping)
REFRESHED, LAZY, REAL = 1, 2, 4
SETTABLE = (8, 16, 32)


def direct_masks(spec) -> bytes:
    """The shim's masks: 1 byte per value reference for the Reals getReal hands out as they are
    (nothing computed on read), then 1 byte per value reference for the Real inputs (settable in
    every state; set_real only marks the computed outputs stale)."""
    n = len(spec.rows)
    real = spec.by_type["Real"]
    inputs = frozenset(i for i, r in enumerate(spec.rows) if r.causality == "input")

    def mask(idx):  # bytes with 1 at the given value references
        return bytes(1 if i in idx else 0 for i in range(n))
    return mask(real - spec.refreshed) + mask(real & inputs)


def flags(spec, lo: int, hi: int) -> int:
    """What get_span / set_span need to know of the value references lo .. hi - 1.

    Bits as above; cached in ``spec.spans`` under ``lo << 32 | hi`` (valid spans only, so at most
    n^2 / 2 entries).
    """
    key = lo << 32 | hi
    f = spec.spans.get(key)
    if f is None:
        idx = range(lo, hi)
        f = ((REFRESHED if not spec.refreshed.isdisjoint(idx) else 0)
             | (LAZY if not spec.lazy.isdisjoint(idx) else 0))
        if 0 <= lo < hi <= len(spec.rows):
            f |= REAL if spec.by_type["Real"].issuperset(idx) else 0
            for bit, ok in zip(SETTABLE, spec.settable["Real"]):
                f |= bit if ok.issuperset(idx) else 0
            spec.spans[key] = f
    return f
