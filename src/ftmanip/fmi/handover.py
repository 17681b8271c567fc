"""Hand-over of new slaves to the status shim, and the contract between the two.

The slave that pythonfmu creates inside fmi2Instantiate / fmi2Reset is taken by the shim right
after, in the same thread, with :func:`take_pending` (``_shim/fmi2_fast_path.c``, ``ftm2_fast_attach``).

The native contract, version :data:`NATIVE_CONTRACT`, is everything the shim's C code relies on
in the Python slave, by public names only.  Change any of it and bump the number here and
``FTM_CONTRACT`` in ``_shim/shim.h``: the build compiles this number into the shim and stops if the
two differ; ``ftmanip.native.libraries`` refuses a library built for another number; the shim refuses a slave
stating another (fmi2Instantiate returns NULL, one line logged with fmi2Error).

1. ``ftmanip.fmi.handover.take_pending()`` returns the slave just created in this thread (once);
   the slave has ``instance_name`` (str) and ``native_contract`` (int).
2. ``get_real(vrs)`` -> list of floats, ``set_real(vrs, values)``, ``do_step(t, h)`` -> truth
   (False: discard), and optionally ``get_span(lo, hi)`` / ``set_span(lo, hi, values)`` for
   ``range(lo, hi)``; none of them raises (failures are logged messages).
3. ``log_queue``: a list of messages with ``status`` (int, an fmi2Status), ``category`` (str or
   None) and ``msg``; the shim forwards and then deletes them.
4. ``values``: the list of current values by value reference, never rebound; ``direct_masks``:
   bytes of 2 n (n = len(values)): [0, n) 1 where a Real can be read straight from ``values``,
   [n, 2n) 1 where a finite Real input can be stored straight into it; after such a store the
   shim sets ``outputs_stale`` to True when ``has_computed_outputs`` is true.

The contract's versions: docs/notes/fmi-glue.md.
"""
from __future__ import annotations

import threading
import weakref
from typing import Any, Dict

__all__ = ["NATIVE_CONTRACT", "register", "take_pending"]

NATIVE_CONTRACT = 2

# Keyed by the OS thread, not threading.local: in a non-Python host each call into Python gets a
# fresh Python thread state, and a threading.local lives in the thread state.
_PENDING: Dict[int, Any] = {}


def register(slave) -> None:
    """Leave ``slave`` for the shim to take in this thread."""
    _PENDING[threading.get_ident()] = weakref.ref(slave)  # weak: with the fast path off nobody takes it


def take_pending():
    """The slave registered last in this thread (once), or None."""
    ref = _PENDING.pop(threading.get_ident(), None)
    return ref() if ref is not None else None
