"""The disturbance-rejecting baselines: computed-torque PID with conditional integration
(ftmanip.models.computed_torque) and ADRC with its extended state observer (ftmanip.models.adrc): what the integral and
the observer reject that the PD does not, the observer's poles, the anti-windup rule, (16), the
sample protocol, state restore, parameter validation."""

import json
import math

import numpy as np
import pytest

from ftmanip.models.adrc import ADRCController, ADRCParams
from ftmanip.models.computed_torque import ComputedTorqueController, ComputedTorqueParams
from ftmanip.models.computed_torque_pid import ComputedTorquePIDController, ComputedTorquePIDParams
from ftmanip.models.observers import LinearExtendedStateObserver
from ftmanip.models.plant import DisturbanceParams, Plant, PlantParams
from ftmanip.systems.scenarios import CORRECTED
from ftmanip.models.trajectory import Trajectory

H = 1e-3  # the corrected scenario's sample period
UNLIMITED = dict(u_upper=(1e9,) * 3, u_lower=(1e9,) * 3)
W = 20.0


def closed_loop(ctrl, plant, traj, k0, k1, h=H):
    """u_k = output(t_k, x(t_k), reference(t_k)); plant over [t_k, t_k + h]; advance(h)."""
    for k in range(k0, k1):
        t = k * h
        x = plant.y[0:3]
        ref = traj.evaluate(t)
        ctrl.output(t, x, *ref)
        yield t, x, ref
        plant.step(t, h, ctrl.u)
        ctrl.advance(h)


def started_on_the_trajectory(disturbance):
    """Plant at x_d(0), v_d(0) under ``disturbance``; the controllers' estimates start there too,
    no hold, no saturation: only the law and the disturbance act."""
    traj = Trajectory()
    xd0, vd0, _ = traj.evaluate(0.0)
    plant = lambda: Plant(PlantParams(disturbance=disturbance, x0=xd0, v0=vd0))  # noqa: E731
    common = dict(t_switch=0.0, x_hat0=xd0, v_hat0=vd0, **UNLIMITED)
    return traj, plant, common


def late_error(ctrl, plant, traj, t_end, t_from, signed=False):
    """max |x - x_d| per joint on [t_from, t_end] (``signed``: the mean of x - x_d instead)."""
    worst, total, n = [0.0] * 3, [0.0] * 3, 0
    for t, x, (xd, _, _) in closed_loop(ctrl, plant, traj, 0, round(t_end / H) + 1):
        if t >= t_from:
            worst = [max(w, abs(x[j] - xd[j])) for j, w in enumerate(worst)]
            total = [a + x[j] - xd[j] for j, a in enumerate(total)]
            n += 1
    return [a / n for a in total] if signed else worst


def test_pid_integral_removes_the_constant_disturbance_the_pd_leaves():
    """A constant tau_d = 1 on every joint: the PD keeps a mean error -M^-1 tau_d / kp (joint 1:
    M = 3 kg), the PID (poles at -omega) none; what is left of both is the zero-order hold's
    ripple, which averages out over the 8 rad/s reference's periods."""
    traj, plant, common = started_on_the_trajectory(DisturbanceParams(1.0, 0.0, 1.0, 0.0))
    pd = ComputedTorqueController(ComputedTorqueParams(kp=(W * W,) * 3, kd=(2 * W,) * 3, **common))
    pid = ComputedTorquePIDController(ComputedTorquePIDParams(kp=(3 * W * W,) * 3, kd=(3 * W,) * 3,
                                                             ki=(W ** 3,) * 3, **common))
    t0 = 2.0 + math.pi / 4  # [t0, t0 + 2 pi / 8 * 3]: three periods of x_d
    e_pd = late_error(pd, plant(), traj, t0 + 3 * math.pi / 4, t0, signed=True)
    e_pid = late_error(pid, plant(), traj, t0 + 3 * math.pi / 4, t0, signed=True)
    assert e_pd[0] == pytest.approx(-1.0 / 3.0 / (W * W), rel=0.1)  # e'' + kd e' + kp e = -M^-1 tau_d
    for j in range(3):
        assert abs(e_pid[j]) < 0.05 * abs(e_pd[j]), (j, e_pid, e_pd)


def test_pid_conditional_integration_freezes_the_integral_at_the_limit():
    """Corrected scenario: joint 1 reaches its limit after the switch (16).  At every sample where
    (7) is active and the error pushes further, xi does not change; elsewhere (after t_switch) it
    integrates h e; and the loop still acquires the trajectory."""
    p = ComputedTorquePIDParams(**{k: getattr(CORRECTED.controller, k) for k in
                                   ("t_switch", "hold_kp", "hold_kd", "u_upper", "u_lower", "sto_L", "v_hat0")})
    ctrl, plant, traj = ComputedTorquePIDController(p), Plant(CORRECTED.plant), Trajectory(CORRECTED.trajectory)
    frozen = integrated = 0
    for k in range(round(3.0 / H)):
        t = k * H
        x, (xd, vd, ad) = plant.y[0:3], traj.evaluate(t)
        u = ctrl.output(t, x, xd, vd, ad)
        before = list(ctrl.xi)
        plant.step(t, H, u)
        ctrl.advance(H)
        for j in range(3):
            e = xd[j] - x[j]
            if t < p.t_switch - 1e-9:
                assert ctrl.xi[j] == 0.0
            elif u[j] != ctrl.tau[j] and e * (ctrl.tau[j] - u[j]) > 0.0:
                assert ctrl.xi[j] == before[j]
                frozen += 1
            else:
                assert ctrl.xi[j] == before[j] + H * e
                integrated += 1
    assert frozen > 10 and integrated > 1000
    assert max(abs(plant.y[j] - traj.evaluate(3.0)[0][j]) for j in range(3)) < 0.05


@pytest.mark.parametrize("omega_h", [0.05, 0.3, 1.0, 3.0])
def test_eso_current_estimator_poles_are_at_exp_minus_omega_o_h(omega_h):
    """Eigenvalues of the current estimator's error dynamics (I - L C) Phi, Phi the exact step of
    the triple integrator: all three at exp(-omega_o h), also where a forward-Euler ESO (poles
    1 - omega_o h) is unstable (omega_o h = 3)."""
    h = 1e-3
    obs = LinearExtendedStateObserver([omega_h / h] * 3, [0.0] * 3, [0.0] * 3)
    L = np.array(obs.gains(h)[0])
    Phi = np.array([[1.0, h, h * h / 2], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
    A = (np.eye(3) - np.outer(L, [1.0, 0.0, 0.0])) @ Phi
    assert np.allclose(np.poly(A), np.poly([math.exp(-omega_h)] * 3), rtol=0, atol=1e-9)


def test_adrc_cancels_the_section_v_disturbance():
    """Section V's disturbance (1 + sin t + 0.2 x): the extended state observer's taud_hat follows
    tau_d and the error stays a fraction of the PD's with the same omega_n = omega_c."""
    traj, plant, common = started_on_the_trajectory(DisturbanceParams())
    pd = ComputedTorqueController(ComputedTorqueParams(kp=(W * W,) * 3, kd=(2 * W,) * 3, **common))
    adrc = ADRCController(ADRCParams(omega_c=(W,) * 3, omega_o=(5 * W,) * 3, **common))
    e_pd = late_error(pd, plant(), traj, 3.0, 2.0)
    p, worst_est = plant(), 0.0
    e_adrc = [0.0] * 3
    for t, x, (xd, _, _) in closed_loop(adrc, p, traj, 0, round(3.0 / H) + 1):
        if t >= 2.0:
            e_adrc = [max(w, abs(x[j] - xd[j])) for j, w in enumerate(e_adrc)]
            # the estimate includes the velocity terms of (1): compare joint 1, where there are none
            worst_est = max(worst_est, abs(adrc.taud_hat[0] - p.tau_d(t)[0]))
    assert worst_est < 0.1  # of tau_d1 = 1 + sin t + 0.2 x1, 1 to 2.2 N on the window: lag of 1/omega_o
    # what is left: joint 1 the zero-order hold's floor, joints 2, 3 the observer's lag behind the
    # velocity terms of (1) that vary at the reference's 8 and 16 rad/s
    for j in range(3):
        assert e_adrc[j] < 0.25 * e_pd[j], (j, e_adrc, e_pd)


def test_pid_start_up_is_the_pds_bit_for_bit():
    """Before t_switch the PID applies the PD's c_tau of (16) with the same observer."""
    plant, traj = Plant(CORRECTED.plant), Trajectory()
    pd, pid = ComputedTorqueController(), ComputedTorquePIDController()
    for t, x, ref in closed_loop(pd, plant, traj, 0, round(0.24 / H)):
        assert pid.output(t, x, *ref) == pd.u and pid.v_hat == pd.v_hat
        pid.advance(H)


LAWS = {"pid": (ComputedTorquePIDController, ComputedTorquePIDParams),
        "adrc": (ADRCController, ADRCParams)}


@pytest.mark.parametrize("law", sorted(LAWS))
def test_output_is_idempotent_and_state_restore_is_bit_exact(law):
    """output() twice at a sample changes nothing; save through JSON, continue across the switch,
    restore (the same object and a fresh one): identical outputs bit for bit."""
    cls, _ = LAWS[law]
    traj = Trajectory()

    def run(ctrl, plant, k0, k1):
        out = []
        for t, x, ref in closed_loop(ctrl, plant, traj, k0, k1):
            s = json.dumps(ctrl.get_state())
            u, tau = list(ctrl.u), list(ctrl.tau)
            ctrl.output(t, [x[0], x[1] + 0.01, x[2]], *ref)
            assert ctrl.tau != tau or t < 0.25  # direct feedthrough (u may sit at a limit)
            assert ctrl.output(t, x, *ref) == u and ctrl.tau == tau and json.dumps(ctrl.get_state()) == s
            out.append(u + list(ctrl.tau) + list(ctrl.x_hat) + list(ctrl.v_hat))
        return out

    c, plant = cls(), Plant()
    run(c, plant, 0, 200)
    saved, y = json.loads(json.dumps(c.get_state())), list(plant.y)
    first = run(c, plant, 200, 400)  # crosses t_switch = 0.25 s
    c.set_state(saved)
    plant.y = list(y)
    assert run(c, plant, 200, 400) == first
    c2, plant2 = cls(), Plant()
    c2.set_state(saved)
    plant2.y = list(y)
    assert run(c2, plant2, 200, 400) == first


@pytest.mark.parametrize("law, changes, words", [
    ("pid", dict(ki=(1.0, -2.0, 1.0)), ["ki[2]", "-2", ">= 0"]),
    ("pid", dict(kd=(60.0, math.nan, 60.0)), ["kd[2]", "nan", "finite"]),
    ("adrc", dict(omega_c=(0.0, 20.0, 20.0)), ["omega_c[1]", "0", "> 0"]),
    ("adrc", dict(omega_o=(100.0, 100.0, math.inf)), ["omega_o[3]", "inf", "finite"]),
    ("adrc", dict(t_switch=-1.0), ["t_switch", "-1", ">= 0"]),
])
def test_bad_parameters_raise_one_line_value_error_naming_them(law, changes, words):
    with pytest.raises(ValueError) as exc:
        LAWS[law][1](**changes)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, (w, msg)
