"""ReferenceTrajectory: x_d = amplitude sin(omega t + phase) + offset per joint, with exact v_d and a_d
(Section V of Chen et al. (2018): x_d = [sin 8t, cos 8t, 0.5 cos 8t]).  The model is
ftmanip.trajectory; this file only declares the interface."""

from pythonfmu import DefaultExperiment

from ftmanip.fmi.parameters import parameter_variables, unflatten
from ftmanip.fmi.slave import FtSlave, joints, span
from ftmanip.trajectory import Trajectory, TrajectoryParams


class ReferenceTrajectory(FtSlave):
    description = "Sinusoidal joint reference x_d, v_d, a_d (Chen et al., IEEE Access 2018, Section V)"
    author = "ftmanip"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)
    VARIABLES = [
        *joints("xd", "output", "position", description="reference position of joint {i}"),
        *joints("vd", "output", "velocity", description="reference velocity of joint {i}"),
        *joints("ad", "output", "acceleration", description="reference acceleration of joint {i}"),
        *parameter_variables(TrajectoryParams),
    ]

    def setup(self):
        self.traj = Trajectory(unflatten(TrajectoryParams, self.get))
        self.i_out = span(self.VR.xd + self.VR.vd + self.VR.ad)
        self._publish(self.time)

    def _publish(self, t):
        xd, vd, ad = self.traj.evaluate(t)
        self.values[self.i_out] = xd + vd + ad

    def step(self, t, h):
        self._publish(t + h)
