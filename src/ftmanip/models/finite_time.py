"""The nonlinear sliding-mode controller with its observers, eqs (7), (9), (11), (12), (16).

Discrete time, exactly what the controller FMU does once per communication step:

* :meth:`FiniteTimeController.output` at t_k, from the measured x(t_k) and the reference at
  t_k, returns the command u_k = sat(tau_k) (direct feedthrough from x to u, no delay);
* :meth:`FiniteTimeController.advance` then moves every observer and integrator state from t_k
  to t_k + h with u_k held (explicit Euler at the actual step h).

Readings and corrections (see docs/paper-reproduction.md):

* s: (11) needs e_v', which is not measured.  The derivation (21)->(22) gives s = phi + tau_s + w;
  phi is replaced by its estimate Phi (the filtered or the raw phi_hat), so s = w + Phi + tau_s.
* tau_s: the printed "tau_s = ..." is read as tau_s' = ... (it contains phi_hat').  Integrated
  exactly as tau_s = q - Phi with q' = -eps s - varsigma sig^c(s) - kappa_s sgn(s).
* E4: per-joint switching bounds (``per_joint_bounds``) and the filtered phi_hat in tau_s
  (``filtered_tau_s``).  E5: ``delta_u_feedback`` keeps the printed -Delta_u (previous sample).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ftmanip.models import control as laws
from ftmanip.models.dynamics import ManipulatorModel, ManipulatorParams
from ftmanip.models.observers import DisturbanceObserver, ImplicitDisturbanceObserver, implicit_sgn_step, sgn
from ftmanip.models.parameters import POSITIVE, Parameters, nested, param
from ftmanip.models.control import controller_kind, controller_outputs
from ftmanip.models.kind import out

_copysign = math.copysign
_sqrt = math.sqrt

VELOCITY_OBSERVERS = ("super-twisting", "paper")
DISCRETIZATIONS = ("explicit", "implicit")


_UNIT_INTERVAL = dict(min=0.0, max=1.0, min_open=True, max_open=True)


@dataclass(frozen=True)
class ControllerParams(Parameters):
    """Parameters; defaults are the paper's Section V values where it gives them, with a working
    velocity observer (super-twisting, implicit Euler) instead of (14) (E2); the ``paper``
    scenario selects (14) and explicit Euler.

    Not given by the paper, chosen here: beta0 >= ||tau_d|| and beta1 >= ||tau_d'|| along the
    scenario (5 and 5), the start-up hold of (16) (``t_switch`` = the paper's Tc = 4.2 s,
    ``hold_kp``, ``hold_kd``), the super-twisting bounds ``sto_L`` and the low-pass time constant
    ``filter_time`` of the phi_hat estimate.
    """

    # internal model (the plant's, eq (4))
    model: ManipulatorParams = nested(ManipulatorParams, "internal model: ")
    # sliding surface and control law (11)-(12)
    varpi_x: float = param(0.5, **_UNIT_INTERVAL, description="exponent varpi_x", eq="(11)")
    epsilon: float = param(5.0, unit="1/s", **POSITIVE, description="gain epsilon of tau_s", eq="(12)")
    varsigma: float = param(2.0, **POSITIVE, description="gain varsigma of tau_s", eq="(12)")
    # disturbance observer (9)
    c: float = param(0.2, **_UNIT_INTERVAL, description="exponent c", eq="(9), (12)")
    gamma: float = param(15.0, **POSITIVE, description="gain gamma", eq="(9)")
    k: float = param(10.0, unit="1/s", **POSITIVE, description="gain K = diag(k)", eq="(9)")
    beta0: float = param(5.0, unit="N", **POSITIVE, description="bound beta0 >= ||tau_d||", eq="(2)")
    beta1: float = param(5.0, unit="N/s", **POSITIVE, description="bound beta1 >= ||d tau_d / dt||", eq="(2)")
    # velocity observer (14) / super-twisting
    velocity_observer: str = param("super-twisting", choices=VELOCITY_OBSERVERS,
                                   description="velocity observer: super-twisting (Davila, Fridman, Levant 2005) "
                                               "or (14) as printed (E2)")
    sigma0: float = param(1.5, **POSITIVE, description="sigma0", eq="(14)")
    sigma2: float = param(1.5, **POSITIVE, description="sigma2", eq="(14)")
    sigma3: float = param(1.5, **POSITIVE, description="sigma3", eq="(14)")
    xi: float = param(0.8, **_UNIT_INTERVAL, description="exponent xi", eq="(14)")
    kappa: float = param(25.0, **POSITIVE, description="velocity bound kappa >= ||v||", eq="(13)")
    sto_L: tuple = param((100.0, 1000.0, 2000.0), quantity="acceleration", **POSITIVE,
                         description="super-twisting bound L")
    # E4, E5 switches (paper: as printed)
    per_joint_bounds: bool = param(False, description="switching bounds per joint instead of beta0 lambda_max(M^-1) (E4)")
    filtered_tau_s: bool = param(False, description="use the filtered disturbance estimate in tau_s (E4)")
    delta_u_feedback: bool = param(True, description="subtract the previous sample's u - tau as printed (E5)", eq="(12)")
    filter_time: float = param(0.01, unit="s", **POSITIVE, description="time constant of the disturbance-estimate filter")
    discretization: str = param("implicit", choices=DISCRETIZATIONS,
                                description="discretisation of the sliding-mode terms: explicit or implicit Euler (E4)")
    hold_midpoint: bool = param(False, description="sample-and-hold compensation: (12) evaluated at the middle of "
                                                   "the hold interval, t_k + h/2, from a prediction")
    second_order_observers: bool = param(False, description="implicit observers second-order exact under a held "
                                                            "command: the trapezoidal rule for the known terms of (9), "
                                                            "the super-twisting velocity extrapolated with the known "
                                                            "command change", eq="(9)")
    # start-up switch (16)
    t_switch: float = laws.switch_time(4.2, "(12)", symbol="Tc")
    hold_kp: tuple = laws.hold_stiffness()
    hold_kd: tuple = laws.hold_damping()
    # saturation (7)/(17)
    u_upper: tuple = laws.upper_limit((80.0, 80.0, 80.0))
    u_lower: tuple = laws.lower_limit((60.0, 60.0, 60.0))
    # initial observer states (Section V: x_hat(0) = 0, v_hat(0) = [5, -6, -3]); z(0) = e_v(0) + w(0)
    x_hat0: tuple = param((0.0, 0.0, 0.0), quantity="position", description="initial position estimate",
                          eq="Section V")
    v_hat0: tuple = param((5.0, -6.0, -3.0), quantity="velocity", description="initial velocity estimate",
                          eq="Section V")
    omega0: tuple = param((0.0, 0.0, 0.0), quantity="velocity", description="initial w = z - e_v", eq="(9)")

    @property
    def manipulator(self) -> ManipulatorParams:
        return self.model


class FiniteTimeController(laws.ObserverEstimates):
    """Controller-with-observers.  Outputs after :meth:`output`: ``u``, ``tau``, ``x_hat``,
    ``v_hat``, ``taud_hat``, ``s``, ``omega`` (lists of 3).

    :meth:`output` does not change the state (it may be called again at the same sample with
    new inputs); :meth:`advance` commits the sample and moves to the next one.
    """

    def __init__(self, params: ControllerParams | None = None):
        self.params = p = params or ControllerParams()
        self.model = ManipulatorModel(p.manipulator)
        self._wx = p.varpi_x
        self._wv = p.varpi_x / (2.0 - p.varpi_x)  # varpi_v = varpi_x / (2 - varpi_x), (11)
        self._implicit = p.discretization == "implicit"
        self.reset()

    # --- state ----------------------------------------------------------------------------
    def reset(self):
        p = self.params
        self.vobs = laws.velocity_observer(p)
        if self._implicit:
            self.dobs = ImplicitDisturbanceObserver(p.k, p.gamma, p.c, trapezoidal=p.second_order_observers)
        else:
            self.dobs = DisturbanceObserver(p.k, p.gamma, p.c)
        self.q = [0.0, 0.0, 0.0]        # tau_s = q - Phi
        self.taud_f = [0.0, 0.0, 0.0]   # filtered tau_d_hat (the usable estimate)
        self.taud_r = [0.0, 0.0, 0.0]   # its rate (state of the type-2 filter)
        self.delta_u = [0.0, 0.0, 0.0]  # previous sample's u - tau (E5, as printed)
        self.x_hold = [0.0, 0.0, 0.0]   # position held by c_tau of (16)
        self.ad_prev = [0.0, 0.0, 0.0]  # a_d at the last sample and the step since (hold_midpoint)
        self.h_prev = [0.0]
        self.u_prev = [0.0, 0.0, 0.0]   # u_{k-1} and M_{k-1} (second_order_observers)
        self.m_prev = [0.0, 0.0, 0.0]
        self.started = False
        self._cache = None
        self.u = [0.0] * 3
        self.tau = [0.0] * 3
        self.taud_hat = [0.0] * 3
        self.s = [0.0] * 3
        self.omega = list(p.omega0)

    _OWN_STATE = ("q", "taud_f", "taud_r", "delta_u", "x_hold", "ad_prev", "h_prev", "u_prev", "m_prev")

    def get_state(self) -> dict:
        """Every evolving state, JSON-serialisable (floats round-trip exactly through repr)."""
        state = {k: list(getattr(self, k)) for k in self._OWN_STATE}
        state["started"] = self.started
        state["vobs"] = self.vobs.get_state()
        state["dobs"] = self.dobs.get_state()
        return state

    def set_state(self, state: dict):
        for k in self._OWN_STATE:
            setattr(self, k, [float(v) for v in state[k]])
        self.started = bool(state["started"])
        self.vobs.set_state(state["vobs"])
        self.dobs.set_state(state["dobs"])
        self._cache = None

    @property
    def sampled(self) -> bool:
        """True between :meth:`output` and :meth:`advance`: the sample t_k is computed."""
        return self._cache is not None

    # --- the sample ---------------------------------------------------------------------------
    def output(self, t, x, xd, vd, ad):
        """u_k = sat(tau_k) at t_k from x(t_k) and the reference at t_k; (9), (11), (12), (16), (7)."""
        P = self.params
        model = self.model
        if not self.started:
            # z(0) = e_v(0) + w(0) makes w(0) the parameter omega0; c_tau holds x(0)
            vh0 = self.vobs.v_hat
            self.dobs.start([vh0[j] - vd[j] for j in range(3)], P.omega0, vd)
            self.x_hold = list(x)  # committed by advance(): output() may be called again at t_0
        self.vobs.correct(x)                                      # implicit: uses x_k
        vh = self.vobs.v_hat

        s3, (m22, m23, m33), p, lam, (h2, h3) = model.at(x[2], vh[1], vh[2])
        p11, p22, p23, p33 = p
        f = [-p11 * model.weight, -(p22 * h2 + p23 * h3), -(p23 * h2 + p33 * h3)]  # f(x, v_hat), Remark 1
        ev = [vh[0] - vd[0], vh[1] - vd[1], vh[2] - vd[2]]
        ex = [x[0] - xd[0], x[1] - xd[1], x[2] - xd[2]]
        beta, kappa_s = self._bounds(s3, p, lam, vh[2])
        if self._implicit and P.second_order_observers:
            u0 = self.u_prev                                      # u_{k-1}, held until now
            w, phi_hat = self.dobs.estimate(ev, f, beta, vd,      # (9)
                                            (p11 * u0[0], p22 * u0[1] + p23 * u0[2], p23 * u0[1] + p33 * u0[2]))
        else:  # only the trapezoidal rule needs p(x_k) u_{k-1}
            w, phi_hat = self.dobs.estimate(ev, f, beta, vd)
        hp = self.h_prev[0]
        hold = laws.holding(t, P.t_switch)
        mid = P.hold_midpoint and hp > 0.0 and self.started and not hold
        if mid:
            # u_k is held over [t_k, t_k + h]: take (12) at t_k + h/2 so that the held value is the
            # interval's mean to O(h^2), not its start value (O(h)).  Prediction with a = a_d
            # (tracking), the reference's jerk from the last two samples, the disturbance
            # estimate (centred at t_k - h/2) led by h along its filter's rate.
            # with jd = (a_d - a_d,prev) / h and hm = h / 2 the prediction's terms in a_d cancel in
            # e_x and e_v: e_x + hm e_v, e_v - hm^2 jd / 2, a_d + hm jd
            hm = 0.5 * hp
            adp = self.ad_prev
            d0, d1, d2 = ad[0] - adp[0], ad[1] - adp[1], ad[2] - adp[2]
            qm = 0.25 * hm
            exl = [ex[0] + hm * ev[0], ex[1] + hm * ev[1], ex[2] + hm * ev[2]]
            evl = [ev[0] - qm * d0, ev[1] - qm * d1, ev[2] - qm * d2]
            adl = [ad[0] + 0.5 * d0, ad[1] + 0.5 * d1, ad[2] + 0.5 * d2]
            _, (n22, n23, n33), pl, _, (h2, h3) = model.at(x[2] + hm * (vh[2] + 0.5 * hm * ad[2]),
                                                           vh[1] + hm * ad[1], vh[2] + hm * ad[2])
            l11, l22, l23, l33 = pl
            fl = [-l11 * model.weight, -(l22 * h2 + l23 * h3), -(l23 * h2 + l33 * h3)]
            tf, rf = self.taud_f, self.taud_r
            td = [tf[0] + hp * rf[0], tf[1] + hp * rf[1], tf[2] + hp * rf[2]]
        else:
            l11, l22, l23, l33 = p
            exl, evl, adl, fl, n22, n23, n33 = ex, ev, ad, f, m22, m23, m33
            td = self.taud_f

        if P.filtered_tau_s:                                      # Phi = -p taud_hat_f (E4)
            Phi = [-l11 * td[0], -(l22 * td[1] + l23 * td[2]), -(l23 * td[1] + l33 * td[2])]
        else:
            Phi = phi_hat
        # s = w + Phi + tau_s = w + q, (22); q' = -eps s - varsigma sig^c(s) - kappa_s sgn(s)
        q = self.q
        if self._implicit and self.dobs.h > 0.0:
            h = self.dobs.h
            he, hv, c = h * P.epsilon, h * P.varsigma, P.c
            s = [implicit_sgn_step(w[0] + q[0], he, hv, c, h * kappa_s[0])[0],
                 implicit_sgn_step(w[1] + q[1], he, hv, c, h * kappa_s[1])[0],
                 implicit_sgn_step(w[2] + q[2], he, hv, c, h * kappa_s[2])[0]]
            q = [s[0] - w[0], s[1] - w[1], s[2] - w[2]]
        else:
            s = [w[0] + q[0], w[1] + q[1], w[2] + q[2]]
        tau_s = [q[0] - Phi[0], q[1] - Phi[1], q[2] - Phi[2]]

        if hold:                                                  # (16): tau' = c_tau
            tau = laws.hold_torque(self.x_hold, x, vh, P.hold_kp, P.hold_kd, model.weight)
        else:                                                     # (12)
            wx, wv, c2 = self._wx, self._wv, 2.0 - self._wx
            r = [0.0, 0.0, 0.0]
            for j in range(3):
                e = evl[j]
                psi = _copysign(abs(e) ** c2, e) / c2 + exl[j]
                r[j] = (-fl[j] - _copysign(abs(e) ** wx, e) - _copysign(abs(psi) ** wv, psi)
                        + adl[j] + tau_s[j])
            tau = [model.m11 * r[0], n22 * r[1] + n23 * r[2], n23 * r[1] + n33 * r[2]]
            if P.delta_u_feedback:
                du = self.delta_u
                tau = [tau[0] - du[0], tau[1] - du[1], tau[2] - du[2]]
        u = laws.saturate(tau, P.u_upper, P.u_lower)              # (7)
        pu = [p11 * u[0], p22 * u[1] + p23 * u[2], p23 * u[1] + p33 * u[2]]

        self.u, self.tau, self.s, self.omega = u, tau, s, w
        self.taud_hat = list(self.taud_f)
        # tau_d_hat = -p^-1 phi_hat (9), unfiltered, for the filter update; phi_hat is the mean over
        # the last step, so second order takes M at its middle, (M_{k-1} + M_k) / 2
        if P.second_order_observers and hp > 0.0:
            mp = self.m_prev
            a22, a23, a33 = 0.5 * (m22 + mp[0]), 0.5 * (m23 + mp[1]), 0.5 * (m33 + mp[2])
        else:
            a22, a23, a33 = m22, m23, m33
        td_raw = [-model.m11 * phi_hat[0], -(a22 * phi_hat[1] + a23 * phi_hat[2]),
                  -(a23 * phi_hat[1] + a33 * phi_hat[2])]
        self._m_now = (m22, m23, m33)
        self._cache = (x, vd, ad, ev, f, pu, w, phi_hat, td_raw, s, q, kappa_s)
        return u

    def advance(self, h, t=None):
        """Commit the sample t_k and move every state to t_k + h with u_k held."""
        x, vd, ad, ev, f, pu, w, phi_hat, td_raw, s, q, kappa_s = self._cache
        P = self.params
        self.dobs.update(h, w, phi_hat, ev, f, pu, ad, vd)
        self.vobs.predict(h, x, f, pu, self.model)
        if self._implicit:
            self.q = q
        else:
            eps, vs, c = P.epsilon, P.varsigma, P.c
            self.q = [q[j] + h * (-eps * s[j] - vs * _copysign(abs(s[j]) ** c, s[j]) - kappa_s[j] * sgn(s[j]))
                      for j in range(3)]
        # type-2 tracking filter of tau_d_hat: y' = r + 2 wf e, r' = wf^2 e, e = raw - y
        # (critically damped, no steady lag on ramps: a first-order filter's lag is not rejected)
        wf = 1.0 / P.filter_time
        k1 = 2.0 * wf * h
        k2 = wf * wf * h
        tf, rf = self.taud_f, self.taud_r
        for j in range(3):
            e = td_raw[j] - tf[j]
            tf[j] += h * rf[j] + k1 * e
            rf[j] += k2 * e
        u, tau = self.u, self.tau
        self.delta_u = [u[0] - tau[0], u[1] - tau[1], u[2] - tau[2]]
        self.ad_prev = list(ad)
        self.h_prev = [h]
        self.u_prev = list(u)
        self.m_prev = list(self._m_now)
        self.started = True
        self._cache = None

    def _bounds(self, s3, p, lam, v3):
        """(beta_j, kappa_s,j): the switching gains of (9) and (12).

        As printed, every joint gets beta = beta0 lambda_max(M^-1) and kappa_s = beta + beta2 with
        beta2 = beta0 ||p'|| + beta1 lambda_max(M^-1).  Per joint (E4), from |phi_j| = |(p tau_d)_j|
        <= ||p_j|| ||tau_d||: beta_j = beta0 ||p_j||, kappa_s,j = beta_j + beta0 ||p'_j|| +
        beta1 ||p_j|| (p_j: row j).  p' = -p M' p with M' = dM/dx3 v3.
        """
        P = self.params
        model = self.model
        p11, p22, p23, p33 = p
        # p' = -p M' p on the 2x2 block, M' = dM/dx3 v3
        d22 = -model.a * s3 * v3
        d23 = -0.5 * model.a * s3 * v3
        a0 = p22 * d22 + p23 * d23
        b0 = p23 * d22 + p33 * d23
        q22 = -(a0 * p22 + p22 * d23 * p23)
        q23 = -(a0 * p23 + p22 * d23 * p33)
        q33 = -(b0 * p23 + p23 * d23 * p33)
        b0_, b1_ = P.beta0, P.beta1
        if P.per_joint_bounds:
            n1 = p11
            n2 = _sqrt(p22 * p22 + p23 * p23)
            n3 = _sqrt(p23 * p23 + p33 * p33)
            d2 = _sqrt(q22 * q22 + q23 * q23)
            d3 = _sqrt(q23 * q23 + q33 * q33)
            beta = (b0_ * n1, b0_ * n2, b0_ * n3)
            kappa = (beta[0] + b1_ * n1, beta[1] + b0_ * d2 + b1_ * n2, beta[2] + b0_ * d3 + b1_ * n3)
            return beta, kappa
        dnorm = 0.5 * abs(q22 + q33) + _sqrt(0.25 * (q22 - q33) ** 2 + q23 * q23)
        b = b0_ * lam
        k = b + b0_ * dnorm + b1_ * lam
        return (b, b, b), (k, k, k)


FINITE_TIME_CONTROLLER = controller_kind(
    "FiniteTimeController",
    "Finite-time sliding-mode trajectory tracking controller with finite-time disturbance and "
    "velocity observers (Chen et al., IEEE Access 2018, eqs (7), (9), (11)-(16)); position feedback only",
    ControllerParams, FiniteTimeController,
    # only u is connected; the diagnostics are published when read (recording), not every step
    (*controller_outputs("command of joint {i} before saturation, (12) or c_tau of (16)", lazy=True),
     out("taud_hat", "force", "filtered disturbance estimate of joint {i}", lazy=True),
     out("s", "none", "sliding variable s = w + Phi + tau_s of (11)/(22), joint {i} "
         "(no unit: as printed it adds w, a velocity, to tau_s, an acceleration)", lazy=True),
     out("omega", "velocity", "disturbance-observer variable w = z - e_v of (9), joint {i}", lazy=True)),
)
