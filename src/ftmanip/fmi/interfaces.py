"""Interfaces that several FMUs share, declared once: FMUs that can replace each other in a
system keep the connector names its connections use."""

from __future__ import annotations

from .variables import joints

CONTROLLER_INPUTS = ("x", "xd", "vd", "ad")


def controller_inputs() -> list:
    """The inputs of a position-feedback trajectory-tracking controller: x, xd, vd, ad [1..3]."""
    return [
        *joints("x", "input", "position", start=0.0, description="measured position of joint {i}"),
        *joints("xd", "input", "position", start=0.0, description="reference position of joint {i}"),
        *joints("vd", "input", "velocity", start=0.0, description="reference velocity of joint {i}"),
        *joints("ad", "input", "acceleration", start=0.0, description="reference acceleration of joint {i}"),
    ]


def controller_outputs(tau: str) -> list:
    """The outputs every controller of ours has: u (saturated, (7)), tau (``tau`` says what it is
    before saturation), and the velocity observer's x_hat, v_hat."""
    return [
        *joints("u", "output", "force", description="saturated command of joint {i}, eq (7), applied from t on"),
        *joints("tau", "output", "force", description=tau),
        *joints("x_hat", "output", "position", description="velocity observer's position estimate, joint {i}"),
        *joints("v_hat", "output", "velocity", description="velocity estimate of joint {i}"),
    ]


def dense(outputs, inputs=CONTROLLER_INPUTS) -> dict:
    """FEEDTHROUGH: every ``outputs[j]`` depends directly on every ``inputs[k]``."""
    return {f"{o}[{j}]": [f"{i}[{k}]" for i in inputs for k in (1, 2, 3)] for o in outputs for j in (1, 2, 3)}
