"""Hand-over of new slaves to the status shim's fast path.

The slave that pythonfmu creates inside fmi2Instantiate / fmi2Reset is taken by the shim right
after, in the same thread. The shim finds :func:`take_pending` by name, as
``ftmanip.fmi.slave._ft_take_pending`` (see ``_shim/fmi2_status_shim.c``, ``fast_attach``).
"""
from __future__ import annotations

import threading
import weakref
from typing import Any, Dict

__all__ = ["register", "take_pending"]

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
