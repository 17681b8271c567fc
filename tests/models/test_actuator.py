"""The actuator (ftmanip.models.actuator, fmus/Actuator): ideal it passes u through bit for bit; its lag is
the exact zero-order-hold discretisation of T_a x' = u - x and it delivers the lag's exact mean
over each step; its rate and torque limits hold."""

from __future__ import annotations

import dataclasses
import math
import random

import numpy as np
import pytest
from fmpy import simulate_fmu

from ftmanip.systems import inprocess
from ftmanip.models.actuator import Actuator, ActuatorParams
from ftmanip.build.project import fmu_path
from ftmanip.systems.catalogue import SYSTEMS
from ftmanip.systems.description import ComponentDescription, with_params

T = 1.0


def _run(act, u_of_t, h, n):
    """(tau, x) at each of n samples."""
    out = []
    for k in range(n):
        t = k * h
        tau = list(act.output(t, u_of_t(t)))
        out.append((tau, list(act.x)))
        act.advance(h)
    return out


def test_ideal_actuator_passes_u_through_bit_for_bit():
    rng = random.Random(1)
    act = Actuator()
    for k in range(2000):
        u = [rng.uniform(-1e3, 1e3), -0.0 if k % 7 == 0 else rng.gauss(0.0, 1e-300), rng.uniform(-1e9, 1e9)]
        y = act.output(k * 1e-3, u)
        assert [math.copysign(1.0, a) for a in y] == [math.copysign(1.0, a) for a in u]
        assert y == u
        act.advance(1e-3)


def test_ideal_actuator_in_the_loop_changes_nothing():
    """The corrected system with an ideal actuator between controller and plant equals the
    corrected system, bit for bit (the actuator's tau is the controller's u)."""
    corrected = SYSTEMS["Manipulator_corrected"]
    ideal = with_params(SYSTEMS["Manipulator_actuator"], "actuator", **dataclasses.asdict(ActuatorParams()))
    a, b = inprocess.simulate(corrected, stop_time=T), inprocess.simulate(ideal, stop_time=T)
    for c in a.dtype.names:
        assert np.array_equal(a[c], b[c]), c
    for j in (1, 2, 3):
        assert np.array_equal(b[f"actuator.tau[{j}]"], b[f"controller.u[{j}]"])


@pytest.mark.parametrize("T_a, h", [(5e-3, 1e-3), (0.5e-3, 1e-4), (20e-3, 1e-3), (2e-3, 3e-3)])
def test_lag_step_response_is_exact(T_a, h):
    """A step of u from x = 0: x(t_k) = A (1 - exp(-t_k / T_a)) at every sample -- the exact
    solution, since the zero-order-hold discretisation is exact for a held input -- and tau, from
    the second sample on, the exact mean of that solution over [t_k, t_k + h]."""
    amps, Ts = (1.0, -2.0, 3.0), (T_a, 2 * T_a, 4 * T_a)
    act = Actuator(ActuatorParams(T_a=Ts))
    n = round(10 * T_a / h)
    out = _run(act, lambda t: list(amps), h, n)
    for k, (tau, x) in enumerate(out):
        t = k * h
        for j, (Tj, a) in enumerate(zip(Ts, amps)):
            assert x[j] == pytest.approx(a * -math.expm1(-t / Tj), rel=0, abs=1e-14 * (k + 1))
            mean = a * (1.0 + (Tj / h) * math.exp(-t / Tj) * math.expm1(-h / Tj))  # (1/h) int_t^t+h
            assert tau[j] == (0.0 if k == 0 else pytest.approx(mean, rel=0, abs=1e-14 * (k + 1)))


def test_lag_tends_to_the_command_as_T_a_goes_to_zero():
    """No step's delay appears for a short lag: tau -> u as T_a -> 0 (continuous at T_a = 0)."""
    u = lambda t: [100 * math.sin(40 * t), 80 * math.cos(30 * t), 20.0]  # noqa: E731
    ideal = [tau for tau, _ in _run(Actuator(), u, 1e-3, 200)]
    for T_a, bound in ((1e-4, 0.5), (1e-6, 5e-3), (1e-9, 5e-6)):
        lag = [tau for tau, _ in _run(Actuator(ActuatorParams(T_a=(T_a,) * 3)), u, 1e-3, 200)]
        assert max(abs(a - b) for r, s in zip(ideal[1:], lag[1:]) for a, b in zip(r, s)) < bound


def test_rate_limit_and_torque_limits():
    r, lim = 500.0, 80.0
    act = Actuator(ActuatorParams(T_a=(1e-3, 0.0, 0.0), rate_limit=(r, r, 0.0), u_upper=(lim, lim, lim),
                                  u_lower=(60.0, 60.0, 60.0)))
    h = 1e-3
    run = _run(act, lambda t: [200.0 if t < 0.5 else -200.0] * 3, h, 1000)
    tau, x = np.array([a for a, _ in run]), np.array([b for _, b in run])
    d = np.abs(np.diff(x[:, :2], axis=0))
    assert d.max() <= r * h * (1 + 1e-12) and d.max() == pytest.approx(r * h)  # the limit acts on the torque
    # what is delivered over a step is the mean of the torque's path on it: between its ends
    lo, hi = np.minimum(x[:-1], x[1:]), np.maximum(x[:-1], x[1:])
    assert np.all((tau[1:-1] >= lo[1:] - 1e-12) & (tau[1:-1] <= hi[1:] + 1e-12))
    for out in (tau, x):
        assert out.max() == lim and out.min() == -60.0  # the torque limits, reached
    assert tau[1, 2] == lim and tau[600, 2] == -60.0  # no rate limit, no lag on joint 3: the limited u at once
    ramp = np.nonzero(np.isclose(np.abs(np.diff(x[:, 0])), r * h, rtol=1e-9, atol=0))[0][1:]  # k = 0: no h yet
    assert len(ramp) > 100 and np.allclose(tau[ramp, 0], 0.5 * (x[ramp, 0] + x[ramp + 1, 0]), rtol=0, atol=1e-12)  # a ramp's mean


def test_state_restores_exactly():
    p = ActuatorParams(T_a=(3e-3, 0.0, 1e-2), rate_limit=(0.0, 300.0, 1e3), u_upper=(50.0, 0.0, 0.0))
    a, b = Actuator(p), Actuator(p)
    u = lambda t: [100 * math.sin(40 * t), 80 * math.cos(30 * t), 20.0]  # noqa: E731
    _run(a, u, 1e-3, 137)
    b.set_state(a.get_state())
    assert _run(a, u, 1e-3, 50) == _run(b, u, 1e-3, 50)


def test_negative_time_constant_is_refused():
    with pytest.raises(ValueError, match="T_a"):
        ActuatorParams(T_a=(-1e-3, 0.0, 0.0))


def test_fmu_step_response_is_exact(built):
    """The FMU in fmpy: the same exact step response (u = 1 from t = 0, held), 5 ms lag."""
    fmu = fmu_path("Actuator")
    inputs = np.array([(0.0, 1.0, 1.0, 1.0), (1.0, 1.0, 1.0, 1.0)],
                      dtype=[("time", float), ("u[1]", float), ("u[2]", float), ("u[3]", float)])
    r = simulate_fmu(str(fmu), stop_time=0.05, step_size=1e-3, output_interval=1e-3, input=inputs,
                     start_values={"T_a[1]": 5e-3, "T_a[2]": 0.0, "T_a[3]": 20e-3},
                     output=["tau[1]", "tau[2]", "tau[3]", "tau_lag[1]", "tau_lag[3]"])
    t = r["time"]
    for j, T_a in ((1, 5e-3), (3, 20e-3)):
        assert np.abs(r[f"tau_lag[{j}]"] - -np.expm1(-t / T_a)).max() <= 1e-13
        mean = 1.0 + (T_a / 1e-3) * np.exp(-t / T_a) * np.expm1(-1e-3 / T_a)
        assert r[f"tau[{j}]"][0] == 0.0 and np.abs(r[f"tau[{j}]"][1:] - mean[1:]).max() <= 1e-13
    assert np.all(r["tau[2]"] == 1.0)  # T_a = 0: u at once


def test_actuator_bandwidth_costs_tracking():
    """A slower drive (20 ms) degrades the corrected loop's tracking relative to the 2 ms one."""
    from ftmanip.analysis import metrics

    base = SYSTEMS["Manipulator_actuator"]
    slow = with_params(base, "actuator", T_a=(20e-3, 20e-3, 20e-3))
    e_fast = max(metrics.summarize(inprocess.simulate(base)).tracking_max)
    e_slow = max(metrics.summarize(inprocess.simulate(slow)).tracking_max)
    assert e_slow > 2 * e_fast
    assert isinstance(base.component("actuator"), ComponentDescription)
