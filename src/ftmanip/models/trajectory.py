"""Reference trajectory of Section V: x_d = [sin 8t, cos 8t, 0.5 cos 8t].

Per joint, x_d = amplitude sin(omega t + phase) + offset with exact v_d and a_d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ftmanip.models.parameters import Parameters, param
from ftmanip.models.kind import Kind, out

_sin = math.sin
_cos = math.cos


@dataclass(frozen=True)
class TrajectoryParams(Parameters):
    amplitude: tuple = param((1.0, 1.0, 0.5), quantity="position", description="amplitude", eq="Section V")
    omega: tuple = param((8.0, 8.0, 8.0), unit="rad/s", min=0.0, description="angular frequency", eq="Section V")
    phase: tuple = param((0.0, math.pi / 2, math.pi / 2), unit="rad", description="phase", eq="Section V")
    offset: tuple = param((0.0, 0.0, 0.0), quantity="position", description="offset", eq="Section V")


class Trajectory:
    """``evaluate(t)`` returns (x_d, v_d, a_d), each a list of 3.

    In the model protocol of ftmanip.models.kind (no inputs): after :meth:`output` at t or
    :meth:`advance` to t + h the outputs ``xd``, ``vd``, ``ad`` are those of that time, held
    together in ``y`` = x_d + v_d + a_d (their signals are views of it: ftmanip.models.kind)."""

    __slots__ = ("params", "_rows", "t", "y")

    def __init__(self, params: TrajectoryParams | None = None):
        self.params = params or TrajectoryParams()
        p = self.params
        self._rows = tuple(zip(p.amplitude, p.omega, p.phase, p.offset))
        self.t = None

    def output(self, t):
        if t != self.t:
            self.t = t
            xd, vd, ad = self.evaluate(t)
            self.y = xd + vd + ad

    def advance(self, h, t=None):
        t = (self.t if t is None else t) + h
        if t != self.t:  # output(t), inline: this is the trajectory FMU's doStep
            self.t = t
            xd, vd, ad = self.evaluate(t)
            self.y = xd + vd + ad

    @property
    def xd(self):
        return self.y[0:3]

    @property
    def vd(self):
        return self.y[3:6]

    @property
    def ad(self):
        return self.y[6:9]

    def get_state(self) -> dict:
        return {}  # a function of time only

    def set_state(self, state: dict):
        self.t = None

    def evaluate(self, t):
        xd = [0.0, 0.0, 0.0]
        vd = [0.0, 0.0, 0.0]
        ad = [0.0, 0.0, 0.0]
        for j, (A, w, ph, off) in enumerate(self._rows):
            arg = w * t + ph
            s = _sin(arg)
            c = _cos(arg)
            xd[j] = A * s + off
            vd[j] = A * w * c
            ad[j] = -A * w * w * s
        return xd, vd, ad


REFERENCE_TRAJECTORY = Kind(
    "ReferenceTrajectory",
    "Sinusoidal joint reference x_d, v_d, a_d (Chen et al., IEEE Access 2018, Section V)",
    TrajectoryParams, Trajectory,
    (out("xd", "position", "reference position of joint {i}", attr="y", offset=0),
     out("vd", "velocity", "reference velocity of joint {i}", attr="y", offset=3),
     out("ad", "acceleration", "reference acceleration of joint {i}", attr="y", offset=6)),
    (), (0.0, 10.0, 1e-3)
)
