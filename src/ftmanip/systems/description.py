"""A system's description: its components (a kind and its parameters each), their connections and
its scenario, and the helpers that build one (the closed loop, a component inserted on a
connection, changed parameters, a sensor added)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ftmanip.core import names
from ftmanip.models.finite_time import FINITE_TIME_CONTROLLER
from ftmanip.models.kind import Kind
from ftmanip.models.parameters import flatten
from ftmanip.models.plant import PLANT
from ftmanip.models.trajectory import REFERENCE_TRAJECTORY
from ftmanip.systems.scenarios import Scenario
from ftmanip.systems.signals import SIGNALS, Signals


@dataclass(frozen=True)
class ComponentDescription:
    """A component of a system: its name (the SSD's, a column prefix), its kind (its FMU) and its
    parameters (a ftmanip.models.parameters.Parameters instance; every field is bound in the SSP)."""

    name: str
    kind: Kind
    params: object

    @property
    def fmu(self) -> str:
        """The FMU's name (the kind's)."""
        return self.kind.name




@dataclass(frozen=True)
class SystemDescription:
    """ComponentDescriptions, connections ``(start component, start variable, end component, end variable)``,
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

    def component(self, name: str) -> ComponentDescription:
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


def vector_connections(*wires) -> tuple:
    """Connections of 3-vectors: ``(a, "x", b)`` -> a.x[j] -> b.x[j]; ``(a, "y", b, "x")`` -> a.y[j] -> b.x[j]."""
    out = []
    for w in wires:
        a, va, b = w[:3]
        vb = w[3] if len(w) > 3 else va
        out += [(a, names.element(va, j), b, names.element(vb, j)) for j in names.JOINTS]
    return tuple(out)


TRAJECTORY_WIRES = vector_connections(("trajectory", "xd", "controller"), ("trajectory", "vd", "controller"),
                   ("trajectory", "ad", "controller"))


def closed_loop(scenario: Scenario, controller: ComponentDescription | None = None, sensor: ComponentDescription | None = None,
                name: str | None = None, what: str = "") -> SystemDescription:
    """trajectory -> controller <-> plant, the sensor (if any) between plant.x and controller.x."""
    controller = controller or ComponentDescription("controller", FINITE_TIME_CONTROLLER, scenario.controller)
    comps = [ComponentDescription("plant", PLANT, scenario.plant), controller,
             ComponentDescription("trajectory", REFERENCE_TRAJECTORY, scenario.trajectory)]
    if sensor is None:
        feedback = vector_connections(("plant", "x", "controller"))
    else:
        comps.insert(1, sensor)
        feedback = vector_connections(("plant", "x", sensor.name), (sensor.name, "y", "controller", "x"))
    name = name or f"Manipulator_{scenario.name}"
    text = (f"3-DOF P-R-R manipulator (Chen et al. 2018) {what or 'with the finite-time sliding-mode controller'}, "
            f"scenario {scenario.name!r} of ftmanip.systems.scenarios (generated from ftmanip.systems.catalogue)")
    return SystemDescription(name, tuple(comps), TRAJECTORY_WIRES + feedback + vector_connections(("controller", "u", "plant")),
                             scenario, text)


def inserted(system: SystemDescription, comp: ComponentDescription, wire: tuple, name: str, what: str) -> SystemDescription:
    """``system`` named ``name`` with ``comp`` on the 3-vector connections ``wire`` = (source,
    output, destination, input, comp's input, comp's output): source.output -> comp ->
    destination.input, comp placed after the source; ``what`` joins the description."""
    a, va, b, vb, ci, co = wire
    drop = set(vector_connections((a, va, b, vb)))
    conns = tuple(c for c in system.connections if c not in drop) + vector_connections((a, va, comp.name, ci), (comp.name, co, b, vb))
    comps = list(system.components)
    comps.insert([c.name for c in comps].index(a) + 1, comp)
    return dataclasses.replace(system, name=name, components=tuple(comps), connections=conns,
                               description=system.description.replace(", scenario", f" {what}, scenario", 1))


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
    new = ComponentDescription(comp.name, comp.kind, params.replace(**plain))
    return dataclasses.replace(system, components=tuple(new if c.name == component else c for c in system.components))


def with_sensor(system: SystemDescription, sensor: ComponentDescription) -> SystemDescription:
    """``system`` (without a sensor) with ``sensor`` between plant.x and controller.x; its plant
    and trajectory as they are (also when changed by :func:`with_params`)."""
    out = closed_loop(system.scenario, system.component("controller"), sensor, name=f"{system.name}_{sensor.name}")
    keep = {c.name: c for c in system.components}
    return dataclasses.replace(out, components=tuple(keep.get(c.name, c) for c in out.components))
