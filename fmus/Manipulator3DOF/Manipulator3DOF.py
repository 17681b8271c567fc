"""Manipulator3DOF: the P-R-R arm of Chen et al. (2018), eqs (1)-(6), with the bounded disturbance
of Section V, as an FMI 2.0 co-simulation slave.  The model is ftmanip.plant; this file only
declares the interface."""

from pythonfmu import DefaultExperiment

from ftmanip.fmi.parameters import parameter_variables, unflatten
from ftmanip.fmi.slave import FtSlave, Var, joints, pairwise, span as _span
from ftmanip.plant import Plant, PlantParams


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
        *parameter_variables(PlantParams),
    ]
    FEEDTHROUGH = pairwise("tau_d", "tau_ext", 3)
    LAZY_OUTPUTS = ("energy",)  # computed with tau_d only when read (recording), not every step

    def setup(self):
        VR = self.VR
        self.plant = Plant(unflatten(PlantParams, self.get))
        self.i_u, self.i_ext = _span(VR.u), _span(VR.tau_ext)
        self.i_y, self.i_td, self.i_e = _span(VR.x + VR.v), _span(VR.tau_d), VR.energy
        self.values[self.i_y] = self.plant.y
        self.compute_outputs()

    def compute_outputs(self):
        v = self.values
        v[self.i_td] = self.plant.tau_d(self.time, v[self.i_ext])
        v[self.i_e] = self.plant.energy()

    def step(self, t, h):
        v = self.values
        self.plant.step(t, h, v[self.i_u], v[self.i_ext])
        v[self.i_y] = self.plant.y

    def get_internal_state(self):
        return {"y": list(self.plant.y)}

    def set_internal_state(self, state):
        self.plant.y = [float(q) for q in state["y"]]
