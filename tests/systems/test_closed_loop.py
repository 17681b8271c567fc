"""The corrected scenario meets the targets with both observers in the loop; the printed paper
does not (E2-E7 evidence)."""

import numpy as np
import pytest

from ftmanip.analysis import metrics, studies
from ftmanip.systems import inprocess
from ftmanip.systems.scenarios import CORRECTED, PAPER
from ftmanip.models.trajectory import Trajectory


@pytest.fixture(scope="module")
def corrected():
    return inprocess.simulate(CORRECTED)


def test_corrected_meets_targets(corrected):
    s = metrics.summarize(corrected)
    assert max(s.tracking_max) <= 1e-3        # target 1e-2 on [8.5, 10]; aim 1e-3
    assert max(s.velocity_max) <= 0.5         # t >= 5
    assert max(s.disturbance_mean) <= 1.0     # t >= 2
    assert s.Ttol is not None and s.Ttol <= 8.5


def test_corrected_respects_limits_and_position_only_feedback(corrected):
    u = np.column_stack([corrected[f"controller.u[{j}]"] for j in (1, 2, 3)])
    p = CORRECTED.controller
    assert (u <= np.array(p.u_upper)).all() and (u >= -np.array(p.u_lower)).all()
    # joints 2 and 3 keep the printed 80/60 N.m and never reach them after the start-up
    t = corrected["time"]
    assert np.abs(u[t > 1.0, 1:]).max() < 60.0


def test_observers_converge_before_the_switch_E7(corrected):
    """By Remark 1 the disturbance observer runs on v_hat, so Ta cannot come before Tc; here
    both come before the switch of (16)."""
    s = metrics.summarize(corrected)
    assert s.Tc <= s.Ta <= CORRECTED.controller.t_switch


def test_paper_as_printed_diverges_E2():
    """With (14) as printed v_hat escapes in finite time: the printed design does not run."""
    with pytest.raises(inprocess.Diverged) as exc:
        inprocess.simulate(PAPER, stop_time=2.0)
    assert 0.1 < exc.value.t < 2.0
    err = np.abs(exc.value.result["controller.v_hat[3]"] - exc.value.result["plant.v[3]"])
    assert err[-1] > 10.0


def test_joint1_needs_more_than_80N_E3():
    umin, umax = studies.joint1_force_range()
    assert umax > 220.0 and umin < -160.0       # printed limits: 80 / 60
    assert CORRECTED.controller.u_upper[0] >= umax and CORRECTED.controller.u_lower[0] >= -umin
    assert CORRECTED.controller.u_upper[0] - umax < 1.0 and CORRECTED.controller.u_lower[0] + umin < 1.0


def test_joint1_with_printed_limits_does_not_track_E3():
    sc = studies.replace_controller(CORRECTED, u_upper=(80.0, 80.0, 80.0), u_lower=(60.0, 60.0, 60.0))
    r = inprocess.simulate(sc, stop_time=3.0)
    assert np.abs(r["plant.x[1]"] - r["trajectory.xd[1]"])[r["time"] > 2.0].max() > 1.0


def test_reference_trajectory_exceeds_stroke_E6():
    t = np.linspace(0, 1, 1001)
    xd1 = np.array([Trajectory().evaluate(ti)[0][0] for ti in t])
    assert xd1.min() < -0.99 and xd1.max() > 0.99       # stroke of joint 1: [0, 0.21] m


def test_step_convergence():
    """The velocity observer's error (max |v_hat - v| for t >= 5 s) falls as h^2 as the step
    halves: the observed order of each halving, log2 e(h) / e(h/2), lies within 0.2 of 2 (the
    super-twisting observer's implicit discretisation, S1; docs/paper-reproduction.md's step study)."""
    import math

    errs = []
    for h in (1e-3, 5e-4, 2.5e-4):
        r = inprocess.simulate(CORRECTED, step=h, output_interval=1e-3)
        errs.append(max(metrics.summarize(r).velocity_max))
    orders = [math.log2(a / b) for a, b in zip(errs, errs[1:])]
    assert all(abs(p - 2.0) < 0.2 for p in orders), orders
