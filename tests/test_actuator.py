"""The actuator (ftmanip.actuator, fmus/Actuator): ideal it passes u through bit for bit; its lag is
the exact zero-order-hold discretisation of T_a tau' = u - tau; its rate and torque limits hold."""

from __future__ import annotations

import dataclasses
import math
import random

import numpy as np
import pytest
from fmpy import simulate_fmu

from ftmanip import reference
from ftmanip.actuator import Actuator, ActuatorParams
from ftmanip.build import fmu_path
from ftmanip.systems import SYSTEMS, Component, with_params

T = 1.0


def _run(act, u_of_t, h, n):
    out = []
    for k in range(n):
        t = k * h
        out.append(list(act.output(t, u_of_t(t))))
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
    a, b = reference.simulate(corrected, stop_time=T), reference.simulate(ideal, stop_time=T)
    for c in a.dtype.names:
        assert np.array_equal(a[c], b[c]), c
    for j in (1, 2, 3):
        assert np.array_equal(b[f"actuator.tau[{j}]"], b[f"controller.u[{j}]"])


@pytest.mark.parametrize("T_a, h", [(5e-3, 1e-3), (0.5e-3, 1e-4), (20e-3, 1e-3), (2e-3, 3e-3)])
def test_lag_step_response_is_exact(T_a, h):
    """A unit step of u from tau = 0: tau(t_k) = 1 - exp(-t_k / T_a) at every sample -- the exact
    solution, since the zero-order-hold discretisation is exact for a held input."""
    act = Actuator(ActuatorParams(T_a=(T_a, 2 * T_a, 4 * T_a)))
    n = round(10 * T_a / h)
    out = _run(act, lambda t: [1.0, -2.0, 3.0], h, n)
    for k, y in enumerate(out):
        t = k * h
        for j, (Tj, a) in enumerate(((T_a, 1.0), (2 * T_a, -2.0), (4 * T_a, 3.0))):
            assert y[j] == pytest.approx(a * -math.expm1(-t / Tj), rel=0, abs=1e-14 * (k + 1))


def test_rate_limit_and_torque_limits():
    r, lim = 500.0, 80.0
    act = Actuator(ActuatorParams(T_a=(1e-3, 0.0, 0.0), rate_limit=(r, r, 0.0), u_upper=(lim, lim, lim),
                                  u_lower=(60.0, 60.0, 60.0)))
    h = 1e-3
    out = np.array(_run(act, lambda t: [200.0 if t < 0.5 else -200.0] * 3, h, 1000))
    d = np.abs(np.diff(out, axis=0))
    assert d[:, 0].max() <= r * h * (1 + 1e-12) and d[:, 1].max() <= r * h * (1 + 1e-12)
    assert d[:, 0].max() == pytest.approx(r * h) and d[:, 1].max() == pytest.approx(r * h)  # the limit acts
    assert out.max() == lim and out.min() == -60.0  # the torque limits, reached
    assert out[1, 2] == lim and out[600, 2] == -60.0  # no rate limit, no lag on joint 3: the limited u at once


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
                     start_values={"T_a[1]": 5e-3, "T_a[2]": 0.0, "T_a[3]": 20e-3}, output=["tau[1]", "tau[2]", "tau[3]"])
    t = r["time"]
    assert np.abs(r["tau[1]"] - -np.expm1(-t / 5e-3)).max() <= 1e-13
    assert np.abs(r["tau[3]"] - -np.expm1(-t / 20e-3)).max() <= 1e-13
    assert np.all(r["tau[2]"] == 1.0)  # T_a = 0: u at once


def test_actuator_bandwidth_costs_tracking():
    """A slower drive (20 ms) degrades the corrected loop's tracking relative to the 2 ms one."""
    from ftmanip import metrics

    base = SYSTEMS["Manipulator_actuator"]
    slow = with_params(base, "actuator", T_a=(20e-3, 20e-3, 20e-3))
    e_fast = max(metrics.summarize(reference.simulate(base)).tracking_max)
    e_slow = max(metrics.summarize(reference.simulate(slow)).tracking_max)
    assert e_slow > 2 * e_fast
    assert isinstance(base.component("actuator"), Component)
