"""Unit tests of the law pieces the controllers share, ftmanip.models.control."""

from __future__ import annotations

import dataclasses
import math
import random
from types import SimpleNamespace

import pytest

from ftmanip.models import control
from ftmanip.models.computed_torque import COMPUTED_TORQUE_CONTROLLER, ComputedTorqueController, ComputedTorqueParams
from ftmanip.models.finite_time import ControllerParams
from ftmanip.models.kind import Kind
from ftmanip.models.observers import ImplicitSuperTwistingObserver, PaperVelocityObserver, SuperTwistingObserver
from ftmanip.models.parameters import JOINT_UNITS, Parameters, declarations
from ftmanip.models.registry import KINDS

SLACK = control.SWITCH_SLACK


# --- saturate (7) ----------------------------------------------------------------------------
def test_saturate_clips_to_the_limits_per_joint():
    upper, lower = (10.0, 2.0, 3.0), (1.0, 20.0, 3.0)
    assert control.saturate([50.0, 5.0, -7.0], upper, lower) == [10.0, 2.0, -3.0]
    assert control.saturate([-50.0, -25.0, 7.0], upper, lower) == [-1.0, -20.0, 3.0]


def test_saturate_is_the_identity_inside_the_limits():
    upper, lower = (10.0, 2.0, 3.0), (1.0, 20.0, 3.0)
    tau = [0.1234567890123, -19.999999999, 2.9999999999999996]
    out = control.saturate(tau, upper, lower)
    assert out == tau
    assert [t.hex() for t in out] == [t.hex() for t in tau]


def test_saturate_keeps_the_sign_of_zero():
    out = control.saturate([-0.0, 0.0, -0.0], (1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    assert [math.copysign(1.0, v) for v in out] == [-1.0, 1.0, -1.0]


def test_saturate_at_the_limits_exactly():
    upper, lower = (4.0, 5.0, 6.0), (1.0, 2.0, 3.0)
    assert control.saturate([4.0, -2.0, 6.0], upper, lower) == [4.0, -2.0, 6.0]


def test_saturate_agrees_with_a_clip_on_random_values():
    rng = random.Random(3)
    for _ in range(500):
        upper = [rng.uniform(0.0, 50.0) for _ in range(3)]
        lower = [rng.uniform(0.0, 50.0) for _ in range(3)]
        tau = [rng.uniform(-100.0, 100.0) for _ in range(3)]
        out = control.saturate(tau, upper, lower)
        for j in range(3):
            assert -lower[j] <= out[j] <= upper[j]
            if -lower[j] <= tau[j] <= upper[j]:
                assert out[j] == tau[j]
            else:
                assert out[j] == (upper[j] if tau[j] > upper[j] else -lower[j])


def test_saturate_does_not_modify_its_argument():
    tau = [100.0, -100.0, 0.5]
    control.saturate(tau, (1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    assert tau == [100.0, -100.0, 0.5]


# --- holding (16) -------------------------------------------------------------------------------
@pytest.mark.parametrize("t_switch", [0.25, 4.2, 1.0])
def test_holding_boundary_is_t_switch_minus_the_slack(t_switch):
    assert control.holding(0.0, t_switch)
    assert control.holding(t_switch - 10 * SLACK, t_switch)
    assert not control.holding(t_switch - 0.5 * SLACK, t_switch)  # within the slack: switched
    assert not control.holding(t_switch, t_switch)
    assert not control.holding(t_switch + 1e-3, t_switch)


def test_holding_is_monotone_in_t():
    t_switch = 0.25
    ts = [t_switch + d * 1e-10 for d in range(-40, 41)]
    flags = [control.holding(t, t_switch) for t in ts]
    assert flags == sorted(flags, reverse=True)  # True ... True False ... False
    assert True in flags and False in flags


def test_zero_switch_time_never_holds():
    assert not control.holding(0.0, 0.0)
    assert not control.holding(-0.5 * SLACK, 0.0)


@pytest.mark.parametrize("t_switch, h", [(0.25, 1e-4), (4.2, 1e-3), (0.3, 1e-4)])
def test_a_float_sum_clock_switches_at_the_same_step_as_k_times_h(t_switch, h):
    """The slack is there for masters whose clock is a float sum: both clocks switch at step
    round(t_switch / h)."""
    k_switch = round(t_switch / h)
    t_sum = 0.0
    first_sum = first_prod = None
    for k in range(k_switch + 5):
        if first_sum is None and not control.holding(t_sum, t_switch):
            first_sum = k
        if first_prod is None and not control.holding(k * h, t_switch):
            first_prod = k
        t_sum += h
    assert first_sum == first_prod == k_switch


# --- hold_torque (16) ---------------------------------------------------------------------------
def test_hold_torque_is_the_pd_law_by_hand():
    x_hold = [0.5, -1.0, 2.0]
    x = [0.25, -0.5, 2.5]
    v_hat = [1.0, -2.0, 0.5]
    kp = [300.0, 20.0, 10.0]
    kd = [60.0, 2.0, 1.0]
    weight = 98.1
    tau = control.hold_torque(x_hold, x, v_hat, kp, kd, weight)
    expected = [300.0 * 0.25 - 60.0 * 1.0 + 98.1,   # 75 - 60 + G
                20.0 * -0.5 - 2.0 * -2.0,             # -10 + 4
                10.0 * -0.5 - 1.0 * 0.5]              # -5 - 0.5
    assert tau == pytest.approx(expected, rel=0, abs=1e-12)


def test_hold_torque_at_rest_on_the_hold_is_the_weight_on_joint_1_only():
    x = [0.1, 0.2, 0.3]
    tau = control.hold_torque(x, x, [0.0, 0.0, 0.0], (1.0, 2.0, 3.0), (4.0, 5.0, 6.0), 42.0)
    assert tau == [42.0, 0.0, 0.0]


def test_hold_torque_is_linear_in_the_error_and_the_velocity():
    rng = random.Random(5)
    kp, kd = (300.0, 20.0, 20.0), (60.0, 2.0, 1.0)
    for _ in range(50):
        e = [rng.uniform(-1, 1) for _ in range(3)]
        v = [rng.uniform(-1, 1) for _ in range(3)]
        tau = control.hold_torque(e, [0.0] * 3, v, kp, kd, 0.0)
        tau2 = control.hold_torque([2 * q for q in e], [0.0] * 3, [2 * q for q in v], kp, kd, 0.0)
        assert tau2 == pytest.approx([2 * q for q in tau], rel=1e-12, abs=1e-12)
        # restoring: with v = 0 each joint pushes towards x_hold
        t0 = control.hold_torque(e, [0.0] * 3, [0.0] * 3, kp, kd, 0.0)
        assert all(tj * ej >= 0.0 for tj, ej in zip(t0, e))


def test_computed_torque_controller_applies_hold_torque_then_saturate_before_t_switch():
    p = ComputedTorqueParams()
    ctrl = ComputedTorqueController(p)
    x = [0.2, -1.0, 0.5]
    ref = ([0.0, 1.0, 0.5], [8.0, 0.0, 0.0], [0.0, -64.0, -32.0])
    assert control.holding(0.0, p.t_switch)
    u = ctrl.output(0.0, x, *ref)
    expected_tau = control.hold_torque(x, x, ctrl.v_hat, p.hold_kp, p.hold_kd, ctrl.model.weight)
    assert ctrl.tau == expected_tau
    assert u == ctrl.u == control.saturate(expected_tau, p.u_upper, p.u_lower)


# --- velocity_observer, ObserverEstimates -------------------------------------------------------------
def test_velocity_observer_paper():
    p = ControllerParams(velocity_observer="paper", x_hat0=(0.1, 0.2, 0.3), v_hat0=(1.0, 2.0, 3.0))
    obs = control.velocity_observer(p)
    assert isinstance(obs, PaperVelocityObserver)
    assert (obs.sigma0, obs.sigma2, obs.sigma3, obs.xi, obs.kappa, obs.beta0) == \
        (p.sigma0, p.sigma2, p.sigma3, p.xi, p.kappa, p.beta0)
    assert obs.x_hat == [0.1, 0.2, 0.3] and obs.v_hat == [1.0, 2.0, 3.0]


def test_velocity_observer_explicit_super_twisting():
    p = ControllerParams(discretization="explicit", sto_L=(4.0, 9.0, 16.0))
    obs = control.velocity_observer(p)
    assert type(obs) is SuperTwistingObserver
    assert obs.lam1 == [1.5 * 2.0, 1.5 * 3.0, 1.5 * 4.0]
    assert obs.x_hat == list(p.x_hat0) and obs.v_hat == list(p.v_hat0)


@pytest.mark.parametrize("second", [False, True])
def test_velocity_observer_implicit_super_twisting(second):
    p = ControllerParams(discretization="implicit", second_order_observers=second)
    obs = control.velocity_observer(p)
    assert type(obs) is ImplicitSuperTwistingObserver
    assert obs.known_input is second
    assert obs.x_hat == list(p.x_hat0) and obs.v_hat == list(p.v_hat0)


def test_velocity_observer_without_the_choice_is_super_twisting():
    p = SimpleNamespace(discretization="explicit", sto_L=(1.0, 1.0, 1.0), x_hat0=(0.0,) * 3, v_hat0=(0.0,) * 3)
    assert type(control.velocity_observer(p)) is SuperTwistingObserver


def test_velocity_observer_gives_fresh_lists():
    p = ControllerParams()
    a, b = control.velocity_observer(p), control.velocity_observer(p)
    a.x_hat[0] += 1.0
    assert b.x_hat == list(p.x_hat0)


def test_observer_estimates_are_the_observers():
    class Law(control.ObserverEstimates):
        def __init__(self):
            self.vobs = SimpleNamespace(x_hat=[1.0, 2.0, 3.0], v_hat=[4.0, 5.0, 6.0])

    law = Law()
    assert law.x_hat == [1.0, 2.0, 3.0] and law.v_hat == [4.0, 5.0, 6.0]
    law.vobs = SimpleNamespace(x_hat=[7.0], v_hat=[8.0])  # follows the observer it has now
    assert law.x_hat == [7.0] and law.v_hat == [8.0]


# --- the interface -------------------------------------------------------------------------
@pytest.mark.parametrize("lazy", [False, True])
def test_controller_outputs(lazy):
    outs = control.controller_outputs("what tau is", lazy=lazy)
    assert [s.name for s in outs] == ["u", "tau", "x_hat", "v_hat"]
    assert all(s.causality == "output" and s.size == 3 for s in outs)
    assert not outs[0].lazy
    assert all(s.lazy is lazy for s in outs[1:])
    assert outs[1].description == "what tau is"
    assert [s.quantity for s in outs] == ["force", "force", "position", "velocity"]


def test_controller_kind_inputs_then_outputs_all_dense():
    extra = control.controller_outputs("t")
    k = control.controller_kind("Law", "a law", ControllerParams, object, extra)
    assert isinstance(k, Kind)
    assert [s.name for s in k.inputs] == ["x", "xd", "vd", "ad"]
    assert k.connectors == (*control.CONTROLLER_INPUTS, *extra)
    assert k.direct() == {s.name: ("x", "xd", "vd", "ad") for s in extra}
    assert k.state_outputs() == ()
    assert k.default_experiment[2] == pytest.approx(1e-4)


def test_the_registered_controllers_share_the_interface():
    """FMUs that replace each other keep the connector names: every controller kind of the
    registry has the shared inputs and at least u, tau, x_hat, v_hat."""
    controllers = [k for k in KINDS.values() if k.inputs == control.CONTROLLER_INPUTS]
    assert COMPUTED_TORQUE_CONTROLLER in controllers and len(controllers) >= 3
    for k in controllers:
        assert [s.name for s in k.outputs][:4] == ["u", "tau", "x_hat", "v_hat"]


# --- the parameter declarations ---------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class _LawParams(Parameters):
    t_switch: float = control.switch_time(0.5, "the law", symbol="Tc")
    hold_kp: tuple = control.hold_stiffness()
    hold_kd: tuple = control.hold_damping()
    u_upper: tuple = control.upper_limit((10.0, 20.0, 30.0))
    u_lower: tuple = control.lower_limit((1.0, 2.0, 3.0))


def test_shared_parameters_declare_units_ranges_and_equations():
    decl = {d.name: d for d in declarations(_LawParams)}
    assert decl["t_switch"].unit == "s" and decl["t_switch"].min == 0.0
    assert "switch time Tc" in decl["t_switch"].description and "the law after" in decl["t_switch"].description
    assert "(16)" in decl["t_switch"].description
    for name, q, eq in (("hold_kp", "stiffness", "(16)"), ("hold_kd", "damping", "(16)"),
                        ("u_upper", "force", "(7)"), ("u_lower", "force", "(7)")):
        for j in (1, 2, 3):
            d = decl[f"{name}[{j}]"]
            assert d.unit == JOINT_UNITS[q][j - 1]
            assert d.min == 0.0
            assert eq in d.description
    assert [decl[f"u_upper[{j}]"].start for j in (1, 2, 3)] == [10.0, 20.0, 30.0]


@pytest.mark.parametrize("field, value", [("t_switch", -1.0), ("hold_kp", (1.0, -1.0, 1.0)),
                                          ("hold_kd", (-0.1, 0.0, 0.0)), ("u_lower", (0.0, 0.0, -2.0))])
def test_shared_parameters_refuse_negative_values(field, value):
    with pytest.raises(ValueError, match=rf"{field}(\[\d\])? = .* is out of range: must be >= 0"):
        _LawParams(**{field: value})
