"""Finite-time observers: the disturbance observer (9) and the velocity observers (13)-(15).

All are discrete-time (explicit Euler at the controller's sample period h), hold their whole
state in plain attributes and take the quantities the controller has already computed at the
sample (p = M^-1 as (p11, p22, p23, p33), f(x, v_hat), p u) so nothing is evaluated twice.
"""

from __future__ import annotations

import math

_copysign = math.copysign
_sqrt = math.sqrt


def sgn(y):
    """sgn(y) with sgn(0) = 0."""
    return (y > 0.0) - (y < 0.0)


def sig(y, a):
    """sig^a(y) = |y|^a sgn(y) (Notation)."""
    return _copysign(abs(y) ** a, y)


class _State:
    """State of an observer as a JSON-able dict (lists of floats, floats)."""

    __slots__ = ()
    STATE: tuple = ()

    def get_state(self) -> dict:
        return {k: (list(v) if isinstance(v, list) else v) for k in self.STATE for v in (getattr(self, k),)}

    def set_state(self, state: dict):
        for k in self.STATE:
            v = state[k]
            setattr(self, k, list(v) if isinstance(v, list) else float(v))


class DisturbanceObserver(_State):
    """Finite-time disturbance observer, eq (9).

        phi_hat = -K w - f - gamma sig^c(w) - (beta_j + |f_j|) sgn(w),   w = z - e_v
        z'      = phi_hat + f + p u - v_d'

    (the printed z' written through phi_hat).  beta_j is the switching bound: beta0
    lambda_max(M^-1) for every joint as printed, or the per-joint bound of E4 (chosen by the
    controller).  phi_hat switches; its low-pass filtered value is the estimate of phi.
    """

    __slots__ = ("k", "gamma", "c", "z")
    STATE = ("z",)

    def __init__(self, k, gamma, c, z0=(0.0, 0.0, 0.0)):
        self.k = k
        self.gamma = gamma
        self.c = c
        self.z = list(z0)

    def start(self, ev0, w0, vd0=None):
        """Start from w(0) = w0 at the first sample: z(0) = e_v(0) + w(0)."""
        self.z = [ev0[j] + w0[j] for j in range(3)]

    def estimate(self, ev, f, beta, vd=None):
        """Returns (w, phi_hat) at the sample."""
        k, gamma, c, z = self.k, self.gamma, self.c, self.z
        w = [z[0] - ev[0], z[1] - ev[1], z[2] - ev[2]]
        phi = [0.0, 0.0, 0.0]
        for j in range(3):
            wj = w[j]
            fj = f[j]
            phi[j] = -k * wj - fj - gamma * _copysign(abs(wj) ** c, wj) - (beta[j] + abs(fj)) * sgn(wj)
        return w, phi

    def update(self, h, w, phi_hat, ev, f, pu, ad, vd=None):
        z = self.z
        for j in range(3):
            z[j] += h * (phi_hat[j] + f[j] + pu[j] - ad[j])


class SuperTwistingObserver(_State):
    """Super-twisting velocity observer of Davila, Fridman and Levant, "Second-order sliding-mode
    observer for mechanical systems", IEEE TAC 50(11), 2005 (the default; E2).

        x_hat' = v_hat + lambda1 |x - x_hat|^(1/2) sgn(x - x_hat)
        v_hat' = f(x, v_hat) + p u + lambda2 sgn(x - x_hat)

    with lambda1 = 1.5 sqrt(L), lambda2 = 1.1 L (Levant's choice), L_j an upper bound of the
    unknown part of joint j's acceleration (the disturbance phi_j and the f(x, v) - f(x, v_hat)
    mismatch).  Converges in finite time; in discrete time the errors are O(L h^2) and O(L h).
    """

    __slots__ = ("lam1", "lam2", "x_hat", "v_hat")
    STATE = ("x_hat", "v_hat")

    def __init__(self, L, x_hat0, v_hat0):
        self.lam1 = [1.5 * _sqrt(Lj) for Lj in L]
        self.lam2 = [1.1 * Lj for Lj in L]
        self.x_hat = list(x_hat0)
        self.v_hat = list(v_hat0)

    def correct(self, x):
        """Explicit scheme: nothing happens at the sample."""

    def predict(self, h, x, f, pu, model):
        xh, vh, l1, l2 = self.x_hat, self.v_hat, self.lam1, self.lam2
        for j in range(3):
            e = x[j] - xh[j]
            s = sgn(e)
            xh[j] += h * (vh[j] + l1[j] * _sqrt(abs(e)) * s)
            vh[j] += h * (f[j] + pu[j] + l2[j] * s)


class PaperVelocityObserver(_State):
    """The velocity observer (14) exactly as printed (E2: no signed output injection into v_hat',
    so v_hat does not converge to v).  sig(y) with no exponent read as y.

        x_hat' = v_hat - (sigma0 + sigma3) e - hg sgn(e) - sigma2 sig^xi(e),   e = x_hat - x
        v_hat' = -sigma1 v_hat - sigma3 |e| + f(x, v_hat) + p u,   sigma1 = 1 + sigma0
        hg = (||v_hat|| + kappa) L1 + L2 + sigma1 kappa + sigma2 (||v_hat|| + kappa)^xi
             + lambda_max(M^-1) beta0
        L1 = lambda_max(M^-1)(||B|| + ||C||)(||v_hat|| + kappa),
        L2 = 2 lambda_max(M^-1)(||B|| + ||C||) ||v_hat||^2
    """

    __slots__ = ("sigma0", "sigma1", "sigma2", "sigma3", "xi", "kappa", "beta0", "x_hat", "v_hat")
    STATE = ("x_hat", "v_hat")

    def __init__(self, sigma0, sigma2, sigma3, xi, kappa, beta0, x_hat0, v_hat0):
        self.sigma0 = sigma0
        self.sigma1 = 1.0 + sigma0
        self.sigma2 = sigma2
        self.sigma3 = sigma3
        self.xi = xi
        self.kappa = kappa
        self.beta0 = beta0
        self.x_hat = list(x_hat0)
        self.v_hat = list(v_hat0)

    def gain(self, x3, model):
        """hg of (14)."""
        lam = model.lambda_max_inv_mass(x3)
        s3 = abs(math.sin(x3))
        nBC = model.a * s3 + max(0.5 * model.a, abs(model.c32)) * s3  # ||B|| + ||C|| (spectral)
        vh = self.v_hat
        nv = _sqrt(vh[0] ** 2 + vh[1] ** 2 + vh[2] ** 2)
        kap = self.kappa
        L1 = lam * nBC * (nv + kap)
        L2 = 2.0 * lam * nBC * nv * nv
        return (nv + kap) * L1 + L2 + self.sigma1 * kap + self.sigma2 * (nv + kap) ** self.xi + lam * self.beta0

    def correct(self, x):
        """Explicit scheme: nothing happens at the sample."""

    def predict(self, h, x, f, pu, model):
        hg = self.gain(x[2], model)
        xh, vh = self.x_hat, self.v_hat
        s03 = self.sigma0 + self.sigma3
        for j in range(3):
            e = xh[j] - x[j]
            xh[j] += h * (vh[j] - s03 * e - hg * sgn(e) - self.sigma2 * sig(e, self.xi))
            vh[j] += h * (-self.sigma1 * vh[j] - self.sigma3 * abs(e) + f[j] + pu[j])


# --- implicit (backward) Euler discretisation ---------------------------------------------------
# Acary and Brogliato, "Implicit Euler numerical scheme and chattering-free implementation of
# sliding mode systems", Systems & Control Letters 59, 2010; Brogliato, Polyakov and Efimov, "The
# implicit discretization of the super-twisting sliding-mode control algorithm", IEEE TAC 65(8),
# 2020.  The set-valued sgn is solved for at each sample: once on the sliding set the state stays
# exactly there and sgn takes its equivalent value, so nothing chatters and the switching terms
# deliver the equivalent output injection directly.


def implicit_sgn_step(b, k_lin, k_pow, c, k_sgn):
    """Solve y + k_lin y + k_pow sig^c(y) + k_sgn S = b, S in Sgn(y), for (y, S).

    k_lin, k_pow, k_sgn >= 0 (already multiplied by h), 0 < c < 1.  If |b| <= k_sgn the
    solution is y = 0, S = b / k_sgn; otherwise y = sgn(b) r with r > 0 the root of the monotone
    r (1 + k_lin) + k_pow r^c = |b| - k_sgn (safeguarded Newton).
    """
    ab = abs(b)
    if ab <= k_sgn:
        return 0.0, (b / k_sgn if k_sgn > 0.0 else 0.0)
    R = ab - k_sgn
    a1 = 1.0 + k_lin
    if k_pow == 0.0:
        return _copysign(R / a1, b), sgn(b)
    # in rho = r^c: g(rho) = a1 rho^(1/c) + k_pow rho - R is increasing and convex, so Newton
    # from an upper bound of the root decreases monotonically onto it
    e = 1.0 / c
    rho = min(R / k_pow, (R / a1) ** c)
    for _ in range(100):
        g = a1 * rho ** e + k_pow * rho - R
        step = g / (a1 * e * rho ** (e - 1.0) + k_pow)
        if step <= 1e-16 * rho:
            break
        rho -= step
    return _copysign(rho ** e, b), sgn(b)


class ImplicitSuperTwistingObserver(_State):
    """The super-twisting observer above, implicit Euler (chattering-free).

    From t_{k-1} to t_k, with F = f(x, v_hat) + p u taken at t_{k-1} (explicit part):

        x_hat_k = x_hat_{k-1} + h (m_k + lambda1 |e_k|^(1/2) S_k)
        m_k = m_{k-1} + h (F + lambda2 S_k),   e_k = x_k - x_hat_k,  S_k in Sgn(e_k)

    solved in closed form.  On the sliding set m_k is the backward difference of x, i.e. the
    velocity at the middle of the last step; the estimate published at t_k extrapolates the last
    two of them to t_k: v_hat_k = m_k + h_{k-1} (m_k - m_{k-1}) / (h_{k-1} + h_{k-2}), exact for
    a constant acceleration and so second-order accurate, also for varying steps.  (A trapezoidal
    x_hat' instead has a pole at z = -1 and rings.)  ``correct(x_k)`` at the sample (direct feedthrough from the measured
    x_k), ``predict(h, F)`` after it.

    With ``known_input`` only the unknown part of the acceleration, a - F, is taken as constant:
    the known part F (the model with the held command) may jump at every sample.  Then
    (m_k - m_{k-1}) = (h_{k-2} a_{k-2} + h_{k-1} a_{k-1}) / 2 gives the unknown part, and
    v_hat_k = m_k + (h/2)(F_{k-1} + unknown part): exact for a constant disturbance under any
    command, where the plain extrapolation is off by (h/4) times the command's jump in
    acceleration for one sample (at 1 ms, a 5 N kick of the disturbance estimate at the switch (16)).
    """

    __slots__ = ("lam1", "lam2", "x_hat", "v_hat", "m", "m_prev", "F", "F_prev", "x_pred", "v_pred", "h", "h_prev",
                 "known_input")
    STATE = ("x_hat", "v_hat", "m", "m_prev", "F", "F_prev", "x_pred", "v_pred", "h", "h_prev")

    def __init__(self, L, x_hat0, v_hat0, known_input=False):
        self.lam1 = [1.5 * _sqrt(Lj) for Lj in L]
        self.lam2 = [1.1 * Lj for Lj in L]
        self.x_hat = list(x_hat0)
        self.v_hat = list(v_hat0)
        self.m = list(v_hat0)
        self.m_prev = list(v_hat0)
        self.F = [0.0, 0.0, 0.0]
        self.F_prev = [0.0, 0.0, 0.0]
        self.known_input = known_input
        self.x_pred = list(x_hat0)
        self.v_pred = list(v_hat0)
        self.h = 0.0  # step since the last correction (0: nothing to correct yet)
        self.h_prev = 0.0  # the step before it (0: none yet)

    def correct(self, x):
        h = self.h
        if h == 0.0:
            return
        xh, vh, xp, vp = self.x_hat, self.v_hat, self.x_pred, self.v_pred
        m, F, mp, hp = self.m, self.F, self.m_prev, self.h_prev
        lam1, lam2 = self.lam1, self.lam2
        for j in (0, 1, 2):
            a = x[j] - xp[j]
            l2 = lam2[j]
            k2 = h * h * l2
            if abs(a) <= k2:      # on the sliding set: e = 0, S = equivalent value
                S = a / k2
                e = 0.0
            else:
                k1 = h * lam1[j]
                S = sgn(a)
                r = 0.5 * (-k1 + _sqrt(k1 * k1 + 4.0 * (abs(a) - k2)))
                e = S * r * r
            xh[j] = x[j] - e
            mj = m[j] = vp[j] + h * l2 * S
            if hp > 0.0 and self.known_input:
                unknown = ((mj - mp[j]) - 0.5 * (hp * self.F_prev[j] + h * F[j])) / (0.5 * (h + hp))
                vh[j] = mj + 0.5 * h * (F[j] + unknown)
            elif hp > 0.0:
                vh[j] = mj + h * (mj - mp[j]) / (h + hp)
            else:  # first step: no earlier midpoint, use the step's own acceleration
                vh[j] = mj + 0.5 * h * (F[j] + l2 * S)

    def predict(self, h, x, f, pu, model=None):
        xh = self.x_hat
        m, hh = self.m, h * h
        self.m_prev = list(m)
        self.h_prev = self.h
        self.F_prev = self.F
        F0, F1, F2 = self.F = [f[0] + pu[0], f[1] + pu[1], f[2] + pu[2]]
        self.x_pred = [xh[0] + h * m[0] + hh * F0, xh[1] + h * m[1] + hh * F1, xh[2] + h * m[2] + hh * F2]
        self.v_pred = [m[0] + h * F0, m[1] + h * F1, m[2] + h * F2]
        self.h = h


class ImplicitDisturbanceObserver(_State):
    """The disturbance observer (9), implicit Euler (chattering-free).

    With z' = -K w - gamma sig^c(w) - (beta + |f|) sgn(w) + p u - v_d' (the z' of (9)),
    integrated as zeta = z + v_d (so v_d' is integrated exactly), the linear, power and
    switching terms are taken at t_k and p u at t_{k-1}:
    w_k = zeta_pred - v_hat_k - h (K w_k + gamma sig^c(w_k) + (beta + |f|) S_k), solved by
    :func:`implicit_sgn_step`; then phi_hat_k = -K w_k - f - gamma sig^c(w_k) - (beta+|f|) S_k.
    ``z`` holds zeta_pred between samples.

    On the sliding set phi_hat_k is the equivalent injection, the mean of phi over the last step,
    less the error of the quadrature of the known terms f and p u.  With ``trapezoidal`` both are
    integrated by the trapezoidal rule (f as (f_{k-1} + f_k)/2, p u_{k-1} as (p_{k-1} + p_k)
    u_{k-1}/2): phi_hat_k is then phi(t_k - h/2) to O(h^2) instead of O(h) (at h = 1 ms the
    estimate's error falls threefold on joint 3, ``ftmanip study rate``).
    """

    __slots__ = ("k", "gamma", "c", "z", "h", "trapezoidal", "f_prev", "pu_prev")
    STATE = ("z", "h", "f_prev", "pu_prev")

    def __init__(self, k, gamma, c, z0=(0.0, 0.0, 0.0), trapezoidal=False):
        self.k = k
        self.gamma = gamma
        self.c = c
        self.z = list(z0)  # z predicted for the next sample (before its implicit part)
        self.h = 0.0
        self.trapezoidal = trapezoidal
        self.f_prev = [0.0, 0.0, 0.0]   # f and p u at the last sample (trapezoidal rule)
        self.pu_prev = [0.0, 0.0, 0.0]

    def start(self, ev0, w0, vd0):
        """Start from w(0) = w0 at the first sample: zeta(0) = z(0) + v_d(0) = e_v(0) + w(0) + v_d(0)."""
        self.z = [(ev0[j] + w0[j]) + vd0[j] for j in range(3)]

    def estimate(self, ev, f, beta, vd, pu_held=None):
        """(w_k, phi_hat_k); does not change the state (may be called again at the sample).
        ``pu_held``: p(x_k) u_{k-1}, the held command through the new inertia (trapezoidal rule)."""
        h, k, gamma, c, z = self.h, self.k, self.gamma, self.c, self.z
        hk, hg = h * k, h * gamma
        w = [0.0, 0.0, 0.0]
        phi = [0.0, 0.0, 0.0]
        trap = self.trapezoidal and h > 0.0 and pu_held is not None
        fp, pp = self.f_prev, self.pu_prev
        for j in (0, 1, 2):
            fj = f[j]
            G = beta[j] + abs(fj)
            b = z[j] - vd[j] - ev[j]
            if trap:
                b += 0.5 * h * (pu_held[j] - pp[j])
                fj = 0.5 * (fj + fp[j])
            if h == 0.0:
                wj = b
                S = sgn(wj)
            else:
                wj, S = implicit_sgn_step(b, hk, hg, c, h * G)
            w[j] = wj
            phi[j] = -k * wj - fj - gamma * _copysign(abs(wj) ** c, wj) - G * S
        return w, phi

    def update(self, h, w, phi_hat, ev, f, pu, ad, vd):
        self.z = [w[0] + ev[0] + vd[0] + h * pu[0], w[1] + ev[1] + vd[1] + h * pu[1],
                  w[2] + ev[2] + vd[2] + h * pu[2]]
        self.h = h
        self.f_prev = list(f)
        self.pu_prev = list(pu)


class LinearExtendedStateObserver(_State):
    """Linear extended state observer (ESO) of active disturbance rejection control, per joint,
    in Gao's bandwidth parametrisation, discretised as a current estimator.

    Per joint the model x'' = F + d, F = f(x, v_hat) + M^-1 u known (the controller's model with
    the held command, Remark 1), d the total disturbance (M^-1 tau_d and all that the model leaves
    out), extended by d' = 0: the state (x, v, d) of a triple integrator.  Continuous ESO
    (Z. Gao, "Scaling and bandwidth-parameterization based controller tuning", ACC 2003)::

        z1' = z2 + l1 (x - z1),  z2' = z3 + F + l2 (x - z1),  z3' = l3 (x - z1)
        l = (3 omega_o, 3 omega_o^2, omega_o^3): the three observer poles at -omega_o.

    Discretised as in R. Miklosovic, A. Radke, Z. Gao, "Discrete implementation and
    generalization of the extended state observer" (ACC 2006), current form: the exact
    zero-order-hold prediction of the triple integrator over the step h with F held,

        z1 <- z1 + h z2 + h^2/2 (z3 + F),   z2 <- z2 + h (z3 + F),   z3 <- z3,

    then, at the sample, the correction with the measured x_k, z <- z + L (x_k - z1), with the
    gains L = (1 - beta^3, 3 (1 - beta)^2 (1 + beta) / (2 h), (1 - beta)^3 / h^2) that place all
    three eigenvalues of the error dynamics at beta = exp(-omega_o h), the image of -omega_o: the
    observer is stable for every omega_o h > 0, where a forward-Euler ESO is not.  The gains follow
    the step of the last prediction (variable communication steps are allowed).

    ``correct(x)`` at the sample (direct feedthrough), ``predict(h, x, f, pu)`` after it, as the
    velocity observers.  Before the first prediction there is nothing to correct: the estimate at
    t_0 is the initial one.  ``d_hat`` is z3 (an acceleration).
    """

    __slots__ = ("omega_o", "x_hat", "v_hat", "d_hat", "pred", "h")
    STATE = ("x_hat", "v_hat", "d_hat", "pred", "h")

    def __init__(self, omega_o, x_hat0, v_hat0, d_hat0=(0.0, 0.0, 0.0)):
        self.omega_o = list(omega_o)
        self.x_hat = list(x_hat0)
        self.v_hat = list(v_hat0)
        self.d_hat = list(d_hat0)
        self.pred = [*x_hat0, *v_hat0, *d_hat0]  # the prediction to t_k, before the correction with x_k
        self.h = 0.0  # step of the last prediction (0: nothing to correct yet)

    def gains(self, h):
        """(l1, l2, l3) per joint for the step h: the current estimator's poles at exp(-omega_o h)."""
        out = []
        for w in self.omega_o:
            b = math.exp(-w * h)
            out.append((1.0 - b * b * b, 1.5 * (1.0 - b) ** 2 * (1.0 + b) / h, (1.0 - b) ** 3 / (h * h)))
        return out

    def correct(self, x):
        """z_k = prediction + L (x_k - predicted z1); from the prediction, so it may be repeated."""
        h = self.h
        if h == 0.0:
            return
        p = self.pred
        for j, (l1, l2, l3) in enumerate(self.gains(h)):
            e = x[j] - p[j]
            self.x_hat[j] = p[j] + l1 * e
            self.v_hat[j] = p[3 + j] + l2 * e
            self.d_hat[j] = p[6 + j] + l3 * e

    def predict(self, h, x, f, pu, model=None):
        xh, vh, dh = self.x_hat, self.v_hat, self.d_hat
        hh = 0.5 * h * h
        a = [dh[j] + f[j] + pu[j] for j in (0, 1, 2)]
        self.pred = [xh[0] + h * vh[0] + hh * a[0], xh[1] + h * vh[1] + hh * a[1], xh[2] + h * vh[2] + hh * a[2],
                     vh[0] + h * a[0], vh[1] + h * a[1], vh[2] + h * a[2], dh[0], dh[1], dh[2]]
        self.h = h
