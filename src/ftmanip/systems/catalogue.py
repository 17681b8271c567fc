"""The shipped systems, each one description (ftmanip.systems.description) of its components and
connections over a scenario of ftmanip.systems.scenarios.

The SSD/SSV sources and archives (ftmanip.build.ssp), the FMUs to build (:data:`FMU_NAMES`) and
the in-process runs (ftmanip.systems.inprocess) derive from it.  A system is one line here.

=============================  ==============================================================
``Manipulator_paper``          Section V as printed (see ftmanip.systems.scenarios.PAPER for what that is)
``Manipulator_corrected``      the corrected design (E1-E7)
``Manipulator_baseline``       the same plant and reference under computed-torque PD control
``Manipulator_encoder``        the corrected design fed by a quantizing encoder (2^18 counts per
                               revolution, 1 um for the prismatic joint)
``Manipulator_robust``         the robust scenario (corrected + R1-R2 of ftmanip.systems.scenarios)
``Manipulator_robust_encoder`` the robust scenario fed by the same encoder
``Manipulator_baseline_encoder`` the baseline fed by the same encoder
``Manipulator_pid``            the same plant and reference under computed-torque PID control
``Manipulator_pid_encoder``    the PID baseline fed by the same encoder
``Manipulator_adrc``           the same plant and reference under ADRC (extended state observer)
``Manipulator_adrc_encoder``   the ADRC baseline fed by the same encoder
``Manipulator_actuator``       the corrected design driving the arm through actuators of 2 ms time
                               constant (ftmanip.models.actuator); ``Manipulator_robust_actuator``,
                               ``_baseline_actuator``, ``_pid_actuator``, ``_adrc_actuator``: the others
=============================  ==============================================================
"""

from __future__ import annotations

import dataclasses
import math

from ftmanip.models.actuator import ACTUATOR, ActuatorParams
from ftmanip.models.adrc import ADRC_CONTROLLER, ADRCParams
from ftmanip.models.computed_torque import COMPUTED_TORQUE_CONTROLLER, ComputedTorqueParams
from ftmanip.models.computed_torque_pid import COMPUTED_TORQUE_PID_CONTROLLER, ComputedTorquePIDParams
from ftmanip.models.encoder import ENCODER, EncoderParams
from ftmanip.systems.description import ComponentDescription, SystemDescription, closed_loop, inserted
from ftmanip.systems.scenarios import CORRECTED, PAPER, ROBUST


def _shared(cls, source) -> dict:
    """The fields of ``source`` that the parameter class ``cls`` also declares."""
    names = {f.name for f in dataclasses.fields(cls)}
    return {f.name: getattr(source, f.name) for f in dataclasses.fields(source) if f.name in names}


# computed-torque PD with the corrected scenario's observer, hold and actuator limits
BASELINE_PARAMS = ComputedTorqueParams(**_shared(ComputedTorqueParams, CORRECTED.controller))
# computed-torque PID and ADRC with the same observer (PID), hold and actuator limits
PID_PARAMS = ComputedTorquePIDParams(**_shared(ComputedTorquePIDParams, CORRECTED.controller))
ADRC_PARAMS = ADRCParams(**_shared(ADRCParams, CORRECTED.controller))
# 2^18 counts per revolution on joints 2, 3; 1 um per count on the prismatic joint 1
QUANTIZING_ENCODER = EncoderParams(resolution=(1e-6, 2 * math.pi / 2**18, 2 * math.pi / 2**18))
# drives of 2 ms time constant (about 80 Hz bandwidth); no limits of their own: the controller's (7) act
LAGGING_ACTUATOR = ActuatorParams(T_a=(2e-3, 2e-3, 2e-3))

SYSTEMS = {s.name: s for s in (
    closed_loop(PAPER),
    closed_loop(CORRECTED),
    closed_loop(CORRECTED, ComponentDescription("controller", COMPUTED_TORQUE_CONTROLLER, BASELINE_PARAMS),
                name="Manipulator_baseline", what="with computed-torque PD control (the baseline)"),
    closed_loop(CORRECTED, sensor=ComponentDescription("encoder", ENCODER, QUANTIZING_ENCODER), name="Manipulator_encoder",
                what="with the finite-time controller fed by a quantizing encoder"),
    closed_loop(ROBUST, what="with the finite-time sliding-mode controller, robust margins (R1-R2)"),
    closed_loop(ROBUST, sensor=ComponentDescription("encoder", ENCODER, QUANTIZING_ENCODER), name="Manipulator_robust_encoder",
                what="with the finite-time controller, robust margins (R1-R2), fed by a quantizing encoder"),
    closed_loop(CORRECTED, ComponentDescription("controller", COMPUTED_TORQUE_CONTROLLER, BASELINE_PARAMS),
                sensor=ComponentDescription("encoder", ENCODER, QUANTIZING_ENCODER), name="Manipulator_baseline_encoder",
                what="with computed-torque PD control (the baseline) fed by a quantizing encoder"),
    *(closed_loop(CORRECTED, ComponentDescription("controller", kind, params), sensor=sensor, name=f"Manipulator_{short}{suffix}",
                  what=f"with {law}{' fed by a quantizing encoder' if sensor else ''}")
      for short, kind, params, law in (
          ("pid", COMPUTED_TORQUE_PID_CONTROLLER, PID_PARAMS, "computed-torque PID control (a baseline)"),
          ("adrc", ADRC_CONTROLLER, ADRC_PARAMS, "active disturbance rejection control (a baseline)"))
      for sensor, suffix in ((None, ""), (ComponentDescription("encoder", ENCODER, QUANTIZING_ENCODER), "_encoder"))),
)}
# every controller of the report driving the arm through LAGGING_ACTUATOR (ftmanip.models.actuator)
SYSTEMS.update((n, inserted(s, ComponentDescription("actuator", ACTUATOR, LAGGING_ACTUATOR), ("controller", "u", "plant", "u", "u", "tau"),
                            n, "through actuators of 2 ms time constant"))
               for s in [SYSTEMS[f"Manipulator_{c}"] for c in ("corrected", "robust", "baseline", "pid", "adrc")]
               for n in [f"{s.name}_actuator".replace("_corrected", "")])

# every FMU some system uses, in first-use order: what ``ftmanip build`` builds
FMU_NAMES = tuple(dict.fromkeys(c.fmu for s in SYSTEMS.values() for c in s.components))


def get(name: str) -> SystemDescription:
    """A system by its name, with or without the ``Manipulator_`` prefix (``corrected``)."""
    system = SYSTEMS.get(name) or SYSTEMS.get(f"Manipulator_{name}")
    if system is None:
        raise ValueError(f"system = {name!r} is not allowed: must be one of "
                         f"{', '.join(repr(n.removeprefix('Manipulator_')) for n in SYSTEMS)}")
    return system
