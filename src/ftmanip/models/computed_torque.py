"""The baseline: computed-torque (inverse-dynamics) PD control with the same observer, (7), (16).

The textbook law (M. W. Spong, S. Hutchinson, M. Vidyasagar, "Robot Modeling and Control", Wiley
2006, ch. 8; B. Siciliano, L. Sciavicco, L. Villani, G. Oriolo, "Robotics: Modelling, Planning and
Control", Springer 2009, sec. 8.5.2) on the model (1) without tau_d, in the interface of
:class:`ftmanip.models.finite_time.FiniteTimeController` (u from x, x_d, v_d, a_d; joint positions
only), with its super-twisting velocity observer, saturation (7) and start-up hold (16)::

    a   = a_d + K_D (v_d - v_hat) + K_P (x_d - x)
    tau = M(x) a + B(x) <v_hat, v_hat> + C(x) v_hat^2 + G(x)      (inverse dynamics, (1), tau_d = 0)
    u   = sat(tau)                                                  (7)

K_P = diag(omega_n^2), K_D = diag(2 zeta omega_n), zeta = 1 (:data:`ZETA`, critical damping), omega_n
per joint group from the common tuning (ftmanip.analysis.tuning, ``studies/tuning_pd.toml``):
:data:`OMEGA_N`; :data:`OMEGA_N_TEXTBOOK` is the textbook's single value.  Before t_switch the hold
c_tau of (16) acts.  Design notes: docs/notes/baselines.md.
"""

from __future__ import annotations

from dataclasses import dataclass

from ftmanip.models import control as laws
from ftmanip.models.finite_time import DISCRETIZATIONS
from ftmanip.models.dynamics import ManipulatorModel, ManipulatorParams
from ftmanip.models.parameters import POSITIVE, Parameters, nested, param
from ftmanip.models.control import controller_kind, controller_outputs

# the corrected scenario's joint 1 limits (scenarios.JOINT1_U_UPPER / _LOWER, E3), repeated rather
# than imported so that scenarios.py may import this module (tests/models/test_baseline.py checks them)
_JOINT1_U_UPPER = 224.0
_JOINT1_U_LOWER = 163.0


OMEGA_N = (25.0, 300.0, 300.0)  # rad/s, natural frequency of the error dynamics per joint (tuned: module docstring)
OMEGA_N_TEXTBOOK = 20.0  # rad/s, the textbook's single value (module docstring)
ZETA = 1.0      # critical damping


@dataclass(frozen=True)
class ComputedTorqueParams(Parameters):
    """Parameters; defaults: the internal model, observer, saturation and start-up hold of the
    corrected scenario's :class:`~ftmanip.models.finite_time.ControllerParams`, and the gains
    kp = omega_n^2, kd = 2 zeta omega_n with the tuned omega_n = (25, 300, 300) rad/s, zeta = 1 (module
    docstring)."""

    # internal model (the plant's, eq (4))
    model: ManipulatorParams = nested(ManipulatorParams, "internal model: ")
    # PD gains of the error dynamics e'' + kd e' + kp e = 0
    kp: tuple = param(tuple(w * w for w in OMEGA_N), quantity="1/s2", **POSITIVE,
                      description="position gain K_P = omega_n^2 of the computed-torque law")
    kd: tuple = param(tuple(2.0 * ZETA * w for w in OMEGA_N), quantity="1/s", **POSITIVE,
                      description="velocity gain K_D = 2 zeta omega_n of the computed-torque law")
    # velocity observer: the super-twisting observer (Davila, Fridman, Levant 2005), as FiniteTimeController's
    sto_L: tuple = param((100.0, 1000.0, 2000.0), quantity="acceleration", **POSITIVE,
                         description="super-twisting bound L")
    second_order_observers: bool = param(True, description="the super-twisting velocity extrapolated with the known "
                                                           "command change (as the finite-time controller's)")
    discretization: str = param("implicit", choices=DISCRETIZATIONS,
                                description="discretisation of the super-twisting observer: explicit or implicit Euler (E4)")
    x_hat0: tuple = param((0.0, 0.0, 0.0), quantity="position", description="initial position estimate",
                          eq="Section V")
    v_hat0: tuple = param((5.0, -6.0, -3.0), quantity="velocity", description="initial velocity estimate",
                          eq="Section V")
    # start-up hold (16), the corrected scenario's values
    t_switch: float = laws.switch_time(0.25, "computed torque")
    hold_kp: tuple = laws.hold_stiffness()
    hold_kd: tuple = laws.hold_damping()
    # saturation (7), the corrected scenario's limits (E3)
    u_upper: tuple = laws.upper_limit((_JOINT1_U_UPPER, 80.0, 80.0))
    u_lower: tuple = laws.lower_limit((_JOINT1_U_LOWER, 60.0, 60.0))

    @property
    def manipulator(self) -> ManipulatorParams:
        return self.model


class ComputedTorqueController(laws.ObserverEstimates):
    """Computed-torque PD law with the velocity observer.  Outputs after :meth:`output`: ``u``,
    ``tau``, ``x_hat``, ``v_hat`` (lists of 3).

    The protocol of :class:`~ftmanip.models.finite_time.FiniteTimeController`: :meth:`output` at t_k
    from x(t_k) and the reference at t_k returns u_k (direct feedthrough) and does not change the
    state (it may be called again at the same sample); :meth:`advance` commits the sample and
    moves the observer to t_k + h with u_k held.
    """

    def __init__(self, params: ComputedTorqueParams | None = None):
        self.params = params or ComputedTorqueParams()
        self.model = ManipulatorModel(self.params.manipulator)  # E1: corrected C[3,2]
        self.reset()

    # --- state ----------------------------------------------------------------------------
    def reset(self):
        p = self.params
        self.vobs = laws.velocity_observer(p)
        self.x_hold = [0.0, 0.0, 0.0]   # position held by c_tau of (16)
        self.started = False
        self._cache = None
        self.u = [0.0] * 3
        self.tau = [0.0] * 3

    def get_state(self) -> dict:
        """Every evolving state, JSON-serialisable (floats round-trip exactly through repr)."""
        return {"x_hold": list(self.x_hold), "started": self.started, "vobs": self.vobs.get_state()}

    def set_state(self, state: dict):
        self.x_hold = [float(v) for v in state["x_hold"]]
        self.started = bool(state["started"])
        self.vobs.set_state(state["vobs"])
        self._cache = None

    # --- the sample ---------------------------------------------------------------------------
    def output(self, t, x, xd, vd, ad):
        """u_k = sat(tau_k) at t_k from x(t_k) and the reference at t_k.

        v_hat_k: the observer corrected with x(t_k) (as FiniteTimeController).  Before t_switch
        tau_k = c_tau of (16) = hold_kp (x(0) - x) - hold_kd v_hat + G; after it the
        computed-torque law tau_k = M(x) a + B<v_hat, v_hat> + C v_hat^2 + G with
        a = a_d + kd (v_d - v_hat) + kp (x_d - x), i.e. ``model.inverse_dynamics(x, v_hat, a)``
        (tau_d = 0), evaluated through ``model.at`` like FiniteTimeController.  u_k: (7).
        """
        P = self.params
        model = self.model
        if not self.started:
            self.x_hold = list(x)  # committed by advance(): output() may be called again at t_0
        self.vobs.correct(x)
        vh = self.vobs.v_hat

        _, (m22, m23, m33), p, _, (h2, h3) = model.at(x[2], vh[1], vh[2])
        p11, p22, p23, p33 = p
        if laws.holding(t, P.t_switch):  # (16)
            tau = laws.hold_torque(self.x_hold, x, vh, P.hold_kp, P.hold_kd, model.weight)
        else:                      # computed torque: inverse dynamics (1) at (x, v_hat, a), tau_d = 0
            a0, a1, a2 = self.acceleration(x, xd, vd, ad, vh)
            tau = [model.m11 * a0 + model.weight, (m22 * a1 + m23 * a2) + h2, (m23 * a1 + m33 * a2) + h3]
        u = laws.saturate(tau, P.u_upper, P.u_lower)              # (7)
        # the observer's known acceleration: f(x, v_hat) + M^-1 u (Remark 1), as FiniteTimeController
        f = [-p11 * model.weight, -(p22 * h2 + p23 * h3), -(p23 * h2 + p33 * h3)]
        pu = [p11 * u[0], p22 * u[1] + p23 * u[2], p23 * u[1] + p33 * u[2]]
        self.u, self.tau = u, tau
        self._cache = (list(x), f, pu)
        return u

    def acceleration(self, x, xd, vd, ad, vh):
        """The outer loop of the computed-torque law: a = a_d + K_D (v_d - v_hat) + K_P (x_d - x)."""
        kp, kd = self.params.kp, self.params.kd
        return (ad[0] + kd[0] * (vd[0] - vh[0]) + kp[0] * (xd[0] - x[0]),
                ad[1] + kd[1] * (vd[1] - vh[1]) + kp[1] * (xd[1] - x[1]),
                ad[2] + kd[2] * (vd[2] - vh[2]) + kp[2] * (xd[2] - x[2]))

    def advance(self, h, t=None):
        """Commit the sample t_k and move the observer to t_k + h with u_k held."""
        x, f, pu = self._cache
        self.vobs.predict(h, x, f, pu, self.model)
        self.started = True
        self._cache = None


COMPUTED_TORQUE_CONTROLLER = controller_kind(
    "ComputedTorqueController",
    "Computed-torque PD trajectory tracking controller with a super-twisting velocity observer "
    "(the baseline of Chen et al., IEEE Access 2018); position feedback only",
    ComputedTorqueParams, ComputedTorqueController,
    controller_outputs("computed torque of joint {i} before saturation (c_tau of (16) before t_switch)"),
)
