"""What the position-feedback controller laws share, declared once: the start-up hold (16), the
saturation (7) and the velocity observer with its wiring.

Every law of ours (ftmanip.models.finite_time, ftmanip.models.computed_torque, ftmanip.models.adrc) holds the arm at its
initial position with c_tau of (16) until ``t_switch``, then applies its own law, and saturates the
result with (7); each estimates the velocity from positions only and publishes the estimates
``x_hat``, ``v_hat``.  Their parameter classes declare the shared parameters with the functions
here, so that the names, units, ranges and descriptions are one definition.
"""

from __future__ import annotations

from ftmanip.models.observers import ImplicitSuperTwistingObserver, PaperVelocityObserver, SuperTwistingObserver
from ftmanip.models.kind import Kind, dense, inp, out
from ftmanip.models.parameters import param

__all__ = ["SWITCH_SLACK", "switch_time", "hold_stiffness", "hold_damping", "upper_limit", "lower_limit",
           "holding", "hold_torque", "saturate", "velocity_observer", "ObserverEstimates"]

# 1 ns slack on the switch of (16) for masters whose clock is a float sum
SWITCH_SLACK = 1e-9


# --- the parameters ---------------------------------------------------------------------------
def switch_time(default: float, after: str, symbol: str = ""):
    """``t_switch`` of (16): c_tau before it, the law ``after`` (a phrase) from it on."""
    name = f"switch time {symbol}" if symbol else "switch time"
    return param(default, unit="s", min=0.0, description=f"{name}: c_tau before, {after} after", eq="(16)")


def hold_stiffness(default=(300.0, 20.0, 20.0)):
    """``hold_kp`` of c_tau (16)."""
    return param(default, quantity="stiffness", min=0.0, description="c_tau: stiffness holding the joint at x(0)",
                 eq="(16)")


def hold_damping(default=(60.0, 2.0, 1.0)):
    """``hold_kd`` of c_tau (16)."""
    return param(default, quantity="damping", min=0.0, description="c_tau: damping on v_hat", eq="(16)")


def upper_limit(default):
    """``u_upper`` of (7)."""
    return param(default, quantity="force", min=0.0, description="upper actuator limit", eq="(7)")


def lower_limit(default):
    """``u_lower`` of (7): u >= -u_lower."""
    return param(default, quantity="force", min=0.0, description="lower actuator limit: u >= -u_lower", eq="(7)")


# --- the law pieces --------------------------------------------------------------------------
def holding(t: float, t_switch: float) -> bool:
    """True before the switch of (16): tau = c_tau."""
    return t < t_switch - SWITCH_SLACK


def hold_torque(x_hold, x, v_hat, kp, kd, weight: float) -> list:
    """c_tau of (16): a PD holding each joint at x(0) on the estimated velocity, plus the weight
    on the prismatic joint 1, kp (x(0) - x) - kd v_hat + [G, 0, 0]."""
    return [kp[0] * (x_hold[0] - x[0]) - kd[0] * v_hat[0] + weight, kp[1] * (x_hold[1] - x[1]) - kd[1] * v_hat[1],
            kp[2] * (x_hold[2] - x[2]) - kd[2] * v_hat[2]]


def saturate(tau, u_upper, u_lower) -> list:
    """Actuator saturation, eqs (7)/(17): u = min(max(tau, -u_lower), u_upper) per joint."""
    return [min(max(tau[0], -u_lower[0]), u_upper[0]), min(max(tau[1], -u_lower[1]), u_upper[1]),
            min(max(tau[2], -u_lower[2]), u_upper[2])]


def velocity_observer(p):
    """The velocity observer of a law's parameters ``p``: the paper's (14) when
    ``p.velocity_observer`` is "paper", else the super-twisting observer discretised as
    ``p.discretization`` (implicit: extrapolated with the known command change when
    ``p.second_order_observers``)."""
    if getattr(p, "velocity_observer", None) == "paper":
        return PaperVelocityObserver(p.sigma0, p.sigma2, p.sigma3, p.xi, p.kappa, p.beta0, p.x_hat0, p.v_hat0)
    if p.discretization == "implicit":
        return ImplicitSuperTwistingObserver(p.sto_L, p.x_hat0, p.v_hat0, known_input=p.second_order_observers)
    return SuperTwistingObserver(p.sto_L, p.x_hat0, p.v_hat0)


class ObserverEstimates:
    """The outputs ``x_hat``, ``v_hat`` of a law: its velocity observer's (``self.vobs``)."""

    @property
    def x_hat(self):
        return self.vobs.x_hat

    @property
    def v_hat(self):
        return self.vobs.v_hat


# the interface several controllers share: FMUs that replace each other keep its connector names
CONTROLLER_INPUTS = (
    inp("x", "position", "measured position of joint {i}"),
    inp("xd", "position", "reference position of joint {i}"),
    inp("vd", "velocity", "reference velocity of joint {i}"),
    inp("ad", "acceleration", "reference acceleration of joint {i}"),
)


def controller_outputs(tau: str, lazy: bool = False) -> tuple:
    """u (saturated, (7)), tau (``tau`` says what it is before saturation), the velocity
    observer's x_hat, v_hat; ``lazy``: all but u published only when read."""
    return (
        out("u", "force", "saturated command of joint {i}, eq (7), applied from t on"),
        out("tau", "force", tau, lazy=lazy),
        out("x_hat", "position", "velocity observer's position estimate, joint {i}", lazy=lazy),
        out("v_hat", "velocity", "velocity estimate of joint {i}", lazy=lazy),
    )


def controller_kind(name, description, params, model, outputs) -> Kind:
    """The kind of a controller: :data:`CONTROLLER_INPUTS`, then ``outputs``, each depending on every
    input; stepped at 0.1 ms by default."""
    signals = (*CONTROLLER_INPUTS, *outputs)
    return Kind(name, description, params, model, signals,
                dense([s.name for s in outputs], [s.name for s in CONTROLLER_INPUTS]),
                (0.0, 10.0, 1e-4))
