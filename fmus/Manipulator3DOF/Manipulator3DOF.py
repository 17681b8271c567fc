"""Manipulator3DOF: the P-R-R arm of Chen et al. (2018), eqs (1)-(6), with the bounded disturbance
of Section V, as an FMI 2.0 co-simulation slave.  The model is ftmanip.plant; this file only
declares the interface."""

from pythonfmu import DefaultExperiment

from ftmanip.dynamics import ManipulatorParams
from ftmanip.fmi.slave import FtSlave, Var, joints, pairwise, span as _span
from ftmanip.plant import DisturbanceParams, Plant, PlantParams

_P = PlantParams()
_M = _P.manipulator
_D = _P.disturbance


class Manipulator3DOF(FtSlave):
    description = ("3-DOF P-R-R manipulator (Chen et al., IEEE Access 2018, eqs (1)-(6)) with the disturbance "
                   "tau_d = (dist_offset + dist_amp sin(dist_freq t)) [1,1,1] + dist_pos_gain x + tau_ext")
    author = "ftmanip"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)
    VARIABLES = [
        *joints("u", "input", "force", start=0.0, description="joint {i} actuator force/torque (held over the step)"),
        *joints("tau_ext", "input", "force", start=0.0, description="extra external disturbance on joint {i}"),
        *joints("x", "output", "position", description="joint {i} position"),
        *joints("v", "output", "velocity", description="joint {i} velocity"),
        *joints("tau_d", "output", "force", description="total disturbance acting on joint {i} (model + tau_ext)"),
        Var("energy", "output", unit="J", description="mechanical energy 0.5 v'M(x)v + (m1+m2+m3) g x1"),
        Var("m1", "parameter", start=_M.m1, unit="kg", min=0.0, description="mass of link 1 (> 0)"),
        Var("m2", "parameter", start=_M.m2, unit="kg", min=0.0, description="mass of link 2 (> 0)"),
        Var("m3", "parameter", start=_M.m3, unit="kg", min=0.0, description="mass of link 3 (> 0)"),
        Var("l2", "parameter", start=_M.l2, unit="m", min=0.0, description="length of link 2 (> 0)"),
        Var("l3", "parameter", start=_M.l3, unit="m", min=0.0, description="length of link 3 (> 0)"),
        Var("g", "parameter", start=_M.g, unit="m/s2", min=0.0, description="gravity along joint 1"),
        *joints("x0", "parameter", "position", start=_P.x0, description="initial position of joint {i}"),
        *joints("v0", "parameter", "velocity", start=_P.v0, description="initial velocity of joint {i}"),
        Var("dist_offset", "parameter", start=_D.dist_offset, description="disturbance offset (N or N.m)"),
        Var("dist_amp", "parameter", start=_D.dist_amp, min=0.0, description="disturbance amplitude (N or N.m)"),
        Var("dist_freq", "parameter", start=_D.dist_freq, unit="rad/s", min=0.0, description="disturbance frequency"),
        Var("dist_pos_gain", "parameter", start=_D.dist_pos_gain, description="disturbance gain on x (N/m or N.m/rad)"),
        Var("max_step", "parameter", start=_P.max_step, unit="s", min=0.0,
            description="upper bound of the internal RK4 sub-step (> 0)"),
    ]
    FEEDTHROUGH = pairwise("tau_d", "tau_ext", 3)
    LAZY_OUTPUTS = ("energy",)  # computed with tau_d only when read (recording), not every step

    def setup(self):
        g = self.get
        VR = self.VR
        self.plant = Plant(PlantParams(
            manipulator=ManipulatorParams(g("m1"), g("m2"), g("m3"), g("l2"), g("l3"), g("g")),
            disturbance=DisturbanceParams(g("dist_offset"), g("dist_amp"), g("dist_freq"), g("dist_pos_gain")),
            x0=[g(f"x0[{j}]") for j in (1, 2, 3)], v0=[g(f"v0[{j}]") for j in (1, 2, 3)],
            max_step=g("max_step")))
        self.i_u, self.i_ext = _span(VR.u), _span(VR.tau_ext)
        self.i_y, self.i_td, self.i_e = _span(VR.x + VR.v), _span(VR.tau_d), VR.energy
        self.values[self.i_y] = self.plant.y
        self.compute_outputs()

    def compute_outputs(self):
        v = self.values
        v[self.i_td] = self.plant.tau_d(self._time, v[self.i_ext])
        v[self.i_e] = self.plant.energy()

    def step(self, t, h):
        v = self.values
        self.plant.step(t, h, v[self.i_u], v[self.i_ext])
        v[self.i_y] = self.plant.y

    def get_internal_state(self):
        return {"y": list(self.plant.y)}

    def set_internal_state(self, state):
        self.plant.y = [float(q) for q in state["y"]]
