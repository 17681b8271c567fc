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


class DisturbanceObserver:
    """Finite-time disturbance observer, eq (9).

        phi_hat = -K w - f - gamma sig^c(w) - (beta_j + |f_j|) sgn(w),   w = z - e_v
        z'      = phi_hat + f + p u - v_d'

    (the printed z' written through phi_hat).  beta_j is the switching bound: beta0
    lambda_max(M^-1) for every joint as printed, or the per-joint bound of E4 (chosen by the
    controller).  phi_hat switches; its low-pass filtered value is the estimate of phi.
    """

    __slots__ = ("k", "gamma", "c", "z")

    def __init__(self, k, gamma, c, z0=(0.0, 0.0, 0.0)):
        self.k = k
        self.gamma = gamma
        self.c = c
        self.z = list(z0)

    def estimate(self, ev, f, beta):
        """Returns (w, phi_hat) at the sample."""
        k, gamma, c, z = self.k, self.gamma, self.c, self.z
        w = [z[0] - ev[0], z[1] - ev[1], z[2] - ev[2]]
        phi = [0.0, 0.0, 0.0]
        for j in range(3):
            wj = w[j]
            fj = f[j]
            phi[j] = -k * wj - fj - gamma * _copysign(abs(wj) ** c, wj) - (beta[j] + abs(fj)) * sgn(wj)
        return w, phi

    def update(self, h, phi_hat, f, pu, ad):
        z = self.z
        for j in range(3):
            z[j] += h * (phi_hat[j] + f[j] + pu[j] - ad[j])


class SuperTwistingObserver:
    """Super-twisting velocity observer of Davila, Fridman and Levant, "Second-order sliding-mode
    observer for mechanical systems", IEEE TAC 50(11), 2005 (the default; E2).

        x_hat' = v_hat + lambda1 |x - x_hat|^(1/2) sgn(x - x_hat)
        v_hat' = f(x, v_hat) + p u + lambda2 sgn(x - x_hat)

    with lambda1 = 1.5 sqrt(L), lambda2 = 1.1 L (Levant's choice), L_j an upper bound of the
    unknown part of joint j's acceleration (the disturbance phi_j and the f(x, v) - f(x, v_hat)
    mismatch).  Converges in finite time; in discrete time the errors are O(L h^2) and O(L h).
    """

    __slots__ = ("lam1", "lam2", "x_hat", "v_hat")

    def __init__(self, L, x_hat0, v_hat0):
        self.lam1 = [1.5 * _sqrt(Lj) for Lj in L]
        self.lam2 = [1.1 * Lj for Lj in L]
        self.x_hat = list(x_hat0)
        self.v_hat = list(v_hat0)

    def update(self, h, x, f, pu, model=None):
        xh, vh, l1, l2 = self.x_hat, self.v_hat, self.lam1, self.lam2
        for j in range(3):
            e = x[j] - xh[j]
            s = sgn(e)
            xh[j] += h * (vh[j] + l1[j] * _sqrt(abs(e)) * s)
            vh[j] += h * (f[j] + pu[j] + l2[j] * s)


class PaperVelocityObserver:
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

    def update(self, h, x, f, pu, model):
        hg = self.gain(x[2], model)
        xh, vh = self.x_hat, self.v_hat
        s03 = self.sigma0 + self.sigma3
        for j in range(3):
            e = xh[j] - x[j]
            xh[j] += h * (vh[j] - s03 * e - hg * sgn(e) - self.sigma2 * sig(e, self.xi))
            vh[j] += h * (-self.sigma1 * vh[j] - self.sigma3 * abs(e) + f[j] + pu[j])
