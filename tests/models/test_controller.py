"""Saturation (7), the start-up switch (16), the discrete update, state, parameter validation."""

import json
import math

import pytest

from ftmanip.models.finite_time import ControllerParams, FiniteTimeController
from ftmanip.models.dynamics import ManipulatorParams
from ftmanip.models.control import saturate
from ftmanip.models.plant import Plant
from ftmanip.systems.scenarios import CORRECTED, PAPER
from ftmanip.models.trajectory import Trajectory

H = 1e-4


def closed_loop(params, n, plant=None, start=0):
    """Run n steps; yields (t, controller) after each output()."""
    plant = plant or Plant()
    ctrl = FiniteTimeController(params)
    traj = Trajectory()
    for k in range(start, start + n):
        t = k * H
        ctrl.output(t, plant.y[0:3], *traj.evaluate(t))
        yield t, ctrl, plant
        plant.step(t, H, ctrl.u)
        ctrl.advance(H)


def test_saturation_clips_per_joint():
    assert saturate([300.0, -70.0, 5.0], (224.0, 80.0, 80.0), (163.0, 60.0, 60.0)) == [224.0, -60.0, 5.0]
    assert saturate([-200.0, 81.0, -60.0], (224.0, 80.0, 80.0), (163.0, 60.0, 60.0)) == [-163.0, 80.0, -60.0]


def test_commands_stay_within_limits_and_equal_sat_tau():
    p = CORRECTED.controller
    for t, c, _ in closed_loop(p, 5000):
        for j in range(3):
            assert -p.u_lower[j] <= c.u[j] <= p.u_upper[j]
            assert c.u[j] == min(max(c.tau[j], -p.u_lower[j]), p.u_upper[j])


def test_switch_16_holds_with_c_tau_then_applies_12():
    """Before t_switch: tau = G + Kp (x(0) - x) - Kd v_hat exactly; after: the law (12)."""
    p = CORRECTED.controller
    G = sum((ManipulatorParams().m1, ManipulatorParams().m2, ManipulatorParams().m3)) * 9.81
    x0 = None
    after = 0
    for t, c, plant in closed_loop(p, round(0.4 / H)):
        x = plant.y[0:3]
        x0 = x0 or list(x)
        c_tau = [p.hold_kp[j] * (x0[j] - x[j]) - p.hold_kd[j] * c.v_hat[j] for j in range(3)]
        c_tau[0] += G
        if t < p.t_switch:
            assert c.tau == pytest.approx(c_tau, rel=1e-12, abs=1e-12)
        elif any(abs(c.tau[j] - c_tau[j]) > 1.0 for j in range(3)):
            after += 1
    assert after > 0.9 * round((0.4 - p.t_switch) / H)


def test_output_is_idempotent_and_direct_feedthrough():
    """output() at a sample may be called again with new inputs; only advance() changes the
    state, and u responds to the x given at that sample (no hidden delay)."""
    c = FiniteTimeController(CORRECTED.controller)
    traj = Trajectory()
    x = [-1.0, -3.0, 1.0]
    c.output(0.0, x, *traj.evaluate(0.0))
    c.advance(H)
    u1 = list(c.output(H, x, *traj.evaluate(H)))
    s1 = json.dumps(c.get_state())
    u2 = c.output(H, x, *traj.evaluate(H))
    assert u1 == u2 and json.dumps(c.get_state()) == s1
    u3 = c.output(H, [x[0], x[1] + 0.01, x[2]], *traj.evaluate(H))
    assert u3[1] != u1[1]  # c_tau's stiffness acts on the x of this very sample


@pytest.mark.parametrize("scenario", [CORRECTED, PAPER], ids=["corrected", "paper"])
def test_state_round_trip_is_bit_exact(scenario):
    """Between samples: get_state -> JSON -> set_state into a fresh controller continues
    bit-identically."""
    traj = Trajectory()

    def run(ctrl, plant, k0, k1):
        out = []
        for k in range(k0, k1):
            t = k * H
            ctrl.output(t, plant.y[0:3], *traj.evaluate(t))
            out.append(list(ctrl.u) + list(ctrl.v_hat) + list(ctrl.taud_hat) + list(ctrl.s))
            plant.step(t, H, ctrl.u)
            ctrl.advance(H)
        return out

    c, plant = FiniteTimeController(scenario.controller), Plant()
    run(c, plant, 0, 300)
    saved, y = json.loads(json.dumps(c.get_state())), list(plant.y)
    first = run(c, plant, 300, 600)
    c2, plant2 = FiniteTimeController(scenario.controller), Plant()
    c2.set_state(saved)
    plant2.y = y
    assert run(c2, plant2, 300, 600) == first


def test_delta_u_feedback_winds_up_E5():
    """(12) with -Delta_u of the previous sample: while saturated, tau grows without bound."""
    grow = CORRECTED.controller.replace(delta_u_feedback=True, u_upper=(80.0, 80.0, 80.0), u_lower=(60.0, 60.0, 60.0))
    keep = CORRECTED.controller.replace(delta_u_feedback=False, u_upper=(80.0, 80.0, 80.0), u_lower=(60.0, 60.0, 60.0))
    peak = {}
    for name, p in (("grow", grow), ("keep", keep)):
        peak[name] = max(abs(c.tau[0]) for _, c, _ in closed_loop(p, round(1.0 / H)))
    assert peak["keep"] < 500.0
    assert peak["grow"] > 10 * peak["keep"]


def test_explicit_switching_terms_chatter_E4():
    """Explicit Euler: the switching terms of (9) with the printed global bound reach u through
    tau_s and make joints 2 and 3 chatter by N.m from sample to sample; the implicit scheme
    (corrected) leaves a smooth command."""
    def chatter(p):
        prev, total, n = None, 0.0, 0
        for t, c, _ in closed_loop(p, round(1.5 / H)):
            if t > 1.0 and prev is not None:
                total += abs(c.u[1] - prev[1]) + abs(c.u[2] - prev[2])
                n += 1
            prev = list(c.u)
        return total / n
    explicit = chatter(CORRECTED.controller.replace(discretization="explicit", filtered_tau_s=False))
    implicit = chatter(CORRECTED.controller)
    assert explicit > 1.0          # N.m per sample
    assert implicit < 1e-2
    assert explicit > 1000 * implicit


@pytest.mark.parametrize("changes, words", [
    (dict(c=1.5), ["c", "1.5", "(0, 1)"]),
    (dict(varpi_x=0.0), ["varpi_x", "0", "(0, 1)"]),
    (dict(xi=1.0), ["xi", "1", "(0, 1)"]),
    (dict(epsilon=0.0), ["epsilon", "> 0"]),
    (dict(gamma=-2.0), ["gamma", "-2", "> 0"]),
    (dict(u_lower=(1.0, -1.0, 1.0)), ["u_lower[2]", "-1", ">= 0"]),
    (dict(u_upper=(math.nan, 1.0, 1.0)), ["u_upper[1]", "nan", "finite"]),
    (dict(velocity_observer="levant"), ["velocity_observer", "levant", "super-twisting"]),
    (dict(t_switch=-1.0), ["t_switch", ">= 0"]),
])
def test_parameter_validation_names_parameter_value_and_range(changes, words):
    with pytest.raises(ValueError) as exc:
        ControllerParams(**changes)
    msg = str(exc.value)
    for w in words:
        assert w in msg, (w, msg)


@pytest.mark.parametrize("pattern", [(1e-4, 2e-4), (2e-4, 1e-4, 1e-4)])
def test_variable_sample_steps_track_like_fixed_ones(pattern):
    """The implicit super-twisting velocity is extrapolated with the actual spacing of its last two
    midpoint velocities: alternating steps track as well as a fixed step (10 s, corrected)."""
    plant, ctrl, traj = Plant(CORRECTED.plant), FiniteTimeController(CORRECTED.controller), Trajectory()
    t, k, worst = 0.0, 0, 0.0
    while t < 10.0 - 1e-12:
        h = pattern[k % len(pattern)]
        x = plant.y[0:3]
        xd = traj.evaluate(t)
        ctrl.output(t, x, *xd)
        if t >= 8.5:
            worst = max(worst, max(abs(x[j] - xd[0][j]) for j in range(3)))
        plant.step(t, h, ctrl.u)
        ctrl.advance(h)
        t += h
        k += 1
    assert worst < 2e-3
