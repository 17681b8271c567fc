"""Rigid P-R-R manipulator dynamics, eqs (1)-(6) of Chen et al. (2018).

Joint 1 is prismatic and vertical (m, N); joints 2 and 3 are revolute and form a horizontal
planar two-link arm (rad, N.m).  The equation of motion (1) is

    tau = M(x) a + B(x) <v,v> + C(x) v^2 + G(x) + tau_d

with <v,v> = [v1 v2, v1 v3, v2 v3] and v^2 = [v1^2, v2^2, v3^2].  M is block diagonal (joint 1
decouples), so everything here is scalar arithmetic: for 3x3 work pure Python beats numpy about
fifteenfold per call (0.5 us against 7.5 us, ``python benchmarks/bench_kernels.py``).

E1: the printed C[3,2] = -l2 l3 m3 sin(x3)/2 does not follow from the Lagrangian of (4); the
Lagrangian gives +l2 l3 m3 sin(x3)/2 (then M' - 2C is skew-symmetric and free motion conserves
energy).  ``c32_as_printed=True`` reproduces the printed sign.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ftmanip.models.parameters import Parameters, param

_sin = math.sin
_cos = math.cos
_sqrt = math.sqrt


# upper bounds of the model's parameters: far beyond any arm, and far below what overflows (2)-(4)
MAX_MASS = 1e6     # kg
MAX_LENGTH = 1e3   # m


@dataclass(frozen=True)
class ManipulatorParams(Parameters):
    """Inertial parameters of Section V: m1 = m2 = m3 = 1 kg, l2 = l3 = 0.2 m; g is not given
    in the paper (9.81 m/s^2 used)."""

    m1: float = param(1.0, unit="kg", min=0.0, min_open=True, max=MAX_MASS, description="mass of link 1", eq="(2)-(4)")
    m2: float = param(1.0, unit="kg", min=0.0, min_open=True, max=MAX_MASS, description="mass of link 2", eq="(2)-(4)")
    m3: float = param(1.0, unit="kg", min=0.0, min_open=True, max=MAX_MASS, description="mass of link 3", eq="(2)-(4)")
    l2: float = param(0.2, unit="m", min=0.0, min_open=True, max=MAX_LENGTH, description="length of link 2", eq="(2)-(4)")
    l3: float = param(0.2, unit="m", min=0.0, min_open=True, max=MAX_LENGTH, description="length of link 3", eq="(2)-(4)")
    g: float = param(9.81, unit="m/s2", min=0.0, description="gravity along joint 1", eq="(3)")


class ManipulatorModel:
    """M, B, C, G of eqs (2)-(4), forward/inverse dynamics and mechanical energy.

    Matrices are returned as nested lists (row = joint).  Hot-path users call
    :meth:`inverse_mass`, :meth:`coriolis` and :meth:`forward_dynamics`.
    """

    __slots__ = ("params", "m11", "k22", "k23", "m33", "a", "weight", "c32")

    def __init__(self, params: ManipulatorParams | None = None, c32_as_printed: bool = False):
        p = params or ManipulatorParams()
        self.params = p
        self.m11 = p.m1 + p.m2 + p.m3
        self.k22 = p.m2 * p.l2 ** 2 / 3 + p.m3 * p.l3 ** 2 / 3 + p.m3 * p.l2 ** 2
        self.k23 = p.m3 * p.l3 ** 2 / 3
        self.m33 = p.m3 * p.l3 ** 2 / 3
        self.a = p.l2 * p.l3 * p.m3
        self.weight = (p.m1 + p.m2 + p.m3) * p.g  # G(x)[1], eq (3)
        self.c32 = -0.5 * self.a if c32_as_printed else 0.5 * self.a  # E1

    # --- matrices, eqs (2)-(4) ------------------------------------------------------------
    def mass_matrix(self, x):
        """M(x), eq (4)."""
        c3 = _cos(x[2])
        m22 = self.k22 + self.a * c3
        m23 = self.k23 + 0.5 * self.a * c3
        return [[self.m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, self.m33]]

    def B(self, x):
        """B(x) of (1), multiplying <v,v> = [v1 v2, v1 v3, v2 v3]: only B[2,3] = -l2 l3 m3 sin x3."""
        return [[0.0, 0.0, 0.0], [0.0, 0.0, -self.a * _sin(x[2])], [0.0, 0.0, 0.0]]

    def C(self, x):
        """C(x) of (1), multiplying v^2: C[2,3] = -l2 l3 m3 sin(x3)/2, C[3,2] per E1."""
        s3 = _sin(x[2])
        return [[0.0, 0.0, 0.0], [0.0, 0.0, -0.5 * self.a * s3], [0.0, self.c32 * s3, 0.0]]

    def G(self, x):
        """G(x) = [(m1 + m2 + m3) g, 0, 0], eq (3)."""
        return [self.weight, 0.0, 0.0]

    # --- hot path -------------------------------------------------------------------------
    def coriolis(self, x3, v2, v3):
        """B(x)<v,v> + C(x) v^2, rows 2 and 3 (row 1 is zero)."""
        s3 = _sin(x3)
        return (-self.a * s3 * (v2 * v3 + 0.5 * v3 * v3), self.c32 * s3 * v2 * v2)

    def inverse_mass(self, x3):
        """p(x) = M(x)^-1 of (5) as (p11, p22, p23, p33) (p12 = p13 = 0)."""
        c3 = _cos(x3)
        m22 = self.k22 + self.a * c3
        m23 = self.k23 + 0.5 * self.a * c3
        m33 = self.m33
        det = m22 * m33 - m23 * m23
        return (1.0 / self.m11, m33 / det, -m23 / det, m22 / det)

    def lambda_max_inv_mass(self, x3):
        """lambda_max(M^-1) = 1 / lambda_min(M) (the largest of joint 1's and the 2x2 block's)."""
        c3 = _cos(x3)
        m22 = self.k22 + self.a * c3
        m23 = self.k23 + 0.5 * self.a * c3
        m33 = self.m33
        tr = m22 + m33
        det = m22 * m33 - m23 * m23
        lmin = 0.5 * (tr - _sqrt(max(tr * tr - 4.0 * det, 0.0)))
        return max(1.0 / self.m11, 1.0 / lmin)

    def at(self, x3, v2, v3):
        """Everything a controller sample needs at one configuration, each term computed once:
        (sin x3, (m22, m23, m33), p as in :meth:`inverse_mass`, lambda_max(M^-1),
        (B<v,v> + C v^2) rows 2 and 3).  Same operations as the single-purpose methods."""
        s3 = _sin(x3)
        c3 = _cos(x3)
        a = self.a
        m22 = self.k22 + a * c3
        m23 = self.k23 + 0.5 * a * c3
        m33 = self.m33
        det = m22 * m33 - m23 * m23
        p = (1.0 / self.m11, m33 / det, -m23 / det, m22 / det)
        tr = m22 + m33
        lmin = 0.5 * (tr - _sqrt(max(tr * tr - 4.0 * det, 0.0)))
        lam = max(1.0 / self.m11, 1.0 / lmin)
        h = (-a * s3 * (v2 * v3 + 0.5 * v3 * v3), self.c32 * s3 * v2 * v2)
        return s3, (m22, m23, m33), p, lam, h

    def forward_dynamics(self, x, v, tau, tau_d):
        """a = M^-1 (tau - B<v,v> - C v^2 - G - tau_d), eq (1) solved for the acceleration."""
        s3 = _sin(x[2])
        c3 = _cos(x[2])
        a = self.a
        m22 = self.k22 + a * c3
        m23 = self.k23 + 0.5 * a * c3
        m33 = self.m33
        r1 = tau[0] - self.weight - tau_d[0]
        r2 = tau[1] + a * s3 * (v[1] * v[2] + 0.5 * v[2] * v[2]) - tau_d[1]
        r3 = tau[2] - self.c32 * s3 * v[1] * v[1] - tau_d[2]
        det = m22 * m33 - m23 * m23
        return [r1 / self.m11, (m33 * r2 - m23 * r3) / det, (m22 * r3 - m23 * r2) / det]

    def inverse_dynamics(self, x, v, acc, tau_d=(0.0, 0.0, 0.0)):
        """tau of eq (1) for a given acceleration."""
        M = self.mass_matrix(x)
        h2, h3 = self.coriolis(x[2], v[1], v[2])
        h = (0.0, h2, h3)
        G = self.G(x)
        return [sum(M[i][j] * acc[j] for j in range(3)) + h[i] + G[i] + tau_d[i] for i in range(3)]

    def f(self, x, v):
        """f(x, v) = -p (B<v,v> + C v^2) - p G of (5)-(6)."""
        p11, p22, p23, p33 = self.inverse_mass(x[2])
        h2, h3 = self.coriolis(x[2], v[1], v[2])
        return [-p11 * self.weight, -(p22 * h2 + p23 * h3), -(p23 * h2 + p33 * h3)]

    def energy(self, x, v):
        """Mechanical energy 0.5 v'Mv + (m1 + m2 + m3) g x1 (joint 1 vertical)."""
        c3 = _cos(x[2])
        m22 = self.k22 + self.a * c3
        m23 = self.k23 + 0.5 * self.a * c3
        kin = 0.5 * (self.m11 * v[0] ** 2 + m22 * v[1] ** 2 + 2.0 * m23 * v[1] * v[2] + self.m33 * v[2] ** 2)
        return kin + self.weight * x[0]
