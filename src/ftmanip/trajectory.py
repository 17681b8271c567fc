"""Reference trajectory of Section V: x_d = [sin 8t, cos 8t, 0.5 cos 8t].

Per joint, x_d = amplitude sin(omega t + phase) + offset with exact v_d and a_d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .parameters import Parameters, param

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

    In the model protocol of ftmanip.kinds (no inputs): :meth:`output` at t and :meth:`advance`
    by h leave the outputs ``xd``, ``vd``, ``ad`` at t and t + h."""

    __slots__ = ("params", "_rows", "t", "_te", "_out")

    def __init__(self, params: TrajectoryParams | None = None):
        self.params = params or TrajectoryParams()
        p = self.params
        self._rows = tuple(zip(p.amplitude, p.omega, p.phase, p.offset))
        self.t = self._te = None

    def output(self, t):
        self.t = t

    def advance(self, h):
        self.t = self.t + h

    def _at(self):
        if self._te != self.t:  # evaluated when read, once per time
            self._out = self.evaluate(self.t)
            self._te = self.t
        return self._out

    @property
    def xd(self):
        return self._at()[0]

    @property
    def vd(self):
        return self._at()[1]

    @property
    def ad(self):
        return self._at()[2]

    def get_state(self) -> dict:
        return {}  # a function of time only

    def set_state(self, state: dict):
        self._te = None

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
