"""The disturbance-rejecting baseline: active disturbance rejection control (ADRC) with a linear
extended state observer on the computed-torque model, (7), (16).

Law (J. Han, "From PID to active disturbance rejection control", IEEE Trans. Industrial
Electronics 56(3), 2009; linear form and bandwidth parametrisation: Z. Gao, "Scaling and
bandwidth-parameterization based controller tuning", ACC 2003), per joint of (1) written as
x'' = M(x)^-1 (u - G(x)) + d with d = -M^-1 (tau_d + B<v, v> + C v^2) the total disturbance::

    ESO:  z1 ~ x, z2 ~ v, z3 ~ d        (:class:`ftmanip.models.observers.LinearExtendedStateObserver`)
    a   = a_d + K_D (v_d - z2) + K_P (x_d - z1) - z3
    tau = M(x) a + G(x),   u = sat(tau)                                        (7)

K_P = omega_c^2, K_D = 2 omega_c, observer poles at -omega_o = -5 omega_c (:data:`OBSERVER_RATIO`),
omega_c per joint group from the common tuning (``studies/tuning_adrc.toml``): :data:`OMEGA_C`.
The interface of :class:`ftmanip.models.finite_time.FiniteTimeController`; the hold c_tau of (16)
acts on v_hat = z2 before t_switch; the observer runs from t = 0 with the saturated command.
``taud_hat`` = -M(x) z3.  Design notes: docs/notes/baselines.md.
"""

from __future__ import annotations

from dataclasses import dataclass

from ftmanip.models import control as laws
from ftmanip.models.dynamics import ManipulatorModel, ManipulatorParams
from ftmanip.models.observers import LinearExtendedStateObserver
from ftmanip.models.parameters import POSITIVE, Parameters, nested, param
from ftmanip.models.control import controller_kind, controller_outputs
from ftmanip.models.kind import out

_JOINT1_U_UPPER = 224.0  # the corrected scenario's limits (E3), as in ftmanip.models.computed_torque
_JOINT1_U_LOWER = 163.0

OMEGA_C = (25.0, 200.0, 200.0)  # rad/s, controller bandwidth per joint (tuned: module docstring)
OBSERVER_RATIO = 5.0  # omega_o / omega_c (Gao's rule of thumb)


@dataclass(frozen=True)
class ADRCParams(Parameters):
    """Parameters; defaults: the corrected scenario's internal model, initial estimates, hold (16)
    and saturation (7), and the tuned bandwidths omega_c = (25, 200, 200) rad/s, omega_o = 5 omega_c."""

    model: ManipulatorParams = nested(ManipulatorParams, "internal model: ")
    omega_c: tuple = param(OMEGA_C, unit="rad/s", **POSITIVE,
                           description="controller bandwidth: K_P = omega_c^2, K_D = 2 omega_c (Gao 2003)")
    omega_o: tuple = param(tuple(OBSERVER_RATIO * w for w in OMEGA_C), unit="rad/s", **POSITIVE,
                           description="observer bandwidth: the extended state observer's poles at -omega_o (Gao 2003)")
    x_hat0: tuple = param((0.0, 0.0, 0.0), quantity="position", description="initial position estimate",
                          eq="Section V")
    v_hat0: tuple = param((5.0, -6.0, -3.0), quantity="velocity", description="initial velocity estimate",
                          eq="Section V")
    t_switch: float = laws.switch_time(0.25, "ADRC")
    hold_kp: tuple = laws.hold_stiffness()
    hold_kd: tuple = laws.hold_damping()
    u_upper: tuple = laws.upper_limit((_JOINT1_U_UPPER, 80.0, 80.0))
    u_lower: tuple = laws.lower_limit((_JOINT1_U_LOWER, 60.0, 60.0))

    @property
    def manipulator(self) -> ManipulatorParams:
        return self.model


class ADRCController(laws.ObserverEstimates):
    """ADRC law with its extended state observer.  Outputs after :meth:`output`: ``u``, ``tau``,
    ``x_hat``, ``v_hat`` (z1, z2), ``taud_hat`` (-M(x) z3, in the sign of tau_d in (1)) (lists of 3).

    The protocol of :class:`~ftmanip.models.finite_time.FiniteTimeController`: :meth:`output` at t_k
    returns u_k (direct feedthrough) without changing the state; :meth:`advance` commits the
    sample and predicts the observer to t_k + h with u_k held.
    """

    def __init__(self, params: ADRCParams | None = None):
        self.params = params or ADRCParams()
        self.model = ManipulatorModel(self.params.manipulator)  # E1: corrected C[3,2]
        self.reset()

    def reset(self):
        p = self.params
        self.eso = self.vobs = LinearExtendedStateObserver(p.omega_o, p.x_hat0, p.v_hat0)  # its velocity observer
        self.x_hold = [0.0, 0.0, 0.0]
        self.started = False
        self._cache = None
        self.u = [0.0] * 3
        self.tau = [0.0] * 3
        self.taud_hat = [0.0] * 3

    def get_state(self) -> dict:
        """Every evolving state, JSON-serialisable (floats round-trip exactly through repr)."""
        return {"x_hold": list(self.x_hold), "started": self.started, "eso": self.eso.get_state()}

    def set_state(self, state: dict):
        self.x_hold = [float(v) for v in state["x_hold"]]
        self.started = bool(state["started"])
        self.eso.set_state(state["eso"])
        self._cache = None

    def output(self, t, x, xd, vd, ad):
        """u_k = sat(tau_k) at t_k from x(t_k) and the reference at t_k: the observer corrected
        with x(t_k), then c_tau of (16) before t_switch, the ADRC law after it; (7)."""
        P = self.params
        model = self.model
        if not self.started:
            self.x_hold = list(x)  # committed by advance()
        eso = self.eso
        eso.correct(x)
        z1, z2, z3 = eso.x_hat, eso.v_hat, eso.d_hat
        _, (m22, m23, m33), p, _, _ = model.at(x[2], 0.0, 0.0)  # M(x), M(x)^-1: no velocity terms
        p11, p22, p23, p33 = p
        if laws.holding(t, P.t_switch):  # (16), as the other laws
            tau = laws.hold_torque(self.x_hold, x, z2, P.hold_kp, P.hold_kd, model.weight)
        else:                      # a - z3 through M(x), plus G(x)
            wc = P.omega_c
            a0, a1, a2 = (ad[j] + 2.0 * wc[j] * (vd[j] - z2[j]) + wc[j] * wc[j] * (xd[j] - z1[j]) - z3[j]
                          for j in range(3))
            tau = [model.m11 * a0 + model.weight, m22 * a1 + m23 * a2, m23 * a1 + m33 * a2]
        u = laws.saturate(tau, P.u_upper, P.u_lower)               # (7)
        # the observer's known acceleration F = M^-1 (u - G): f = -M^-1 G, pu = M^-1 u
        f = [-p11 * model.weight, 0.0, 0.0]
        pu = [p11 * u[0], p22 * u[1] + p23 * u[2], p23 * u[1] + p33 * u[2]]
        self.u, self.tau = u, tau
        self.taud_hat = [-model.m11 * z3[0], -(m22 * z3[1] + m23 * z3[2]), -(m23 * z3[1] + m33 * z3[2])]
        self._cache = (list(x), f, pu)
        return u

    def advance(self, h, t=None):
        """Commit the sample t_k and predict the observer to t_k + h with u_k held."""
        x, f, pu = self._cache
        self.eso.predict(h, x, f, pu)
        self.started = True
        self._cache = None


ADRC_CONTROLLER = controller_kind(
    "ADRCController",
    "Active disturbance rejection controller (linear extended state observer, Gao's bandwidth "
    "parametrisation) on the computed-torque model (a baseline for Chen et al., IEEE Access 2018); "
    "position feedback only",
    ADRCParams, ADRCController,
    (*controller_outputs("command of joint {i} before saturation, M(x) (a - z3) + G(x) or c_tau of (16)"),
     out("taud_hat", "force", "extended state observer's estimate -M(x) z3 of the torque the model leaves "
         "out, joint {i}")),
)
