"""Each observer converges where its assumptions hold; (14) as printed does not (E2)."""

import math
import random

import pytest

from ftmanip.models.dynamics import ManipulatorModel
from ftmanip.models.observers import DisturbanceObserver, ImplicitDisturbanceObserver, ImplicitSuperTwistingObserver, PaperVelocityObserver, SuperTwistingObserver, implicit_sgn_step, sgn, sig
from ftmanip.models.plant import Plant, PlantParams

H = 1e-4
L = (100.0, 1000.0, 2000.0)


def hold_torque(plant, t):
    """A smooth torque that keeps the arm moving in a bounded way: gravity compensation, PD to a
    slowly moving set point (the observers only see x and u)."""
    x, v = plant.y[0:3], plant.y[3:6]
    target = (0.1 * math.sin(2 * t), 0.5 * math.sin(3 * t), 0.3 * math.cos(2 * t))
    kp, kd = (300.0, 20.0, 10.0), (60.0, 2.0, 1.0)
    u = [kp[j] * (target[j] - x[j]) - kd[j] * v[j] for j in range(3)]
    u[0] += plant.model.weight
    return u


def run_velocity_observer(obs, T=1.0, x_hat0=(0.0, 0.0, 0.0)):
    """Drive the plant (paper's disturbance on) and the observer; return max |v_hat - v| over
    the last 0.5 s (inf if it diverged)."""
    plant = Plant(PlantParams(x0=(0.0, 0.2, 0.4), v0=(0.0, 0.0, 0.0)))
    model = ManipulatorModel()
    worst = 0.0
    n = round(T / H)
    for k in range(n):
        t = k * H
        x = plant.y[0:3]
        obs.correct(x)
        if k * H >= T - 0.5:
            err = max(abs(obs.v_hat[j] - plant.y[3 + j]) for j in range(3))
            worst = max(worst, err if math.isfinite(err) else math.inf)
        u = hold_torque(plant, t)
        p11, p22, p23, p33 = model.inverse_mass(x[2])
        pu = [p11 * u[0], p22 * u[1] + p23 * u[2], p23 * u[1] + p33 * u[2]]
        try:
            f = model.f(x, obs.v_hat)
            obs.predict(H, x, f, pu, model)
        except OverflowError:
            return math.inf
        plant.step(t, H, u)
    return worst


def test_implicit_super_twisting_converges():
    obs = ImplicitSuperTwistingObserver(L, (0.0, 0.0, 0.0), (5.0, -6.0, -3.0))
    assert run_velocity_observer(obs) < 1e-3


def test_explicit_super_twisting_converges_to_its_chattering_band():
    # explicit Euler: errors O(L h); L h = 0.1 for joint 3
    obs = SuperTwistingObserver(L, (0.0, 0.0, 0.0), (5.0, -6.0, -3.0))
    assert run_velocity_observer(obs) < 0.5


def test_paper_observer_14_does_not_converge():
    """E2: (14) has no signed output injection into v_hat'; v_hat does not follow v."""
    obs = PaperVelocityObserver(1.5, 1.5, 1.5, 0.8, 25.0, 5.0, (0.0, 0.0, 0.0), (5.0, -6.0, -3.0))
    assert run_velocity_observer(obs) > 1.0


@pytest.mark.parametrize("implicit", [True, False])
def test_disturbance_observer_estimates_phi(implicit):
    """(9) fed with the true velocity: its equivalent output phi_hat, averaged over 10 ms, equals
    phi = -p tau_d (to 1e-3 of |phi| ~ 10^2 for the implicit, to the chattering for the explicit)."""
    plant = Plant()
    model = ManipulatorModel()
    obs = (ImplicitDisturbanceObserver if implicit else DisturbanceObserver)(10.0, 15.0, 0.2)
    vd = ad = (0.0, 0.0, 0.0)
    obs.z = list(plant.y[3:6])
    errs = []
    window = []
    for k in range(round(0.6 / H)):
        t = k * H
        x, v = plant.y[0:3], plant.y[3:6]
        p = model.inverse_mass(x[2])
        f = model.f(x, v)
        beta = [5.0 * model.lambda_max_inv_mass(x[2])] * 3
        w, phi_hat = obs.estimate(v, f, beta, vd)
        u = hold_torque(plant, t)
        p11, p22, p23, p33 = p
        pu = [p11 * u[0], p22 * u[1] + p23 * u[2], p23 * u[1] + p33 * u[2]]
        td = plant.tau_d(t)
        phi = [-p11 * td[0], -(p22 * td[1] + p23 * td[2]), -(p23 * td[1] + p33 * td[2])]
        window.append([phi_hat[j] - phi[j] for j in range(3)])
        if len(window) == 100:
            if t > 0.3:
                errs.append(max(abs(sum(e[j] for e in window) / 100) for j in range(3)))
            window = []
        obs.update(H, w, phi_hat, v, f, pu, ad, vd)
        plant.step(t, H, u)
    assert max(errs) < (1.0 if implicit else 30.0)


def test_implicit_sgn_step_solves_its_inclusion():
    rng = random.Random(1)
    for _ in range(2000):
        b = rng.uniform(-1, 1) * 10 ** rng.uniform(-8, 1)
        kl, kp, ks, c = rng.uniform(0, 1e-2), rng.uniform(0, 1e-2), rng.uniform(0, 1e-3), rng.uniform(0.05, 0.95)
        y, S = implicit_sgn_step(b, kl, kp, c, ks)
        assert -1.0 <= S <= 1.0
        if y != 0.0:
            assert S == sgn(y)
        residual = y + kl * y + kp * sig(y, c) + ks * S - b
        assert abs(residual) <= 1e-12 * max(1.0, abs(b))
