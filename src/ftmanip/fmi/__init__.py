"""The FMI glue every FMU bundles: the slave base on pythonfmu 0.7.0, variable tables, units,
parameters, state, the kind slaves, the FMI 3.0 instance and the status shim's native sources.

The slave base and its table helpers::

    from ftmanip.fmi import FtSlave, Var, joints, pairwise, span, JOINT_UNITS, UNITS

Modules: ``slave`` (FtSlave, the life cycle), ``variables`` (table rows), ``units``,
``parameters`` (parameter rows from ftmanip.models.parameters), ``spec`` (per-class table view),
``spans`` and ``handover`` (for the status shim's fast path), ``state`` (FMU state as JSON),
``model_description``.  Building and checking FMUs is ftmanip.build's.
"""
from __future__ import annotations

import importlib

__all__ = ["FtSlave", "Var", "vec", "joints", "pairwise", "span", "check_range", "JOINT_UNITS", "UNITS"]

# name -> submodule. Imported on first use, so that ftmanip.build.fmu / validate / readme do not
# import pythonfmu (which ftmanip.fmi.slave needs) just by being imported.
_EXPORTS = {"FtSlave": "slave", "Var": "variables", "vec": "variables", "joints": "variables",
            "pairwise": "variables", "span": "variables", "check_range": "variables",
            "JOINT_UNITS": "units", "UNITS": "units"}


def __getattr__(name):
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__():
    return sorted({*globals(), *__all__})
