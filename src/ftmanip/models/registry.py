"""Every component kind, one line each: the registry the tooling reads (the README's table of the
FMUs, the cross-check experiments, the checks of the systems)."""

from __future__ import annotations

from ftmanip.models.actuator import ACTUATOR
from ftmanip.models.adrc import ADRC_CONTROLLER
from ftmanip.models.computed_torque import COMPUTED_TORQUE_CONTROLLER
from ftmanip.models.computed_torque_pid import COMPUTED_TORQUE_PID_CONTROLLER
from ftmanip.models.encoder import ENCODER
from ftmanip.models.finite_time import FINITE_TIME_CONTROLLER
from ftmanip.models.kind import Kind
from ftmanip.models.plant import PLANT
from ftmanip.models.trajectory import REFERENCE_TRAJECTORY

# every kind, by FMU name
KINDS: dict[str, Kind] = {k.name: k for k in (
    PLANT,
    FINITE_TIME_CONTROLLER,
    REFERENCE_TRAJECTORY,
    COMPUTED_TORQUE_CONTROLLER,
    ENCODER,
    COMPUTED_TORQUE_PID_CONTROLLER,
    ADRC_CONTROLLER,
    ACTUATOR,
)}


def get(name: str) -> Kind:
    """The kind of an FMU by its name; ValueError naming the known ones."""
    try:
        return KINDS[name]
    except KeyError:
        raise ValueError(f"FMU {name!r} has no kind: must be one of {', '.join(KINDS)}") from None
