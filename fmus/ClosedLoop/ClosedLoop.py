"""ClosedLoop: the corrected system (plant, finite-time controller, reference trajectory) as one
FMI 2.0 co-simulation FMU, stepped exactly like ``ftmanip run``: Gauss-Seidel at the system's
internal step, the controller's command u(t_k) from x(t_k) with no delay.  The models are
ftmanip.plant, ftmanip.controller and ftmanip.trajectory, wired by the connections of the
corrected system of ftmanip.systems, stepped by ftmanip.loop (the in-process loop of
ftmanip.reference); this file declares the interface.

A host step H runs H / step internal steps (H must be a multiple of ``step``).  Every parameter of
the three components is a parameter ``component.name`` with the corrected system's value as its
start, honoured in every order FMI 2.0 allows (before or after fmi2SetupExperiment).
"""

import dataclasses

from pythonfmu import DefaultExperiment

from ftmanip.controller import ControllerParams
from ftmanip.fmi.parameters import parameter_variables, unflatten
from ftmanip.fmi.slave import FtSlave, Var, joints, pairwise, span
from ftmanip.loop import Loop
from ftmanip.plant import PlantParams
from ftmanip.systems import SYSTEMS, Component
from ftmanip.trajectory import TrajectoryParams
from ftmanip.validation import positive, steps_between

_SYSTEM = SYSTEMS["Manipulator_corrected"]
_PARAMS = (("plant", PlantParams), ("controller", ControllerParams), ("trajectory", TrajectoryParams))
_OUTPUTS = (  # (component, vector, quantity, description)
    ("plant", "x", "position", "joint {i} position"),
    ("plant", "v", "velocity", "joint {i} velocity"),
    ("plant", "tau_d", "force", "total disturbance acting on joint {i} (model + tau_ext)"),
    ("trajectory", "xd", "position", "reference position of joint {i}"),
    ("trajectory", "vd", "velocity", "reference velocity of joint {i}"),
    ("trajectory", "ad", "acceleration", "reference acceleration of joint {i}"),
    ("controller", "u", "force", "saturated command of joint {i}, eq (7), applied from t on"),
    ("controller", "tau", "force", "command of joint {i} before saturation, (12) or c_tau of (16)"),
    ("controller", "x_hat", "position", "velocity observer's position estimate, joint {i}"),
    ("controller", "v_hat", "velocity", "velocity estimate of joint {i}"),
    ("controller", "taud_hat", "force", "filtered disturbance estimate of joint {i}"),
    ("controller", "s", "none", "sliding variable s = w + Phi + tau_s of (11)/(22), joint {i}"),
    ("controller", "omega", "velocity", "disturbance-observer variable w = z - e_v of (9), joint {i}"),
)


def _prefixed(component, cls):
    return [dataclasses.replace(v, name=f"{component}.{v.name}")
            for v in parameter_variables(cls, _SYSTEM.component(component).params)]


class ClosedLoop(FtSlave):
    description = ("The corrected closed loop of Chen et al. (IEEE Access 2018) as one FMU: P-R-R arm, finite-time "
                   "sliding-mode controller with its observers, reference trajectory; stepped like ftmanip run")
    author = "ftmanip"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=_SYSTEM.stop_time, step_size=1e-2)
    VARIABLES = [
        *joints("plant.tau_ext", "input", "force", start=0.0, description="extra external disturbance on joint {i}"),
        *[v for c, name, q, text in _OUTPUTS for v in joints(f"{c}.{name}", "output", q, description=text)],
        Var("plant.energy", "output", unit="J", description="mechanical energy 0.5 v'M(x)v + (m1+m2+m3) g x1"),
        *[v for c, cls in _PARAMS for v in _prefixed(c, cls)],
        Var("step", "parameter", start=_SYSTEM.step, unit="s", min=0.0,
            description="internal (Gauss-Seidel) step; a host step must be a multiple of it"),
    ]
    FEEDTHROUGH = pairwise("plant.tau_d", "plant.tau_ext", 3)

    def setup(self):
        get = self.get
        comps = tuple(Component(c.name, c.fmu, unflatten(type(c.params), lambda n, c=c: get(f"{c.name}.{n}")))
                      for c in _SYSTEM.components)
        self.loop = Loop(dataclasses.replace(_SYSTEM, components=comps))
        self.dt = positive("step", get("step"))
        self.t0, self.k = self.time, 0
        VR = self.VR
        self.i_ext = span(VR.plant_tau_ext)
        self.i_out = [(span(getattr(VR, f"{c}_{n}")), (c, n)) for c, n, _, _ in _OUTPUTS]
        self.i_out.append((VR.plant_energy, ("plant", "energy")))
        self.i_td = self.i_out[2][0]
        self._publish()

    def _times(self, k):
        """(t_k, the time the FMUs of ftmanip run see at t_k: t_{k-1} + h), as ftmanip.reference."""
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
