"""The plant: dynamics (1) with the bounded disturbance of Section V, integrated over a held
command (zero-order hold).

Integration is classical RK4 on sub-steps no longer than ``max_step``.  Why not scipy: a
``solve_ivp`` call per 1e-4 s communication step costs about 75 us against about 3.6 us for one
RK4 sub-step here (``python benchmarks/bench_kernels.py``), and at max_step = 1e-4 s RK4 matches a
solve_ivp(rtol=1e-10) solution to about 1e-9 (``tests/models/test_plant.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ftmanip.models.dynamics import ManipulatorModel, ManipulatorParams
from ftmanip.models.parameters import Parameters, param
from ftmanip.models.kind import Dependency, Kind, inp, out

_sin = math.sin
_cos = math.cos
MAX_SUBSTEPS = 10**6  # per step: about 4 s of computing; a larger step is refused, not run for minutes


@dataclass(frozen=True)
class DisturbanceParams(Parameters):
    """tau_d(t, x) = (dist_offset + dist_amp sin(dist_freq t)) [1, 1, 1] + dist_pos_gain x.

    Section V uses (1 + sin t)[1, 1, 1] + 0.2 x(t)."""

    dist_offset: float = param(1.0, description="disturbance offset (N or N.m)", eq="Section V")
    dist_amp: float = param(1.0, min=0.0, description="disturbance amplitude (N or N.m)", eq="Section V")
    dist_freq: float = param(1.0, unit="rad/s", min=0.0, description="disturbance frequency", eq="Section V")
    dist_pos_gain: float = param(0.2, description="disturbance gain on x (N/m or N.m/rad)", eq="Section V")

    def __call__(self, t, x):
        base = self.dist_offset + self.dist_amp * _sin(self.dist_freq * t)
        k = self.dist_pos_gain
        return [base + k * x[0], base + k * x[1], base + k * x[2]]


@dataclass(frozen=True)
class PlantParams(Parameters):
    """Everything the plant needs.  x0, v0: Section V, x(0) = [-pi/3, -pi, pi/3], v(0) = 0.

    Friction, which the paper's robustness claim includes but its model (1) does not: per joint
    F = friction_viscous v + friction_coulomb tanh(v / friction_velocity), opposing the motion.
    tanh regularises the Coulomb sign so the right-hand side stays smooth for RK4; below
    friction_velocity the Coulomb part acts as extra viscous damping friction_coulomb /
    friction_velocity.  Its stiffness is bounded (see :attr:`Plant.substep`), so the sub-step is
    shortened where friction would make RK4 unstable.  Zero friction (the default) leaves the
    plant exactly as in the paper."""

    manipulator: ManipulatorParams = field(default_factory=ManipulatorParams)
    disturbance: DisturbanceParams = field(default_factory=DisturbanceParams)
    x0: tuple = param((-math.pi / 3, -math.pi, math.pi / 3), quantity="position",
                      description="initial position", eq="Section V")
    v0: tuple = param((0.0, 0.0, 0.0), quantity="velocity", description="initial velocity", eq="Section V")
    friction_viscous: tuple = param((0.0, 0.0, 0.0), quantity="damping", min=0.0,
                                    description="viscous friction coefficient (not in the paper)")
    friction_coulomb: tuple = param((0.0, 0.0, 0.0), quantity="force", min=0.0,
                                    description="Coulomb friction force or torque (not in the paper)")
    friction_velocity: tuple = param((1e-3, 1e-3, 1e-3), quantity="velocity", min=0.0, min_open=True,
                                     description="velocity scale of the tanh regularisation of the Coulomb friction")
    max_step: float = param(1e-4, unit="s", min=0.0, min_open=True, description="upper bound of the internal RK4 sub-step")

    @property
    def has_friction(self) -> bool:
        return any(self.friction_viscous) or any(self.friction_coulomb)


class Plant:
    """State y = [x1, x2, x3, v1, v2, v3]; :meth:`step` advances it over [t, t + h] with the
    command ``u`` and the extra external disturbance ``tau_ext`` held."""

    __slots__ = ("params", "model", "dist", "t", "y", "substep", "_k", "_c32", "_w", "_m11", "_a",
                 "_rhs_used", "_u", "_ext")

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
        self.substep = self.params.max_step
        self._rhs_used = self._rhs
        if self.params.has_friction:
            self.substep = min(self.substep, self._friction_substep())
            self._rhs_used = self._rhs_friction
        self.reset()

    def _friction_substep(self) -> float:
        """A sub-step short enough for RK4 with friction: h lambda <= 1 (RK4 is stable up to 2.78)
        for the stiffest friction mode.  M is block diagonal, so the modes of joint 1 and of the
        revolute pair are bounded apart: lambda = (f_v1 + f_c1 / v_s1) / m11 and
        lambda_max(M_23^-1) max_{j=2,3} (f_vj + f_cj / v_sj).  (One bound for all three joints,
        lambda_max(M^-1) max_j, took joint 1's guide friction with joint 3's small inertia, and
        sub-steps some 100 times shorter than needed.)"""
        p = self.params
        stiff = [fv + fc / vs for fv, fc, vs in zip(p.friction_viscous, p.friction_coulomb, p.friction_velocity)]
        lam1 = stiff[0] / self.model.m11
        # M depends on cos x3; lambda_max_inv_mass is the block's when it exceeds 1/m11
        lam_block = max(self.model.lambda_max_inv_mass(math.pi * i / 360) for i in range(361))
        lam = max(lam1, lam_block * max(stiff[1], stiff[2]))
        return 1.0 / lam if lam > 0.0 else self.params.max_step

    def friction(self, v):
        """The friction force or torque on each joint at velocity ``v`` (opposing it)."""
        p = self.params
        return [fv * w + fc * math.tanh(w / vs)
                for fv, fc, vs, w in zip(p.friction_viscous, p.friction_coulomb, p.friction_velocity, v)]

    def reset(self):
        self.t = 0.0
        self.y = list(self.params.x0) + list(self.params.v0)
        self._u = self._ext = (0.0, 0.0, 0.0)

    # --- the model protocol of ftmanip.models.kind: inputs u, tau_ext; outputs x, v, tau_d, energy ---------
    def output(self, t, u, tau_ext):
        """Sample the command and the external disturbance at t (held by :meth:`advance`)."""
        self.t = t
        self._u = u
        self._ext = tau_ext

    @property
    def disturbance(self):
        """The output tau_d: :meth:`tau_d` at the sampled time and external disturbance."""
        return self.tau_d(self.t, self._ext)

    @property
    def mechanical_energy(self):
        return self.energy()

    def get_state(self) -> dict:
        return {"y": list(self.y)}

    def set_state(self, state: dict):
        self.y = [float(q) for q in state["y"]]

    # the outputs x and v are the two halves of y (their signals are views of it: ftmanip.models.kind)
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
        """dy/dt of (5): x' = v, v' = M^-1 (u - B<v,v> - C v^2 - G - tau_d(t, x)).

        Written out rather than through ``model.forward_dynamics`` and the disturbance: about half
        the cost per call, four calls per RK4 sub-step, which is some 2 us of a 25 us macro step
        (``python benchmarks/bench_kernels.py``); tests/models/test_plant.py pins the two together."""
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

    def _rhs_friction(self, t, y, u1, u2, u3):
        """dy/dt with friction: the friction force acts like a command against the motion."""
        f1, f2, f3 = self.friction(y[3:6])
        return self._rhs(t, y, u1 - f1, u2 - f2, u3 - f3)

    def step(self, t, h, u, tau_ext=(0.0, 0.0, 0.0)):
        """Advance from t to t + h with u and tau_ext held (:meth:`advance`)."""
        self._u = u
        self._ext = tau_ext
        return self.advance(h, t)

    def advance(self, h, t=None):
        """Advance from t (default: the sample's) to t + h with the sampled inputs held (RK4,
        ceil(h / substep) equal sub-steps; substep = max_step without friction).  The caller's t
        is used (not an accumulated one) so that every master sees the same disturbance times."""
        if t is None:
            t = self.t
        u, tau_ext = self._u, self._ext
        n = max(1, math.ceil(h / self.substep - 1e-9))
        if n > MAX_SUBSTEPS:
            raise ValueError(f"a step of h = {h:g} s needs {n:.3g} RK4 sub-steps of {self.substep:g} s: the limit is "
                             f"{MAX_SUBSTEPS:.0e} per step (a shorter communication step, or a larger max_step)")
        dt = h / n
        u1 = u[0] - tau_ext[0]  # tau_ext adds to tau_d of (1)
        u2 = u[1] - tau_ext[1]
        u3 = u[2] - tau_ext[2]
        rhs = self._rhs_used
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


PLANT = Kind(
    "Manipulator3DOF",
    "3-DOF P-R-R manipulator (Chen et al., IEEE Access 2018, eqs (1)-(6)) with the disturbance "
    "tau_d = (dist_offset + dist_amp sin(dist_freq t)) [1,1,1] + dist_pos_gain x + tau_ext",
    PlantParams, Plant,
    (inp("u", "force", "joint {i} actuator force/torque (held over the step)"),
     inp("tau_ext", "force", "extra external disturbance on joint {i}"),
     out("x", "position", "joint {i} position", attr="y", offset=0),
     out("v", "velocity", "joint {i} velocity", attr="y", offset=3),
     out("tau_d", "force", "total disturbance acting on joint {i} (model + tau_ext)", attr="disturbance"),
     # computed with tau_d only when read (recording), not every step
     out("energy", unit="J", size=0, description="mechanical energy 0.5 v'M(x)v + (m1+m2+m3) g x1", lazy=True,
         attr="mechanical_energy")),
    (Dependency("tau_d", ("tau_ext",), elementwise=True),),
    (0.0, 10.0, 1e-3)
)
