"""ClosedLoop: the corrected system (plant, finite-time controller, reference trajectory) as one
FMI 2.0 co-simulation FMU, stepped exactly like ``ftmanip run``: Gauss-Seidel at the system's
internal step, the controller's command u(t_k) from x(t_k) with no delay.  The models are
ftmanip.models.plant, ftmanip.models.finite_time and ftmanip.models.trajectory, wired by the connections of the
corrected system (ftmanip.systems.description.closed_loop of ftmanip.systems.scenarios.CORRECTED, the
system Manipulator_corrected of ftmanip.systems.catalogue), stepped by ftmanip.systems.loop (the in-process loop of
ftmanip.systems.inprocess); this file declares the interface.

A host step H runs H / step internal steps (H must be a multiple of ``step``).  Every parameter of
the three components is a parameter ``component.name`` with the corrected system's value as its
start, honoured in every order FMI 2.0 allows (before or after fmi2SetupExperiment).
"""

import dataclasses

from pythonfmu import DefaultExperiment

from ftmanip.fmi.kind_slave import feedthrough, connector_variables
from ftmanip.fmi.parameters import parameter_variables, unflatten
from ftmanip.fmi.slave import FtSlave, Var, span
from ftmanip.systems.loop import Loop
from ftmanip.systems.description import ComponentDescription, closed_loop
from ftmanip.systems.scenarios import CORRECTED
from ftmanip.core import names
from ftmanip.core.validation import positive, steps_between

_SYSTEM = closed_loop(CORRECTED)
_KINDS = {c.name: c.kind for c in _SYSTEM.components}
_LOOP = Loop(_SYSTEM)
_ORDER = _LOOP.order  # plant, trajectory, controller: the outputs in stepping order
_INPUTS = [(n, s) for n, k in _KINDS.items() for s in k.inputs if (n, s.name) in _LOOP.fixed]  # the open ones
_OPEN = {(n, s.name) for n, s in _INPUTS}
_OUTPUTS = [(n, s) for n in _ORDER for s in _KINDS[n].outputs if s.size] + \
           [(n, s) for n in _ORDER for s in _KINDS[n].outputs if not s.size]
# where this FMU words a signal otherwise than its component's FMU
_WORDING = {("controller", "s"): "sliding variable s = w + Phi + tau_s of (11)/(22), joint {i}"}


def _named(component, rows):
    return [dataclasses.replace(v, name=f"{component}.{v.name}") for v in rows]


def _connector(component, s):
    text = _WORDING.get((component, s.name))
    return _named(component, connector_variables(s if text is None else dataclasses.replace(s, description=text)))


class ClosedLoop(FtSlave):
    description = ("The corrected closed loop of Chen et al. (IEEE Access 2018) as one FMU: P-R-R arm, finite-time "
                   "sliding-mode controller with its observers, reference trajectory; stepped like ftmanip run")
    author = "ftmanip"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=_SYSTEM.stop_time, step_size=1e-2)
    VARIABLES = [
        *[v for c, s in _INPUTS for v in _connector(c, s)],
        *[v for c, s in _OUTPUTS for v in _connector(c, s)],
        *[v for c in _SYSTEM.components for v in _named(c.name, parameter_variables(type(c.params), c.params))],
        Var("step", "parameter", start=_SYSTEM.step, unit="s", min=0.0,
            description="internal (Gauss-Seidel) step; a host step must be a multiple of it"),
    ]
    # the dependencies of the inputs left open (plant.tau_d on plant.tau_ext)
    FEEDTHROUGH = {f"{c}.{o}": [f"{c}.{i}" for i in ins] for c, k in _KINDS.items() for o, ins in feedthrough(k).items()
                   if all((c, names.base(i)) in _OPEN for i in ins)}

    def setup(self):
        get = self.get
        comps = tuple(ComponentDescription(c.name, c.kind, unflatten(type(c.params), lambda n, c=c: get(f"{c.name}.{n}")))
                      for c in _SYSTEM.components)
        self.loop = Loop(dataclasses.replace(_SYSTEM, components=comps))
        self.dt = positive("step", get("step"))
        self.t0, self.k = self.time, 0
        VR = self.VR
        self.i_ext = span(VR.plant_tau_ext)
        self.i_out = [(span(getattr(VR, f"{c}_{s.name}")) if s.size else getattr(VR, f"{c}_{s.name}"), (c, s.name))
                      for c, s in _OUTPUTS]
        self.i_td = span(VR.plant_tau_d)
        self._publish()

    def _times(self, k):
        """(t_k, the time the FMUs of ftmanip run see at t_k: t_{k-1} + h), as ftmanip.systems.inprocess."""
        t = self.t0 + k * self.dt
        return t, (t if k == 0 else (self.t0 + (k - 1) * self.dt) + self.dt)

    def _publish(self):
        v = self.values
        self.loop.fixed[("plant", "tau_ext")] = v[self.i_ext]
        self.loop.point(self._times(self.k)[1], full=True)
        values = self.loop.values
        for i, key in self.i_out:
            v[i] = values[key]

    def compute_outputs(self):
        v = self.values
        self.loop.fixed[("plant", "tau_ext")] = v[self.i_ext]
        v[self.i_td] = self.loop.refresh("plant", self._times(self.k)[1])["tau_d"]

    def step(self, t, h):
        n = steps_between(h, self.dt, "communicationStepSize")
        loop = self.loop
        loop.fixed[("plant", "tau_ext")] = self.values[self.i_ext]
        for _ in range(n):
            tk, tf = self._times(self.k)
            loop.point(tf)
            loop.advance(tk, self.dt)
            self.k += 1
        self._publish()

    def get_internal_state(self):
        return {"loop": self.loop.get_state(), "k": self.k, "t0": self.t0}

    def set_internal_state(self, state):
        self.loop.set_state(state["loop"])
        self.k, self.t0 = int(state["k"]), float(state["t0"])
