"""The computed-torque PID baseline: the computed-torque PD law of ftmanip.models.computed_torque
with an integral of the position error and conditional-integration anti-windup."""

from __future__ import annotations

from dataclasses import dataclass

from ftmanip.models.computed_torque import ComputedTorqueController, ComputedTorqueParams
from ftmanip.models import control as laws
from ftmanip.models.control import controller_kind, controller_outputs
from ftmanip.models.parameters import POSITIVE, param

OMEGA_PID = (5.0, 150.0, 150.0)  # rad/s, the triple pole per joint (tuned: ComputedTorquePIDController)


@dataclass(frozen=True)
class ComputedTorquePIDParams(ComputedTorqueParams):
    """Parameters of :class:`ComputedTorquePIDController`: those of :class:`ComputedTorqueParams`
    (the same model, observer, hold (16) and saturation (7)) and the integral gain; defaults: the
    three poles of the error dynamics at -omega with the tuned omega = (5, 150, 150) rad/s."""

    kp: tuple = param(tuple(3.0 * w * w for w in OMEGA_PID), quantity="1/s2", **POSITIVE,
                      description="position gain K_P = 3 omega^2 of the computed-torque PID law")
    kd: tuple = param(tuple(3.0 * w for w in OMEGA_PID), quantity="1/s", **POSITIVE,
                      description="velocity gain K_D = 3 omega of the computed-torque PID law")
    ki: tuple = param(tuple(w ** 3 for w in OMEGA_PID), unit="1/s3", min=0.0,
                      description="integral gain K_I = omega^3 of the computed-torque PID law")


class ComputedTorquePIDController(ComputedTorqueController):
    """Computed-torque PID law with the velocity observer and conditional-integration anti-windup.

    The outer loop of :class:`ComputedTorqueController` with an integral of the position error
    (Siciliano et al. 2009, sec. 8.5.2, who add it against the residual of an inexact model;
    Spong et al. 2006, sec. 8.3)::

        xi' = x_d - x                                    (from t_switch of (16) on, xi(t_switch) = 0)
        a   = a_d + K_D (v_d - v_hat) + K_P (x_d - x) + K_I xi
        tau = M(x) a + B(x) <v_hat, v_hat> + C(x) v_hat^2 + G(x),   u = sat(tau)   (7)

    Gains: the three poles at -omega, (s + omega)^3, i.e. K_P = 3 omega^2, K_D = 3 omega,
    K_I = omega^3, omega per joint group from the common tuning (ftmanip.analysis.tuning,
    ``studies/tuning_pid.toml``): :data:`OMEGA_PID`.

    Anti-windup: conditional integration (clamping; K. J. Astrom, T. Hagglund, "Advanced PID
    Control", ISA 2006, sec. 3.5): at a sample where (7) is active on joint j (u_j != tau_j) and
    the error would push tau_j further beyond the limit (e_j (tau_j - u_j) > 0), xi_j is not
    integrated.  The integral is a forward Euler sum over the controller's samples,
    xi_{k+1} = xi_k + h e_k.  Design notes (the error dynamics, the tuned omega, why clamping):
    docs/notes/baselines.md.
    """

    def __init__(self, params: ComputedTorquePIDParams | None = None):
        super().__init__(params or ComputedTorquePIDParams())

    def reset(self):
        super().reset()
        self.xi = [0.0, 0.0, 0.0]
        self._pending = None

    def get_state(self) -> dict:
        return {**super().get_state(), "xi": list(self.xi)}

    def set_state(self, state: dict):
        super().set_state(state)
        self.xi = [float(v) for v in state["xi"]]
        self._pending = None

    def acceleration(self, x, xd, vd, ad, vh):
        a = super().acceleration(x, xd, vd, ad, vh)
        ki, xi = self.params.ki, self.xi
        return a[0] + ki[0] * xi[0], a[1] + ki[1] * xi[1], a[2] + ki[2] * xi[2]

    def output(self, t, x, xd, vd, ad):
        """u_k as :meth:`ComputedTorqueController.output`, with K_I xi_k in a; records which
        joints integrate over the coming step (conditional integration)."""
        u = super().output(t, x, xd, vd, ad)
        if laws.holding(t, self.params.t_switch):
            self._pending = None
        else:
            tau = self.tau
            e = [xd[j] - x[j] for j in range(3)]
            self._pending = [0.0 if u[j] != tau[j] and e[j] * (tau[j] - u[j]) > 0.0 else e[j] for j in range(3)]
        return u

    def advance(self, h, t=None):
        """Commit the sample: the observer as the PD's, xi_{k+1} = xi_k + h e_k where allowed."""
        e = self._pending
        super().advance(h)
        if e is not None:
            self.xi = [self.xi[j] + h * e[j] for j in range(3)]
        self._pending = None


COMPUTED_TORQUE_PID_CONTROLLER = controller_kind(
    "ComputedTorquePIDController",
    "Computed-torque PID trajectory tracking controller with conditional-integration anti-windup and "
    "a super-twisting velocity observer (a baseline for Chen et al., IEEE Access 2018); position feedback only",
    ComputedTorquePIDParams, ComputedTorquePIDController,
    controller_outputs("computed torque of joint {i} before saturation (c_tau of (16) before t_switch)"),
)
