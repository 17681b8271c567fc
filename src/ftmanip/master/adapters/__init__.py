"""The adapters of fmpy's co-simulation FMU instances to the stepping algorithm: one base class
(base.py: :class:`Slave`, :class:`FMUError`) and a subclass per FMI version (fmi2.py:
:class:`Slave2`, fmi3.py: :class:`Slave3`); :func:`slave_for` picks the one of a component."""

from __future__ import annotations

from ftmanip.master.system import Component
from ftmanip.master.adapters.base import STATUS, FMUError, Slave
from ftmanip.master.adapters.fmi2 import Slave2
from ftmanip.master.adapters.fmi3 import Slave3

__all__ = ["STATUS", "FMUError", "Slave", "Slave2", "Slave3", "slave_for"]


def slave_for(comp: Component, logging_on: bool = True, connected=()) -> Slave:
    """The slave of ``comp``'s FMI version."""
    cls = Slave3 if comp.fmi_version.startswith("3.") else Slave2
    return cls(comp, logging_on=logging_on, connected=connected)
