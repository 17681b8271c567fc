"""Reference trajectory of Section V: x_d = [sin 8t, cos 8t, 0.5 cos 8t].

Per joint, x_d = amplitude sin(omega t + phase) + offset with exact v_d and a_d.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .validation import finite, nonnegative, vector3

_sin = math.sin
_cos = math.cos


@dataclass(frozen=True)
class TrajectoryParams:
    amplitude: tuple = (1.0, 1.0, 0.5)
    omega: tuple = (8.0, 8.0, 8.0)
    phase: tuple = (0.0, math.pi / 2, math.pi / 2)
    offset: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "amplitude", vector3("amplitude", self.amplitude, finite))
        object.__setattr__(self, "omega", vector3("omega", self.omega, nonnegative))
        object.__setattr__(self, "phase", vector3("phase", self.phase, finite))
        object.__setattr__(self, "offset", vector3("offset", self.offset, finite))


class Trajectory:
    """``evaluate(t)`` returns (x_d, v_d, a_d), each a list of 3."""

    __slots__ = ("params", "_rows")

    def __init__(self, params: TrajectoryParams | None = None):
        self.params = params or TrajectoryParams()
        p = self.params
        self._rows = tuple(zip(p.amplitude, p.omega, p.phase, p.offset))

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
