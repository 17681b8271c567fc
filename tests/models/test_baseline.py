"""The computed-torque baseline: critically damped tracking with an exact model, the disturbance
it does not reject, (7), (16), the sample protocol, state restore, parameter validation."""

import json
import math

import pytest

from ftmanip.models.computed_torque import OMEGA_N, ComputedTorqueController, ComputedTorqueParams
from ftmanip.models.finite_time import FiniteTimeController
from ftmanip.models.control import saturate
from ftmanip.models.plant import DisturbanceParams, Plant, PlantParams
from ftmanip.systems.scenarios import CORRECTED, JOINT1_U_LOWER, JOINT1_U_UPPER
from ftmanip.models.trajectory import Trajectory

H = 1e-4
WN = 20.0  # the textbook's omega_n on every joint: kp = WN^2, kd = 2 WN
TEXTBOOK = dict(kp=(WN * WN,) * 3, kd=(2.0 * WN,) * 3)
NO_DISTURBANCE = DisturbanceParams(0.0, 0.0, 0.0, 0.0)
UNLIMITED = dict(u_upper=(1e9,) * 3, u_lower=(1e9,) * 3)


def closed_loop(ctrl, plant, traj, k0, k1, h=H):
    """The reference loop: u_k = output(t_k, x(t_k), reference(t_k)); plant over [t_k, t_k + h]
    with u_k held; advance(h).  Yields (t_k, x(t_k), reference at t_k) after output()."""
    for k in range(k0, k1):
        t = k * h
        x = plant.y[0:3]
        ref = traj.evaluate(t)
        ctrl.output(t, x, *ref)
        yield t, x, ref
        plant.step(t, h, ctrl.u)
        ctrl.advance(h)


class TrueVelocity:
    """Stands in for the velocity observer: v_hat is the plant's velocity at the sample."""

    def __init__(self, plant):
        self.plant = plant

    def correct(self, x):
        pass

    def predict(self, h, x, f, pu, model=None):
        pass

    @property
    def x_hat(self):
        return self.plant.y[0:3]

    @property
    def v_hat(self):
        return self.plant.y[3:6]


def test_defaults_are_the_corrected_scenario_set_up_and_tuned_gains():
    """Same internal model, observer, saturation (7) and hold (16) as the corrected scenario's
    FiniteTimeController; kp = omega_n^2, kd = 2 zeta omega_n with zeta = 1 and the tuned omega_n."""
    p, c = ComputedTorqueParams(), CORRECTED.controller
    assert c.velocity_observer == "super-twisting"
    for name in ("model", "sto_L", "discretization", "x_hat0", "v_hat0",
                 "t_switch", "hold_kp", "hold_kd", "u_upper", "u_lower"):
        assert getattr(p, name) == getattr(c, name), name
    assert p.u_upper[0] == JOINT1_U_UPPER and p.u_lower[0] == JOINT1_U_LOWER
    assert p.kp == tuple(w * w for w in OMEGA_N) and p.kd == tuple(2.0 * w for w in OMEGA_N)
    for kp, kd in zip(p.kp, p.kd):
        assert kd == pytest.approx(2.0 * math.sqrt(kp))  # critically damped


@pytest.mark.parametrize("velocity", ["true", "observer"])
def test_exact_model_error_decays_like_the_critically_damped_system(velocity):
    """Exact model, no disturbance, no saturation, no hold, e(0) = e0 and e'(0) = 0: the error
    follows e0 (1 + omega_n t) exp(-omega_n t), up to the zero-order hold's O(h) (the held
    command lags the 8 rad/s reference by h/2: about jerk h / (2 kp) = 6e-5).  With the observer
    started at the true state it stays converged and the same holds."""
    traj = Trajectory()
    xd0, vd0, _ = traj.evaluate(0.0)
    e0 = [0.1, 0.2, -0.2]  # e = x - x_d
    x0 = [xd0[j] + e0[j] for j in range(3)]
    plant = Plant(PlantParams(disturbance=NO_DISTURBANCE, x0=x0, v0=vd0))
    ctrl = ComputedTorqueController(ComputedTorqueParams(t_switch=0.0, x_hat0=x0, v_hat0=vd0, **TEXTBOOK, **UNLIMITED))
    if velocity == "true":
        ctrl.vobs = TrueVelocity(plant)
    worst = v_err = 0.0
    for t, x, (xd, _, _) in closed_loop(ctrl, plant, traj, 0, round(1.0 / H) + 1):
        decay = (1.0 + WN * t) * math.exp(-WN * t)
        for j in range(3):
            worst = max(worst, abs((x[j] - xd[j]) - e0[j] * decay))
            if t > 1e-3:  # the observer's own first-step extrapolation is off by ~4e-3 once
                v_err = max(v_err, abs(ctrl.v_hat[j] - plant.y[3 + j]))
            assert ctrl.u[j] == ctrl.tau[j]  # unsaturated
    # the whole transient: within 2e-3 e0 + 3e-4 of the continuous critically damped response
    assert worst < 3e-4 + 2e-3 * max(map(abs, e0)), worst
    # after 1 s: e0 (1 + 20) exp(-20) = 4e-8 e0, so only the hold's floor is left
    assert max(abs(x[j] - xd[j]) for j in range(3)) < 3e-4
    assert v_err < 1e-4


@pytest.fixture(scope="module")
def corrected_run():
    """10 s of the corrected scenario's plant, trajectory and disturbance at h = 1e-4 with the
    textbook gains; per-sample records."""
    plant, traj = Plant(CORRECTED.plant), Trajectory(CORRECTED.trajectory)
    ctrl = ComputedTorqueController(ComputedTorqueParams(**TEXTBOOK))
    rows = []
    for t, x, (xd, _, _) in closed_loop(ctrl, plant, traj, 0, round(10.0 / H) + 1):
        rows.append((t, x, xd, list(ctrl.u), list(ctrl.tau), plant.tau_d(t), ctrl.model.inverse_mass(x[2])))
    return ctrl, rows


def test_disturbance_leaves_the_steady_error_M_inv_tau_d_over_kp(corrected_run):
    """Section V disturbance: no disturbance rejection.  e'' + kd e' + kp e = -M^-1 tau_d
    (e = x - x_d), so on [8.5, 10] s the error is about -M^-1 tau_d / kp, not zero."""
    ctrl, rows = corrected_run
    kp = ctrl.params.kp
    err, pred = [0.0] * 3, [0.0] * 3
    for t, x, xd, _, _, td, (p11, p22, p23, p33) in rows:
        if t < 8.5:
            continue
        ptd = (p11 * td[0], p22 * td[1] + p23 * td[2], p23 * td[1] + p33 * td[2])
        for j in range(3):
            err[j] = max(err[j], abs(x[j] - xd[j]))
            pred[j] = max(pred[j], abs(ptd[j] / kp[j]))
    for j in range(3):
        assert 0.5 < err[j] / pred[j] < 2.0, (j, err, pred)
    # far above the zero-order-hold floor of the undisturbed loop (< 3e-4): the error is the disturbance's
    assert err[0] > 1e-3 and err[1] > 0.1 and err[2] > 0.5


def test_commands_stay_within_limits_and_equal_sat_tau(corrected_run):
    """(7) on every sample; the limits are reached (the start-up transient saturates)."""
    ctrl, rows = corrected_run
    hi, lo = ctrl.params.u_upper, ctrl.params.u_lower
    saturated = 0
    for _, _, _, u, tau, _, _ in rows:
        assert u == saturate(tau, hi, lo)
        for j in range(3):
            assert -lo[j] <= u[j] <= hi[j]
        saturated += u != tau
    assert saturated > 0
    assert max(u[0] for _, _, _, u, _, _, _ in rows) == hi[0]


def test_law_is_inverse_dynamics_at_v_hat_after_the_switch():
    """After t_switch: tau = model.inverse_dynamics(x, v_hat, a_d + kd (v_d - v_hat) + kp (x_d - x))."""
    plant, traj, ctrl = Plant(CORRECTED.plant), Trajectory(), ComputedTorqueController()
    p, n = ctrl.params, 0
    for t, x, (xd, vd, ad) in closed_loop(ctrl, plant, traj, 0, round(0.4 / H)):
        if t < p.t_switch:
            continue
        vh = ctrl.v_hat
        a = [ad[j] + p.kd[j] * (vd[j] - vh[j]) + p.kp[j] * (xd[j] - x[j]) for j in range(3)]
        assert ctrl.tau == pytest.approx(ctrl.model.inverse_dynamics(x, vh, a), rel=1e-12, abs=1e-9)
        n += 1
    assert n > 1000


def test_start_up_is_the_finite_time_controllers_bit_for_bit():
    """Before t_switch both controllers apply the same c_tau of (16) with the same observer: the
    same u and v_hat, bit for bit, on the same plant; after it the laws differ."""
    plant, traj = Plant(CORRECTED.plant), Trajectory()
    base, ftc = ComputedTorqueController(), FiniteTimeController(CORRECTED.controller)
    t_switch, differ = base.params.t_switch, 0
    for t, x, ref in closed_loop(base, plant, traj, 0, round(0.3 / H)):
        u = ftc.output(t, x, *ref)
        if t < t_switch - 1e-9:
            assert u == base.u and ftc.v_hat == base.v_hat and ftc.x_hat == base.x_hat
        else:
            differ += u != base.u
        ftc.advance(H)
    assert differ > 0.9 * round((0.3 - t_switch) / H)


def test_output_is_idempotent_within_a_sample_and_direct_feedthrough():
    """output() may be called again at a sample, with other inputs too: only advance() changes
    the state, and u responds to the x of this very sample."""
    traj = Trajectory()
    for t_switch in (0.25, 0.0):  # the hold (16), then the computed-torque law (unsaturated near x_d)
        c = ComputedTorqueController(ComputedTorqueParams(t_switch=t_switch, **TEXTBOOK))
        x = [xj + 0.01 for xj in traj.evaluate(H)[0]]
        c.output(0.0, x, *traj.evaluate(0.0))
        c.advance(H)
        u1 = list(c.output(H, x, *traj.evaluate(H)))
        s1 = json.dumps(c.get_state())
        assert u1[1] == c.tau[1]  # joint 2 not saturated: a change of u is the law's
        u3 = list(c.output(H, [x[0], x[1] + 0.01, x[2]], *traj.evaluate(H)))
        assert u3[1] != u1[1]
        u2 = c.output(H, x, *traj.evaluate(H))
        assert u1 == u2 and json.dumps(c.get_state()) == s1


def test_state_restore_is_bit_exact():
    """Save through JSON between samples, continue, restore (the same object and a fresh one),
    continue again: identical outputs bit for bit, across the switch of (16)."""
    traj = Trajectory()

    def run(ctrl, plant, k0, k1):
        return [list(ctrl.u) + list(ctrl.tau) + list(ctrl.x_hat) + list(ctrl.v_hat)
                for _ in closed_loop(ctrl, plant, traj, k0, k1)]

    c, plant = ComputedTorqueController(), Plant()
    run(c, plant, 0, 2000)
    saved, y = json.loads(json.dumps(c.get_state())), list(plant.y)
    first = run(c, plant, 2000, 3500)  # crosses t_switch = 0.25 s
    c.set_state(saved)
    plant.y = list(y)
    assert run(c, plant, 2000, 3500) == first
    c2, plant2 = ComputedTorqueController(), Plant()
    c2.set_state(saved)
    plant2.y = list(y)
    assert run(c2, plant2, 2000, 3500) == first


def test_explicit_observer_is_the_same_code_path():
    """discretization='explicit' selects the explicit super-twisting observer, as in
    FiniteTimeController; it tracks too (no disturbance, exact model)."""
    from ftmanip.models.observers import SuperTwistingObserver

    ctrl = ComputedTorqueController(ComputedTorqueParams(discretization="explicit"))
    assert type(ctrl.vobs) is SuperTwistingObserver
    plant = Plant(PlantParams(disturbance=NO_DISTURBANCE))
    for t, x, (xd, _, _) in closed_loop(ctrl, plant, Trajectory(), 0, round(2.0 / H) + 1):
        pass
    assert max(abs(x[j] - xd[j]) for j in range(3)) < 1e-2


@pytest.mark.parametrize("changes, words", [
    (dict(kp=(-400.0, 400.0, 400.0)), ["kp[1]", "-400", "> 0"]),
    (dict(kp=(400.0, 0.0, 400.0)), ["kp[2]", "0", "> 0"]),
    (dict(kd=(40.0, 40.0, -1.0)), ["kd[3]", "-1", "> 0"]),
    (dict(kd=(math.nan, 40.0, 40.0)), ["kd[1]", "nan", "finite"]),
    (dict(kp=(400.0, 400.0)), ["kp", "2 elements", "3"]),
    (dict(sto_L=(0.0, 1.0, 1.0)), ["sto_L[1]", "> 0"]),
    (dict(t_switch=-1.0), ["t_switch", "-1", ">= 0"]),
    (dict(u_lower=(1.0, -1.0, 1.0)), ["u_lower[2]", "-1", ">= 0"]),
    (dict(hold_kd=(1.0, 1.0, math.inf)), ["hold_kd[3]", "inf", "finite"]),
    (dict(discretization="trapezoidal"), ["discretization", "trapezoidal", "implicit"]),
])
def test_bad_parameters_raise_one_line_value_error_naming_them(changes, words):
    with pytest.raises(ValueError) as exc:
        ComputedTorqueParams(**changes)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, (w, msg)
