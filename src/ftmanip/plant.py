"""The plant: dynamics (1) with the bounded disturbance of Section V, integrated over a held
command (zero-order hold).

Integration is classical RK4 on sub-steps no longer than ``max_step``.  Why not scipy: a
``solve_ivp`` call per 1e-4 s communication step costs about 75 us against about 3.6 us for one
RK4 sub-step here (``python benchmarks/bench_kernels.py``), and at max_step = 1e-4 s RK4 matches a
solve_ivp(rtol=1e-10) solution to about 1e-9 (``tests/test_plant.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .dynamics import ManipulatorModel, ManipulatorParams
from .validation import finite, nonnegative, positive, vector3

_sin = math.sin
_cos = math.cos


@dataclass(frozen=True)
class DisturbanceParams:
    """tau_d(t, x) = (dist_offset + dist_amp sin(dist_freq t)) [1, 1, 1] + dist_pos_gain x.

    Section V uses (1 + sin t)[1, 1, 1] + 0.2 x(t)."""

    dist_offset: float = 1.0
    dist_amp: float = 1.0
    dist_freq: float = 1.0
    dist_pos_gain: float = 0.2

    def __post_init__(self):
        finite("dist_offset", self.dist_offset)
        nonnegative("dist_amp", self.dist_amp)
        nonnegative("dist_freq", self.dist_freq)
        finite("dist_pos_gain", self.dist_pos_gain)

    def __call__(self, t, x):
        base = self.dist_offset + self.dist_amp * _sin(self.dist_freq * t)
        k = self.dist_pos_gain
        return [base + k * x[0], base + k * x[1], base + k * x[2]]


@dataclass(frozen=True)
class PlantParams:
    """Everything the plant needs.  x0, v0: Section V, x(0) = [-pi/3, -pi, pi/3], v(0) = 0.
    ``max_step``: upper bound of the internal RK4 sub-step (s)."""

    manipulator: ManipulatorParams = field(default_factory=ManipulatorParams)
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)
    x0: tuple = (-math.pi / 3, -math.pi, math.pi / 3)
    v0: tuple = (0.0, 0.0, 0.0)
    max_step: float = 1e-4

    def __post_init__(self):
        object.__setattr__(self, "x0", vector3("x0", self.x0))
        object.__setattr__(self, "v0", vector3("v0", self.v0))
        positive("max_step", self.max_step)


class Plant:
    """State y = [x1, x2, x3, v1, v2, v3]; :meth:`step` advances it over [t, t + h] with the
    command ``u`` and the extra external disturbance ``tau_ext`` held."""

    __slots__ = ("params", "model", "dist", "t", "y", "_k", "_c32", "_w", "_m11", "_a")

    def __init__(self, params: PlantParams | None = None, c32_as_printed: bool = False):
        self.params = params or PlantParams()
        self.model = ManipulatorModel(self.params.manipulator, c32_as_printed=c32_as_printed)
        self.dist = self.params.disturbance
        m = self.model
        self._k = (m.k22, m.k23, m.m33)
        self._c32 = m.c32
        self._w = m.weight
        self._m11 = m.m11
        self._a = m.a
        self.reset()

    def reset(self):
        self.t = 0.0
        self.y = list(self.params.x0) + list(self.params.v0)

    @property
    def x(self):
        return self.y[0:3]

    @property
    def v(self):
        return self.y[3:6]

    def tau_d(self, t=None, tau_ext=(0.0, 0.0, 0.0)):
        """Total disturbance acting: the model's tau_d(t, x) plus ``tau_ext``."""
        d = self.dist(self.t if t is None else t, self.y)
        return [d[0] + tau_ext[0], d[1] + tau_ext[1], d[2] + tau_ext[2]]

    def energy(self):
        return self.model.energy(self.y[0:3], self.y[3:6])

    def _rhs(self, t, y, u1, u2, u3):
        """dy/dt of (5): x' = v, v' = M^-1 (u - B<v,v> - C v^2 - G - tau_d(t, x))."""
        x1, x2, x3, v1, v2, v3 = y
        d = self.dist
        base = d.dist_offset + d.dist_amp * _sin(d.dist_freq * t)
        kx = d.dist_pos_gain
        s3 = _sin(x3)
        c3 = _cos(x3)
        a = self._a
        k22, k23, m33 = self._k
        m22 = k22 + a * c3
        m23 = k23 + 0.5 * a * c3
        r1 = u1 - self._w - base - kx * x1
        r2 = u2 + a * s3 * (v2 * v3 + 0.5 * v3 * v3) - base - kx * x2
        r3 = u3 - self._c32 * s3 * v2 * v2 - base - kx * x3
        det = m22 * m33 - m23 * m23
        return (v1, v2, v3, r1 / self._m11, (m33 * r2 - m23 * r3) / det, (m22 * r3 - m23 * r2) / det)

    def step(self, t, h, u, tau_ext=(0.0, 0.0, 0.0)):
        """Advance from t to t + h (RK4, ceil(h / max_step) equal sub-steps).  The caller's t is
        used (not an accumulated one) so that every master sees the same disturbance times."""
        n = max(1, math.ceil(h / self.params.max_step - 1e-9))
        dt = h / n
        u1 = u[0] - tau_ext[0]  # tau_ext adds to tau_d of (1)
        u2 = u[1] - tau_ext[1]
        u3 = u[2] - tau_ext[2]
        rhs = self._rhs
        y = self.y
        t0 = t
        half = 0.5 * dt
        sixth = dt / 6.0
        y0, y1, y2, y3, y4, y5 = y
        for i in range(n):  # unrolled: this is the plant FMU's doStep
            t = t0 + i * dt
            a0, a1, a2, a3, a4, a5 = rhs(t, (y0, y1, y2, y3, y4, y5), u1, u2, u3)
            b0, b1, b2, b3, b4, b5 = rhs(t + half, (y0 + half * a0, y1 + half * a1, y2 + half * a2,
                                                    y3 + half * a3, y4 + half * a4, y5 + half * a5), u1, u2, u3)
            c0, c1, c2, c3, c4, c5 = rhs(t + half, (y0 + half * b0, y1 + half * b1, y2 + half * b2,
                                                    y3 + half * b3, y4 + half * b4, y5 + half * b5), u1, u2, u3)
            d0, d1, d2, d3, d4, d5 = rhs(t + dt, (y0 + dt * c0, y1 + dt * c1, y2 + dt * c2,
                                                  y3 + dt * c3, y4 + dt * c4, y5 + dt * c5), u1, u2, u3)
            y0 += sixth * (a0 + 2.0 * (b0 + c0) + d0)
            y1 += sixth * (a1 + 2.0 * (b1 + c1) + d1)
            y2 += sixth * (a2 + 2.0 * (b2 + c2) + d2)
            y3 += sixth * (a3 + 2.0 * (b3 + c3) + d3)
            y4 += sixth * (a4 + 2.0 * (b4 + c4) + d4)
            y5 += sixth * (a5 + 2.0 * (b5 + c5) + d5)
        y = [y0, y1, y2, y3, y4, y5]
        self.y = y
        self.t = t0 + h
        return y
