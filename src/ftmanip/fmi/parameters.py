"""FMI parameter variables from the parameter declarations of ftmanip.models.parameters: each slave
script lists ``*parameter_variables(ParamsClass)`` instead of writing the parameters again."""

from __future__ import annotations

from ftmanip.models.parameters import declarations, unflatten
from ftmanip.fmi.slave import Var

__all__ = ["parameter_variables", "unflatten"]


def parameter_variables(cls, defaults=None) -> list:
    """One ``Var`` (causality parameter) per FMI-level parameter of ``cls``, start values from
    ``defaults`` (default ``cls()``)."""
    return [Var(d.name, "parameter", start=d.start, unit=d.unit, description=d.description, min=d.min,
                max=d.max, type=d.type) for d in declarations(cls, defaults)]
