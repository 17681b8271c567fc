"""Tests of ftmanip.models.plant: the RK4 zero-order-hold integration of eq (1) with the bounded
disturbance of Section V.

The reference solution is scipy's solve_ivp (DOP853, rtol=1e-10, atol=1e-12) of the same ODE
written here with numpy from the model's M, B, C, G matrices and an independently written
disturbance (not Plant._rhs), integrated interval by interval so the zero-order hold is exact.
"""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp, trapezoid

from ftmanip.models.dynamics import ManipulatorModel, ManipulatorParams
from ftmanip.models.plant import DisturbanceParams, Plant, PlantParams

NO_DIST = DisturbanceParams(dist_offset=0.0, dist_amp=0.0, dist_pos_gain=0.0)
T_FREE = 5.0
H = 1e-3


def profile(t):
    """The torque profile of the reference runs, sampled at the start of each hold interval."""
    return [40.0 + 5.0 * math.sin(3.0 * t), 2.0 * math.cos(5.0 * t), 0.5 * math.sin(7.0 * t)]


def reference_rhs(model):
    """dy/dt of eq (1) with the Section V disturbance, from the model's matrices, with numpy."""

    def rhs(t, y, u):
        x, v = y[:3], y[3:]
        M = np.array(model.mass_matrix(x))
        B = np.array(model.B(x))
        C = np.array(model.C(x))
        G = np.array(model.G(x))
        vv = np.array([v[0] * v[1], v[0] * v[2], v[1] * v[2]])
        tau_d = (1.0 + np.sin(t)) * np.ones(3) + 0.2 * x  # Section V: (1 + sin t)[1,1,1] + 0.2 x
        acc = np.linalg.solve(M, u - B @ vv - C @ v ** 2 - G - tau_d)
        return np.concatenate([v, acc])

    return rhs


def reference_run(hold, T=1.0):
    """solve_ivp over each hold interval [k hold, (k+1) hold] with u = profile(k hold) held."""
    params = PlantParams()
    rhs = reference_rhs(ManipulatorModel(params.manipulator))
    y = np.array(list(params.x0) + list(params.v0))
    ys = [y]
    for k in range(round(T / hold)):
        t0 = k * hold
        sol = solve_ivp(rhs, (t0, t0 + hold), y, method="DOP853", rtol=1e-10, atol=1e-12,
                        args=(np.array(profile(t0)),))
        assert sol.success
        y = sol.y[:, -1]
        ys.append(y)
    return np.array(ys)


@pytest.fixture(scope="module")
def ref_1ms():
    return reference_run(1e-3)


@pytest.fixture(scope="module")
def ref_10ms():
    return reference_run(1e-2)


def free_plant(c32_as_printed=False):
    params = PlantParams(manipulator=ManipulatorParams(g=0.0), disturbance=NO_DIST,
                         x0=(0.1, 0.3, 1.0), v0=(0.0, 2.0, -3.0))
    return Plant(params, c32_as_printed=c32_as_printed)


def max_energy_drift(plant, T=T_FREE, h=H):
    E0 = plant.energy()
    drift = 0.0
    for k in range(round(T / h)):
        plant.step(k * h, h, (0.0, 0.0, 0.0))
        drift = max(drift, abs(plant.energy() - E0))
    return drift


# --- energy ---------------------------------------------------------------------------------
def test_free_motion_conserves_energy():
    plant = free_plant()
    drift = max_energy_drift(plant)
    assert drift < 1e-6
    assert plant.t == pytest.approx(T_FREE)
    # the motion is not trivial: the arm really moves over the 5 s
    assert abs(plant.y[1] - 0.3) > 1.0
    assert np.abs(np.array(plant.v) - [0.0, 2.0, -3.0]).max() > 0.5


def test_free_motion_with_printed_c32_does_not_conserve_energy():
    """E1: EQUATIONS.md reports about 0.3 J of drift in 5 s with the printed sign."""
    drift = max_energy_drift(free_plant(c32_as_printed=True))
    assert drift > 0.1
    assert drift < 1.0  # about 0.27 J measured; the order of magnitude of the paper note


def _work_run(c32_as_printed=False, T=2.0, h=1e-4):
    """Gravity on, no disturbance, u held constant: returns E(T) - E(0) and the trapezoidal
    integral of u.v sampled at every communication step h."""
    plant = Plant(PlantParams(disturbance=NO_DIST), c32_as_printed=c32_as_printed)
    u = np.array([30.0, 0.5, -0.2])
    E0 = plant.energy()
    power = [u @ np.array(plant.v)]
    for k in range(round(T / h)):
        plant.step(k * h, h, u.tolist())
        power.append(u @ np.array(plant.v))
    return plant.energy() - E0, trapezoid(power, dx=h), plant


def test_energy_change_equals_input_work():
    """dE/dt = u.v when tau_d = 0 (the Coriolis power vanishes by the skew-symmetry of
    M' - 2N).  Tolerance 1e-7 J on about 40 J: the trapezoidal error at h = 1e-4 s is
    T h^2 / 12 max|d^2(u.v)/dt^2| ~ 1e-9 J here (3e-9 J measured, against 1.3e-7 J at
    h = 1e-3 s, i.e. the h^2 scaling of the quadrature), so 1e-7 leaves a 30x margin."""
    dE, W, plant = _work_run()
    assert abs(W) > 10.0  # non-trivial work ...
    assert abs(plant.y[0] - PlantParams().x0[0]) > 0.1  # ... and the potential energy changes
    assert abs(dE - W) < 1e-7


def test_energy_change_with_printed_c32_is_not_input_work():
    dE, W, _ = _work_run(c32_as_printed=True, h=1e-3)
    assert abs(dE - W) > 1e-3


# --- agreement with an independent solution -------------------------------------------------
def test_paper_disturbance_is_default():
    d = DisturbanceParams()
    assert (d.dist_offset, d.dist_amp, d.dist_freq, d.dist_pos_gain) == (1.0, 1.0, 1.0, 0.2)
    assert d(0.7, [0.1, -0.2, 0.3]) == pytest.approx(
        [1 + math.sin(0.7) + 0.02, 1 + math.sin(0.7) - 0.04, 1 + math.sin(0.7) + 0.06], rel=1e-15)


def test_matches_solve_ivp_1ms_hold(ref_1ms):
    plant = Plant()
    err = 0.0
    for k in range(1000):
        t = k * H
        plant.step(t, H, profile(t))
        err = max(err, np.abs(np.array(plant.y) - ref_1ms[k + 1]).max())
    assert err < 1e-7
    # the run leaves the initial state substantially (so the comparison is meaningful)
    assert np.abs(ref_1ms[-1] - ref_1ms[0]).max() > 1.0


def test_substeps_make_accuracy_independent_of_communication_step(ref_10ms):
    """u held over 10 ms, stepped once as one 1e-2 communication step (100 RK4 sub-steps of
    1e-4) and once as ten 1e-3 steps: same state; and both agree with solve_ivp."""
    coarse, fine = Plant(), Plant()
    assert coarse.params.max_step == 1e-4
    err_cf = err_ref = 0.0
    for k in range(100):
        t = k * 1e-2
        u = profile(t)
        coarse.step(t, 1e-2, u)
        for j in range(10):
            fine.step(t + j * 1e-3, 1e-3, u)
        err_cf = max(err_cf, np.abs(np.array(coarse.y) - np.array(fine.y)).max())
        err_ref = max(err_ref, np.abs(np.array(coarse.y) - ref_10ms[k + 1]).max())
    assert err_cf < 1e-8
    assert err_ref < 1e-7


def test_max_step_limits_the_substep():
    """A single RK4 step over 1e-2 s (max_step = 1e-2) is visibly less accurate than the
    sub-stepped one, so the sub-stepping test above can fail."""
    one = Plant(PlantParams(max_step=1e-2))
    sub = Plant()
    for k in range(100):
        t = k * 1e-2
        one.step(t, 1e-2, profile(t))
        sub.step(t, 1e-2, profile(t))
    assert np.abs(np.array(one.y) - np.array(sub.y)).max() > 1e-6


# --- inputs ----------------------------------------------------------------------------------
def test_tau_ext_acts_as_disturbance():
    """tau_ext adds to tau_d of (1): the same as reducing u by tau_ext."""
    u, ext = [35.0, 0.4, -0.3], [1.5, -0.2, 0.05]
    a, b, c = Plant(), Plant(), Plant()
    for k in range(50):
        t = k * H
        a.step(t, H, u, ext)
        b.step(t, H, [u[i] - ext[i] for i in range(3)])
        c.step(t, H, u)
    assert a.y == b.y
    assert np.abs(np.array(a.y) - np.array(c.y)).max() > 1e-4  # tau_ext is not ignored


def test_plant_acceleration_is_model_forward_dynamics():
    """The plant's derivative equals forward_dynamics(x, v, u, tau_d(t)) of the model with the
    plant's own reported disturbance Plant.tau_d(t)."""
    plant = Plant()
    plant.y = [0.05, -0.7, 0.4, 0.3, -1.2, 2.1]
    u, t = [33.0, 0.7, -0.4], 0.37
    dy = plant._rhs(t, plant.y, *u)
    acc = plant.model.forward_dynamics(plant.x, plant.v, u, plant.tau_d(t))
    np.testing.assert_allclose(dy[3:], acc, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(dy[:3], plant.v, rtol=0, atol=0)


def test_tau_d_report_consistent_with_tau_ext_in_step():
    plant = Plant()
    u, ext, t = [33.0, 0.7, -0.4], [1.0, 0.5, -0.25], 0.0
    reported = plant.tau_d(t, ext)
    expected = Plant()
    # eq (1): tau = M a + ... + tau_d, so the state reached with disturbance "reported" is
    # that of a plant without tau_ext whose u is reduced by tau_ext
    plant.step(t, H, u, ext)
    expected.step(t, H, [u[i] - ext[i] for i in range(3)])
    assert reported == pytest.approx([d + e for d, e in zip(Plant().tau_d(t), ext)])
    np.testing.assert_allclose(plant.y, expected.y, rtol=1e-14, atol=1e-14)


def test_step_uses_callers_time():
    """The disturbance is evaluated at the caller's t, not an accumulated clock."""
    a, b = Plant(), Plant()
    a.step(0.0, H, profile(0.0))
    b.step(1.0, H, profile(0.0))  # same state, different disturbance time
    assert a.y != b.y
    assert b.t == pytest.approx(1.0 + H)


# --- validation ------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [0, -1e-4, float("nan")])
def test_max_step_must_be_positive(value):
    with pytest.raises(ValueError, match="max_step"):
        PlantParams(max_step=value)


# --- friction -------------------------------------------------------------------------------------
FRICTION = dict(friction_coulomb=(2.0, 0.1, 0.1), friction_viscous=(2.0, 0.02, 0.02))


def test_default_plant_has_no_friction_and_keeps_its_substep():
    """With the defaults the plant is the paper's: the frictionless right-hand side, sub-steps of max_step."""
    p = Plant()
    assert not p.params.has_friction
    assert p.substep == p.params.max_step
    assert p.friction([1.0, -2.0, 3.0]) == [0.0, 0.0, 0.0]


def test_energy_lost_equals_friction_work():
    """dE/dt = u.v - F(v).v with tau_d = 0: the energy lost is the friction work, to the accuracy of
    the trapezoidal quadrature of both powers at h = 1e-4 s (as test_energy_change_equals_input_work)."""
    h, T = 1e-4, 0.5
    plant = Plant(PlantParams(disturbance=NO_DIST, **FRICTION))
    u = np.array([40.0, 0.5, -0.2])
    E0 = plant.energy()
    p_in = [u @ np.array(plant.v)]
    p_f = [np.array(plant.friction(plant.v)) @ np.array(plant.v)]
    for k in range(round(T / h)):
        plant.step(k * h, h, u.tolist())
        p_in.append(u @ np.array(plant.v))
        p_f.append(np.array(plant.friction(plant.v)) @ np.array(plant.v))
    W_in, W_f = trapezoid(p_in, dx=h), trapezoid(p_f, dx=h)
    assert W_f > 1.0                                  # friction really dissipates ...
    assert abs(W_in) > 10.0                           # ... against a real input
    assert abs((plant.energy() - E0) - (W_in - W_f)) < 1e-6 * W_f


def test_coulomb_friction_sub_step_keeps_rk4_stable():
    """Stiff regularised Coulomb friction (f_c / v_s = 500 per unit velocity): the sub-step shrinks
    to 1 / (lambda_max(M^-1) stiffness), and free motion then only loses energy, at every step."""
    plant = Plant(PlantParams(disturbance=NO_DIST, manipulator=ManipulatorParams(g=0.0), v0=(1.0, 2.0, -3.0),
                              friction_coulomb=(0.5, 0.5, 0.5)))
    assert plant.substep < plant.params.max_step / 10
    E = [plant.energy()]
    for k in range(1000):
        plant.step(k * 1e-4, 1e-4, (0.0, 0.0, 0.0))
        E.append(plant.energy())
    assert all(b <= a + 1e-12 for a, b in zip(E, E[1:]))
    assert E[-1] < 0.95 * E[0]
