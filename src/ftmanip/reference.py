"""Reference closed-loop simulation of a system of ftmanip.systems in one process, with no FMI in
between.

At every t_k = k h: the controller reads x(t_k) and the reference at t_k and returns u_k
(:meth:`FiniteTimeController.output`); the plant is integrated over [t_k, t_k + h] with u_k held;
the controller's states advance by h.  This is exactly the order the co-simulation master uses
(Gauss-Seidel, controller first), so both agree to rounding.
"""

from __future__ import annotations

import math

from .adrc import ADRCController
from .baseline import ComputedTorqueController, ComputedTorquePIDController
from .controller import FiniteTimeController
from .dynamics import ManipulatorModel
from .encoder import Encoder
from .plant import Plant
from .progress import Progress
from .results import Recorder
from .scenarios import Scenario
from .systems import SystemDescription, closed_loop
from .trajectory import Trajectory
from .validation import check_recording, positive, sampling


class Diverged(ArithmeticError):
    """The closed loop left the floating-point range; ``result`` holds the rows up to then."""

    def __init__(self, t: float, cause: str, result):
        super().__init__(f"the closed loop diverged at t = {t:.6g} s ({cause}); results up to then kept")
        self.t = t
        self.result = result


# the Python model of each FMU the loop knows, and (for controllers) the outputs it records
CONTROLLERS = {
    "FiniteTimeController": (FiniteTimeController, ("u", "tau", "x_hat", "v_hat", "taud_hat", "s", "omega")),
    "ComputedTorqueController": (ComputedTorqueController, ("u", "tau", "x_hat", "v_hat")),
    "ComputedTorquePIDController": (ComputedTorquePIDController, ("u", "tau", "x_hat", "v_hat")),
    "ADRCController": (ADRCController, ("u", "tau", "x_hat", "v_hat", "taud_hat")),
}
PLANT_OUTPUTS = ("x", "v", "tau_d")
TRAJECTORY_OUTPUTS = ("xd", "vd", "ad")
SENSOR_OUTPUTS = ("y",)


def _system(system) -> SystemDescription:
    return closed_loop(system) if isinstance(system, Scenario) else system


def signals(system) -> tuple:
    """(component, vector output) recorded by :func:`simulate` for ``system`` (a SystemDescription or
    a Scenario), in component order; each is a 3-vector, columns ``component.variable[j]``."""
    system = _system(system)
    out = []
    for c in system.components:
        if c.fmu == "Manipulator3DOF":
            out += [(c.name, v) for v in PLANT_OUTPUTS]
        elif c.fmu == "ReferenceTrajectory":
            out += [(c.name, v) for v in TRAJECTORY_OUTPUTS]
        elif c.fmu == "Encoder":
            out += [(c.name, v) for v in SENSOR_OUTPUTS]
        elif c.fmu in CONTROLLERS:
            out += [(c.name, v) for v in CONTROLLERS[c.fmu][1]]
        else:
            raise ValueError(f"component {c.name!r}: the reference loop has no model of {c.fmu}")
    return tuple(out)


def columns(system) -> tuple:
    return tuple(f"{c}.{v}[{j}]" for c, v in signals(system) for j in (1, 2, 3))


def simulate(system, stop_time: float | None = None, step: float | None = None,
             output_interval: float | None = None, progress: bool = False, c32_as_printed: bool = False,
             algorithm: str = "gauss-seidel"):
    """Run the closed loop of ``system`` (a ftmanip.systems.SystemDescription, or a Scenario for
    its closed loop with the finite-time controller); returns a structured array with ``time``
    and :func:`columns`.

    The components are the system's: the plant, the trajectory, the controller (finite-time or
    computed torque) and, if the system has one, the encoder between plant.x and controller.x.
    ``c32_as_printed``: E1's printed sign of C[3,2] in the plant and the controller's model.
    ``algorithm="jacobi"`` reproduces a Jacobi master: the plant gets the command the controller
    computed from the previous step's inputs (the FMU start values, zero, at t = 0).
    Raises :class:`Diverged` (carrying the rows so far) if a state becomes non-finite."""
    system = _system(system)
    comps = {c.fmu: c for c in system.components}
    law = next((c for c in system.components if c.fmu in CONTROLLERS), None)
    if "Manipulator3DOF" not in comps or "ReferenceTrajectory" not in comps or law is None:
        raise ValueError(f"{system.name}: the reference loop needs a plant, a trajectory and a controller")
    stop_time = system.stop_time if stop_time is None else positive("stop_time", stop_time)
    h = system.step if step is None else positive("step", step)
    n_steps, every = sampling(stop_time, h, output_interval)
    cols = columns(system)
    check_recording(n_steps // every + 1, len(cols))
    plant = Plant(comps["Manipulator3DOF"].params, c32_as_printed=c32_as_printed)
    ctrl = CONTROLLERS[law.fmu][0](law.params)
    if c32_as_printed:  # E1 as printed in the controller's internal model too
        ctrl.model = ManipulatorModel(law.params.manipulator, c32_as_printed=True)
    ctrl_outputs = CONTROLLERS[law.fmu][1]
    traj = Trajectory(comps["ReferenceTrajectory"].params)
    sensor = Encoder(comps["Encoder"].params) if "Encoder" in comps else None
    order = [c.fmu for c in system.components]
    rec = Recorder(n_steps // every + 1, cols)
    bar = Progress(stop_time, enabled=progress)
    zero = (0.0, 0.0, 0.0)
    jacobi = algorithm == "jacobi"
    if algorithm not in ("gauss-seidel", "jacobi"):
        raise ValueError(f"algorithm = {algorithm!r} is not allowed: must be 'gauss-seidel' or 'jacobi'")
    held = [zero, zero, zero, zero]  # the controller's inputs as last set (Jacobi)
    t = 0.0
    try:
        for k in range(n_steps + 1):
            t = k * h
            # an FMU knows t_k as t_{k-1} + h (the end of its last doStep), not k h: use the
            # same float so that the co-simulation reproduces this loop bit for bit
            tf = t if k == 0 else (k - 1) * h + h
            x = plant.y[0:3]
            xm = x if sensor is None else sensor.output(x)
            xd, vd, ad = traj.evaluate(tf)
            u = ctrl.output(tf, *held) if jacobi else ctrl.output(tf, xm, xd, vd, ad)
            if k % every == 0:
                parts = {"Manipulator3DOF": x + plant.y[3:6] + plant.tau_d(tf), "ReferenceTrajectory": xd + vd + ad,
                         "Encoder": xm, law.fmu: [q for name in ctrl_outputs for q in getattr(ctrl, name)]}
                rec.record(t, [q for fmu in order for q in parts[fmu]])
                bar(t)
            if k == n_steps:
                break
            if jacobi:
                held = [xm, xd, vd, ad]
                u = list(u)
                ctrl.output(tf, xm, xd, vd, ad)  # what the controller steps with
            plant.step(t, h, u, zero)
            ctrl.advance(h)
            if sensor is not None:
                sensor.advance(h)
            if not math.isfinite(sum(plant.y)):
                raise FloatingPointError("the plant state became non-finite")
    except (ArithmeticError, ValueError) as exc:  # OverflowError, FloatingPointError, math domain
        raise Diverged(t, f"{type(exc).__name__}: {exc}", rec.result()) from None
    finally:
        bar.close()
    return rec.result()
