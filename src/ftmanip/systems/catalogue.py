"""The systems: one description each of the components (an FMU and its parameters) and their
connections, over the scenarios of ftmanip.systems.scenarios.

Everything else derives from here: the SSD/SSV sources and archives (ftmanip.build.ssp), the FMUs to
build (:data:`FMU_NAMES`), the ClosedLoop FMU (fmus/ClosedLoop, the corrected system), the in-process reference
loop (ftmanip.systems.inprocess) and its result columns; what reads a result (metrics, sweeps, the CLI, the
cross-check) names its signals by :class:`Signals` (``system.signals``, :data:`SIGNALS`).  Adding a component, or swapping one, is a
change here and in the component's own folder.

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
from dataclasses import dataclass

from ftmanip.models.actuator import ActuatorParams
from ftmanip.models.adrc import ADRCParams
from ftmanip.models.computed_torque import ComputedTorqueParams, ComputedTorquePIDParams
from ftmanip.models.encoder import EncoderParams
from ftmanip.models.parameters import flatten
from ftmanip.systems.scenarios import CORRECTED, PAPER, ROBUST, Scenario
from ftmanip.systems.signals import SIGNALS, Signals  # noqa: F401  (the systems' signal names, re-exported)


@dataclass(frozen=True)
class Component:
    """A component of a system: its name (the SSD's, a column prefix), its FMU and its parameters
    (a ftmanip.models.parameters.Parameters instance; every field is bound in the SSP)."""

    name: str
    fmu: str
    params: object




@dataclass(frozen=True)
class SystemDescription:
    """Components, connections ``(start component, start variable, end component, end variable)``,
    and the experiment: ``step`` (the communication step) and ``stop_time``."""

    name: str
    components: tuple
    connections: tuple
    scenario: Scenario
    description: str

    @property
    def step(self) -> float:
        return self.scenario.step

    @property
    def stop_time(self) -> float:
        return self.scenario.stop_time

    @property
    def signals(self) -> Signals:
        """The names of this system's signals (:class:`Signals`); KeyError naming a role whose
        component the system lacks."""
        for role in ("plant", "trajectory", "controller"):
            if not any(c.name == getattr(SIGNALS, role) for c in self.components):
                raise KeyError(f"{self.name} has no {role} component {getattr(SIGNALS, role)!r}")
        return SIGNALS

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(name)

    def fmus(self) -> dict[str, str]:
        """{component: FMU name}, in declaration order."""
        return {c.name: c.fmu for c in self.components}

    def parameters(self) -> dict[str, dict[str, object]]:
        """{component: {FMU variable: value}}: every parameter bound in the SSV of each component."""
        return {c.name: flatten(c.params) for c in self.components}


def joints(*wires) -> tuple:
    """Connections of 3-vectors: ``(a, "x", b)`` -> a.x[j] -> b.x[j]; ``(a, "y", b, "x")`` -> a.y[j] -> b.x[j]."""
    out = []
    for w in wires:
        a, va, b = w[:3]
        vb = w[3] if len(w) > 3 else va
        out += [(a, f"{va}[{j}]", b, f"{vb}[{j}]") for j in (1, 2, 3)]
    return tuple(out)


def _shared(cls, source) -> dict:
    """The fields of ``source`` that the parameter class ``cls`` also declares."""
    names = {f.name for f in dataclasses.fields(cls)}
    return {f.name: getattr(source, f.name) for f in dataclasses.fields(source) if f.name in names}


REFERENCE = joints(("trajectory", "xd", "controller"), ("trajectory", "vd", "controller"),
                   ("trajectory", "ad", "controller"))


def closed_loop(scenario: Scenario, controller: Component | None = None, sensor: Component | None = None,
                name: str | None = None, what: str = "") -> SystemDescription:
    """trajectory -> controller <-> plant, the sensor (if any) between plant.x and controller.x."""
    controller = controller or Component("controller", "FiniteTimeController", scenario.controller)
    comps = [Component("plant", "Manipulator3DOF", scenario.plant), controller,
             Component("trajectory", "ReferenceTrajectory", scenario.trajectory)]
    if sensor is None:
        feedback = joints(("plant", "x", "controller"))
    else:
        comps.insert(1, sensor)
        feedback = joints(("plant", "x", sensor.name), (sensor.name, "y", "controller", "x"))
    name = name or f"Manipulator_{scenario.name}"
    text = (f"3-DOF P-R-R manipulator (Chen et al. 2018) {what or 'with the finite-time sliding-mode controller'}, "
            f"scenario {scenario.name!r} of ftmanip.systems.scenarios (generated from ftmanip.systems.catalogue)")
    return SystemDescription(name, tuple(comps), REFERENCE + feedback + joints(("controller", "u", "plant")),
                             scenario, text)


def inserted(system: SystemDescription, comp: Component, wire: tuple, name: str, what: str) -> SystemDescription:
    """``system`` named ``name`` with ``comp`` on the 3-vector connections ``wire`` = (source,
    output, destination, input, comp's input, comp's output): source.output -> comp ->
    destination.input, comp placed after the source; ``what`` joins the description."""
    a, va, b, vb, ci, co = wire
    drop = set(joints((a, va, b, vb)))
    conns = tuple(c for c in system.connections if c not in drop) + joints((a, va, comp.name, ci), (comp.name, co, b, vb))
    comps = list(system.components)
    comps.insert([c.name for c in comps].index(a) + 1, comp)
    return dataclasses.replace(system, name=name, components=tuple(comps), connections=conns,
                               description=system.description.replace(", scenario", f" {what}, scenario", 1))


# computed-torque PD with the corrected scenario's observer, hold and actuator limits
BASELINE_CONTROLLER = ComputedTorqueParams(**_shared(ComputedTorqueParams, CORRECTED.controller))
# computed-torque PID and ADRC with the same observer (PID), hold and actuator limits
PID_CONTROLLER = ComputedTorquePIDParams(**_shared(ComputedTorquePIDParams, CORRECTED.controller))
ADRC_CONTROLLER = ADRCParams(**_shared(ADRCParams, CORRECTED.controller))
# 2^18 counts per revolution on joints 2, 3; 1 um per count on the prismatic joint 1
ENCODER = EncoderParams(resolution=(1e-6, 2 * math.pi / 2**18, 2 * math.pi / 2**18))
# drives of 2 ms time constant (about 80 Hz bandwidth); no limits of their own: the controller's (7) act
ACTUATOR = ActuatorParams(T_a=(2e-3, 2e-3, 2e-3))

SYSTEMS = {s.name: s for s in (
    closed_loop(PAPER),
    closed_loop(CORRECTED),
    closed_loop(CORRECTED, Component("controller", "ComputedTorqueController", BASELINE_CONTROLLER),
                name="Manipulator_baseline", what="with computed-torque PD control (the baseline)"),
    closed_loop(CORRECTED, sensor=Component("encoder", "Encoder", ENCODER), name="Manipulator_encoder",
                what="with the finite-time controller fed by a quantizing encoder"),
    closed_loop(ROBUST, what="with the finite-time sliding-mode controller, robust margins (R1-R2)"),
    closed_loop(ROBUST, sensor=Component("encoder", "Encoder", ENCODER), name="Manipulator_robust_encoder",
                what="with the finite-time controller, robust margins (R1-R2), fed by a quantizing encoder"),
    closed_loop(CORRECTED, Component("controller", "ComputedTorqueController", BASELINE_CONTROLLER),
                sensor=Component("encoder", "Encoder", ENCODER), name="Manipulator_baseline_encoder",
                what="with computed-torque PD control (the baseline) fed by a quantizing encoder"),
    *(closed_loop(CORRECTED, Component("controller", fmu, params), sensor=sensor, name=f"Manipulator_{short}{suffix}",
                  what=f"with {law}{' fed by a quantizing encoder' if sensor else ''}")
      for short, fmu, params, law in (
          ("pid", "ComputedTorquePIDController", PID_CONTROLLER, "computed-torque PID control (a baseline)"),
          ("adrc", "ADRCController", ADRC_CONTROLLER, "active disturbance rejection control (a baseline)"))
      for sensor, suffix in ((None, ""), (Component("encoder", "Encoder", ENCODER), "_encoder"))),
)}
# every controller of the report driving the arm through ACTUATOR (ftmanip.models.actuator)
SYSTEMS.update((n, inserted(s, Component("actuator", "Actuator", ACTUATOR), ("controller", "u", "plant", "u", "u", "tau"),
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


def with_params(system: SystemDescription, component: str, **changes) -> SystemDescription:
    """``system`` with some parameters of one component changed; a nested parameter set (the
    plant's ``manipulator``, ``disturbance``) takes a dict of its own changes."""
    comp = system.component(component)
    params = comp.params
    plain = {}
    for k, v in changes.items():
        if isinstance(v, dict):
            plain[k] = getattr(params, k).replace(**v)
        else:
            plain[k] = v
    new = Component(comp.name, comp.fmu, params.replace(**plain))
    return dataclasses.replace(system, components=tuple(new if c.name == component else c for c in system.components))


def with_sensor(system: SystemDescription, sensor: Component) -> SystemDescription:
    """``system`` (without a sensor) with ``sensor`` between plant.x and controller.x; its plant
    and trajectory as they are (also when changed by :func:`with_params`)."""
    out = closed_loop(system.scenario, system.component("controller"), sensor, name=f"{system.name}_{sensor.name}")
    keep = {c.name: c for c in system.components}
    return dataclasses.replace(out, components=tuple(keep.get(c.name, c) for c in out.components))
