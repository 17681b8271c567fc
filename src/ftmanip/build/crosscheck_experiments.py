"""The FMI Cross-Check experiment of every FMU: the run that ``ftmanip export-cross-check``
records (``fmus/<Name>/<Name>_ref.csv`` and ``_in.csv``) and the reason for each choice, written
into the ReadMe."""

from __future__ import annotations

from dataclasses import dataclass

from ftmanip.core import names
from ftmanip.systems.signals import SIGNALS as S  # the closed loop's signals (the cross-check inputs' sources)


def vec(name: str, source: str | None = None) -> dict:
    """{name[j]: source[j]} for j = 1..3 (source None: the input is held at zero)."""
    return {names.element(name, j): (None if source is None else names.element(source, j)) for j in names.JOINTS}


@dataclass(frozen=True)
class CrossCheck:
    """The FMI Cross-Check experiment of one FMU (ftmanip.build.crosscheck writes it).

    Attributes
    ----------
    stop, step : float
        StopTime and StepSize (the communication step) of ``_ref.opt``; StartTime is 0.
    columns : tuple of str
        The variables of ``_ref.csv`` (the rules recommend at most 10).
    source : str or None
        The system of ``ftmanip.systems.catalogue`` whose closed loop the inputs are recorded from; None for
        an FMU whose inputs stay at zero.
    inputs : dict
        {FMU input: recorded column of that loop, or None for zero}; empty for an FMU without inputs.
    input_interval : float
        Spacing of the rows of ``_in.csv`` (a multiple of the closed loop's step).
    why : str
        The reason for the choices, written into the ReadMe.
    ref_rows : int
        Rows of ``_ref.csv`` (evenly spaced, both ends included).
    """

    stop: float
    step: float
    columns: tuple
    source: str | None = None
    inputs: dict | None = None
    input_interval: float | None = None
    why: str = ""
    ref_rows: int = 501

    rel_tol = 1e-6          # required by the rules; the FMUs step with fixed RK4 / sampled laws

    @property
    def ref_every(self) -> int:
        """Communication points per reference row."""
        n = round(self.stop / self.step)
        if n % (self.ref_rows - 1):
            raise ValueError(f"stop / step = {n} is not a multiple of ref_rows - 1 = {self.ref_rows - 1}")
        return n // (self.ref_rows - 1)

    @property
    def ref_interval(self) -> float:
        return self.stop / (self.ref_rows - 1)


CONTROLLER_INPUTS = {**vec("x", S.x), **vec("xd", S.xd), **vec("vd", S.vd),
            **vec("ad", S.ad)}

# {FMU: its experiment}, in build order
EXPERIMENTS = {
    "Manipulator3DOF": CrossCheck(
        1.0, 1e-3, (*vec("x"), *vec("v"), *vec("tau_d"), "energy"), "corrected",
        {**vec("u", S.u), **vec("tau_ext")}, 1e-3,
        "The command u of the corrected closed loop (ftmanip run), one row per 1 ms step: an importer "
        "stepping at StepSize sets exactly the values the controller applied, so the arm follows the closed "
        "loop's trajectory (to 1e-13) instead of falling freely.  1 s: the start-up hold, the observers' "
        "convergence and the first tracking transient."),
    "FiniteTimeController": CrossCheck(
        1.0, 1e-3, (*vec("u"), *vec("v_hat"), *vec("taud_hat")), "corrected", CONTROLLER_INPUTS, 1e-3,
        "Inputs x, xd, vd, ad of the corrected closed loop at each of its 1 ms samples, stepped at that "
        "step (the controller's sample period).  The FMU runs with its default parameters (the rules set none): t_switch = 4.2 s as in the "
        "paper, so this 1 s is the start-up law (16) with saturation and both observers; the law (11)-(12) "
        "is in ClosedLoop's experiment (1 s like the other components: past 4.2 s the input file would need "
        "a coarser grid).  Reference: the "
        "command and the observers' estimates (v_hat, taud_hat of the paper's Figs. 3 and 4), 9 variables."),
    "ReferenceTrajectory": CrossCheck(
        10.0, 1e-2, (*vec("xd"), *vec("vd"), *vec("ad")),
        why="A function of time only: any step gives the same values; the DefaultExperiment's 10 s in 10 ms "
            "steps, one per point of the band."),
    "ComputedTorqueController": CrossCheck(
        1.0, 1e-3, ("u[1]", *vec("x_hat"), *vec("v_hat")), "baseline", CONTROLLER_INPUTS, 1e-3,
        "As for FiniteTimeController, recorded from the baseline closed loop (Manipulator_baseline), whose "
        "parameters are this FMU's defaults (t_switch = 0.25 s: the PD law from then on).  Reference: the "
        "command of joint 1 and the observer's estimates, 7 variables, at every communication point (1001 rows).  "
        "With the tuned gains (omega_n = 300 rad/s on joints 2 and 3) u[2] and u[3] cross their whole range (7) "
        "within one step after the switch (16), a jump that the older band check of fmpy.util.validate_result "
        "counts as an outlier at any resolution of the reference, so they are left out; the estimates carry the "
        "loop's behaviour.", ref_rows=1001),
    "Encoder": CrossCheck(
        1.0, 1e-3, tuple(vec("y")), "encoder", vec("x", S.x), 1e-3,
        "The joint positions of the encoder closed loop (Manipulator_encoder) every 1 ms, stepped at 1 ms.  "
        "With its default parameters the encoder is ideal (no quantization, noise or delay; the rules set no "
        "parameters), so y is x at each step: this checks the sampling and the direct feedthrough."),
    "ComputedTorquePIDController": CrossCheck(
        1.0, 1e-3, ("u[1]", *vec("x_hat"), *vec("v_hat")), "pid", CONTROLLER_INPUTS, 1e-3,
        "As for ComputedTorqueController, recorded from the PID closed loop (Manipulator_pid), with the same "
        "7 variables for the same reason, at every communication point (1001 rows).", ref_rows=1001),
    "ADRCController": CrossCheck(
        1.0, 1e-3, (*vec("u"), *vec("v_hat"), *vec("taud_hat")), "adrc", CONTROLLER_INPUTS, 1e-3,
        "As for ComputedTorqueController, recorded from the ADRC closed loop (Manipulator_adrc).  Reference: the "
        "command, the extended state observer's velocity and disturbance estimates, 9 variables, at every "
        "communication point (1001 rows), as for ComputedTorqueController.", ref_rows=1001),
    "Actuator": CrossCheck(
        1.0, 1e-3, tuple(vec("tau")), "actuator", vec("u", S.u), 1e-3,
        "The command u of the actuator closed loop (Manipulator_actuator) every 1 ms, stepped at 1 ms.  "
        "With its default parameters the actuator is ideal (T_a = 0, no rate limit, infinite limits), so tau "
        "is u at each step: this checks the sampling and the direct feedthrough."),
    "ClosedLoop": CrossCheck(
        10.0, 1e-2, (*vec(S.x), *vec(S.u), *vec(S.taud_hat)), None,
        vec(S.tau_ext), None,
        "The DefaultExperiment (the corrected scenario, 10 s, outputs every 10 ms; the FMU steps at 1 ms "
        "inside, so any communication step that is a multiple of 1 ms gives the same result).  No external "
        "torque: the input file holds plant.tau_ext at zero (FMPy's cross-check skips an FMU with inputs and "
        "no input file).  Reference: the positions, the commands and the disturbance estimate, 9 of the 40 "
        "outputs, at every communication point (1001 rows): with every other one, 0.3 % of taud_hat[3]'s "
        "samples fell outside the band of fmpy.util.validate_result (the older check FMPy's cross-check "
        "runner uses) during the observers' start-up.", ref_rows=1001),
}


def derived(kind, system) -> CrossCheck:
    """The experiment of a component that declares none in :data:`EXPERIMENTS`: 1 s at 1 ms, its
    inputs recorded every 1 ms from ``system`` (a system that uses it), the outputs that
    ``system`` connects (else every output that is not lazy) as the reference."""
    comp = next(c for c in system.components if c.kind.name == kind.name)
    sources = {(b, bv): f"{a}.{av}" for a, av, b, bv in system.connections}
    inputs = {e: sources.get((comp.name, e)) for s in kind.inputs for e in names.elements(s.name, s.size)}
    read = {av for a, av, _, _ in system.connections if a == comp.name}
    outputs = [e for s in kind.outputs for e in names.elements(s.name, s.size)]
    columns = [e for e in outputs if e in read] or [e for s in kind.outputs if not s.lazy
                                                   for e in names.elements(s.name, s.size)]
    short = system.name.removeprefix("Manipulator_")
    why = (f"Derived from {system.name}: its recorded inputs every 1 ms, stepped at 1 ms, with the "
           "default parameters; reference: the outputs the system connects.")
    if not inputs:
        return CrossCheck(1.0, 1e-3, tuple(columns[:10]), why=why)
    return CrossCheck(1.0, 1e-3, tuple(columns[:10]), short, inputs, 1e-3, why)
