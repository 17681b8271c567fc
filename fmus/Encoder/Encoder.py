"""Encoder: the position sensor between the plant and a position-feedback controller --
quantization, additive Gaussian noise with a seed, and a delay of whole samples.  The model is
ftmanip.encoder; this file only declares the interface.

Per communication step: y at t_k is the measurement of the x set at t_k (direct feedthrough when
there is no delay); doStep(t_k, h) then moves the delay line and draws the next noise sample.
"""

from pythonfmu import DefaultExperiment

from ftmanip.encoder import Encoder as Model, EncoderParams
from ftmanip.fmi.parameters import parameter_variables, unflatten
from ftmanip.fmi.slave import FtSlave, joints, pairwise, span


class Encoder(FtSlave):
    description = ("Joint position encoder: quantization per joint, additive Gaussian noise with a seed, "
                   "a delay of whole samples (the sensor of a position-feedback controller)")
    author = "ftmanip"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-4)
    VARIABLES = [
        *joints("x", "input", "position", start=0.0, description="true position of joint {i}"),
        *joints("y", "output", "position", description="measured position of joint {i}"),
        *parameter_variables(EncoderParams),
    ]
    FEEDTHROUGH = pairwise("y", "x", 3)

    def setup(self):
        self.model = Model(unflatten(EncoderParams, self.get))
        self.i_x, self.i_y = span(self.VR.x), span(self.VR.y)
        self.compute_outputs()

    def compute_outputs(self):
        v = self.values
        v[self.i_y] = self.model.output(v[self.i_x])

    def step(self, t, h):
        self.model.output(self.values[self.i_x])  # the sample of t_k, also when y was not read
        self.model.advance(h)

    def get_internal_state(self):
        return self.model.get_state()

    def set_internal_state(self, state):
        self.model.set_state(state)
