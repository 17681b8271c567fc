"""The component kinds, each declared once: what an FMU of ours is, independent of the FMI version.

A :class:`Kind` names the FMU, its parameter class and model class, its input and output
:class:`Signal` s (vectors with a size and a quantity or unit, never expanded here), their direct
feedthrough, the default experiment and the FMI Cross-Check experiment.  Everything else derives
from it: the FMU's variables, ``setup`` and ``step`` and its modelDescription (ftmanip.fmi.kind_slave
for FMI 2.0, which expands ``x`` of size 3 into ``x[1]``, ``x[2]``, ``x[3]``), its readme table
(from that modelDescription), its cross-check entry (ftmanip.build.crosscheck) and the in-process loop
(ftmanip.systems.inprocess).  Each ``fmus/<Name>/<Name>.py`` names its kind and nothing else.

Every model class follows :class:`Model`.  Adding a kind is a law module, a folder under ``fmus/``
and one entry in :data:`KINDS`; using it in a system is one line in ftmanip.systems.catalogue.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from operator import attrgetter
from typing import Any, Dict, Optional, Protocol, Tuple

from ftmanip.models.actuator import Actuator, ActuatorParams
from ftmanip.models.adrc import ADRCController, ADRCParams
from ftmanip.models.computed_torque import ComputedTorqueController, ComputedTorqueParams, ComputedTorquePIDController, ComputedTorquePIDParams
from ftmanip.models.finite_time import ControllerParams, FiniteTimeController
from ftmanip.models.encoder import Encoder, EncoderParams
from ftmanip.models.parameters import JOINT_UNITS
from ftmanip.models.plant import Plant, PlantParams
from ftmanip.systems.signals import SIGNALS as S  # the closed loop's signals (the cross-check inputs' sources)
from ftmanip.models.trajectory import Trajectory, TrajectoryParams

__all__ = ["Model", "Signal", "Dependency", "CrossCheck", "Kind", "KINDS", "get", "inp", "out"]


class Model(Protocol):
    """The protocol every model class of a kind follows (the laws, the plant, the sensors).

    A model is built from its parameter set, ``Model(params)``.  Per communication step t_k:

    1. :meth:`output` samples the inputs at t_k; afterwards every output of the kind is the
       model attribute of the same name (``Signal.attr``; ``Signal.offset``: a part of it).  It does not change the state: it may be
       called again at the same t_k with other inputs (a master iterating, an importer setting an
       input twice) and the last call counts.
    2. :meth:`advance` commits the sample and moves the state from t_k (the master's: a plant
       integrates from it) to t_k + h with the inputs held.  Afterwards the outputs that depend
       on no input (the state outputs, e.g. the plant's x) are those of t_k + h; the others wait
       for the next :meth:`output`.  A model without inputs needs no :meth:`output` before it.

    :meth:`get_state` returns every evolving state as JSON-able fresh objects (floats round-trip
    exactly through repr); :meth:`set_state` restores it bit for bit (a sample taken before it is
    dropped).
    """

    def output(self, t: float, *inputs) -> Any:
        """Sample the inputs (each a list of the signal's values, in the kind's input order) at t."""

    def advance(self, h: float, t: float | None = None) -> None:
        """Commit the sample and move from t (default: the sample's) to t + h, inputs held."""

    def get_state(self) -> dict:
        """Every evolving state, JSON-serialisable."""

    def set_state(self, state: dict) -> None:
        """Restore a :meth:`get_state`."""


@dataclass(frozen=True)
class Signal:
    """One input or output of a kind: a vector of ``size`` values (a scalar when ``size`` is 0).

    Attributes
    ----------
    name : str
        The connector name (a system connects ``component.name``); the FMI 2.0 edition names the
        elements ``name[1]`` .. ``name[size]``.
    causality : str
        ``input`` or ``output``.
    quantity : str, optional
        A key of ftmanip.models.parameters.JOINT_UNITS: the elements get the units of the three joints.
    unit : str, optional
        The unit of every element (when there is no ``quantity``).
    description : str
        May contain ``{i}``, the 1-based element index.
    start : float or tuple, optional
        Start value (inputs default to 0).
    lazy : bool
        An output a master reads only when recording (diagnostics): published when read.
    attr : str, optional
        The model's attribute holding it (default ``name``).
    offset : int, optional
        The signal is a view: elements ``offset`` .. ``offset + size - 1`` of the longer vector
        ``attr`` (outputs held together, published as one slice when their value references
        are consecutive too).
    """

    name: str
    causality: str
    quantity: Optional[str] = None
    unit: Optional[str] = None
    description: str = ""
    size: int = 3
    start: Any = None
    lazy: bool = False
    attr: Optional[str] = None
    offset: Optional[int] = None

    def __post_init__(self):
        if self.causality not in ("input", "output"):
            raise ValueError(f"signal {self.name}: causality {self.causality!r} must be input or output")
        if self.quantity is not None and self.quantity not in JOINT_UNITS:
            raise ValueError(f"signal {self.name}: quantity {self.quantity!r} is not one of {', '.join(JOINT_UNITS)}")

    @property
    def units(self) -> tuple:
        """The unit of each element (one for a scalar)."""
        n = max(self.size, 1)
        if self.quantity is not None:
            return tuple(JOINT_UNITS[self.quantity][:n])
        return (self.unit,) * n

    @property
    def attribute(self) -> str:
        return self.attr or self.name

    def reader(self):
        """model -> the signal's value (a list, or a float for a scalar)."""
        get = attrgetter(self.attribute)
        if self.offset is None:
            return get
        a, b = self.offset, self.offset + max(self.size, 1)
        return (lambda m: get(m)[a]) if self.size == 0 else (lambda m: get(m)[a:b])


def inp(name: str, quantity: str | None = None, description: str = "", **kw) -> Signal:
    """An input signal (start 0 unless given)."""
    kw.setdefault("start", 0.0)
    return Signal(name, "input", quantity, description=description, **kw)


def out(name: str, quantity: str | None = None, description: str = "", **kw) -> Signal:
    """An output signal."""
    return Signal(name, "output", quantity, description=description, **kw)


@dataclass(frozen=True)
class Dependency:
    """Direct feedthrough: ``output`` depends at the same instant on ``inputs``; ``elementwise``:
    element j on element j of each input only, else every element on every element."""

    output: str
    inputs: Tuple[str, ...]
    elementwise: bool = False


def _vec(name: str, source: str | None = None) -> dict:
    """{name[j]: source[j]} for j = 1..3 (source None: the input is held at zero)."""
    return {f"{name}[{j}]": (None if source is None else f"{source}[{j}]") for j in (1, 2, 3)}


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


@dataclass(frozen=True)
class Kind:
    """A component kind: everything an FMU of it is, declared once.

    Attributes
    ----------
    name : str
        The FMU's name (model identifier, folder ``fmus/<name>``).
    description : str
        The modelDescription's description (and the readme's subject).
    params : type
        The parameter class (ftmanip.models.parameters.Parameters); its fields are the FMU's parameters.
    model : type
        The model class, following :class:`Model`; built as ``model(params)``.
    signals : tuple of Signal
        Inputs and outputs in declaration order (the FMI 2.0 value references follow it).
    feedthrough : tuple of Dependency
        The direct dependencies; an output not listed depends on no input.
    default_experiment : (start, stop, step)
    crosscheck : CrossCheck, optional
        The cross-check experiment (fmus/<name>/<name>_ref.csv and _in.csv).
    summary : str
        What its outputs are, in a few words, for the README's table of the FMUs (a readme fact).
    author : str
    """

    name: str
    description: str
    params: type
    model: type
    signals: Tuple[Signal, ...]
    feedthrough: Tuple[Dependency, ...] = ()
    default_experiment: Tuple[float, float, float] = (0.0, 10.0, 1e-3)
    crosscheck: Optional[CrossCheck] = None
    summary: str = ""
    author: str = "ftmanip"
    _index: Dict[str, Signal] = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        index = {s.name: s for s in self.signals}
        if len(index) != len(self.signals):
            raise ValueError(f"kind {self.name}: duplicate signal names")
        for d in self.feedthrough:
            if d.output not in index or index[d.output].causality != "output":
                raise ValueError(f"kind {self.name}: feedthrough of {d.output!r}, which is not an output")
            bad = [i for i in d.inputs if i not in index or index[i].causality != "input"]
            if bad:
                raise ValueError(f"kind {self.name}: {d.output} depends on {', '.join(bad)}, not inputs")
        object.__setattr__(self, "_index", index)

    @property
    def inputs(self) -> Tuple[Signal, ...]:
        return tuple(s for s in self.signals if s.causality == "input")

    @property
    def outputs(self) -> Tuple[Signal, ...]:
        return tuple(s for s in self.signals if s.causality == "output")

    def signal(self, name: str) -> Signal:
        return self._index[name]

    def direct(self) -> Dict[str, Tuple[str, ...]]:
        """{output: the inputs it depends on directly}, outputs with none left out."""
        return {d.output: d.inputs for d in self.feedthrough}

    def state_outputs(self) -> Tuple[Signal, ...]:
        """The outputs that depend on no input and are published every step (not lazy)."""
        direct = self.direct()
        return tuple(s for s in self.outputs if s.name not in direct and not s.lazy)


def dense(outputs, inputs) -> tuple:
    """Every element of each of ``outputs`` depends on every element of ``inputs``."""
    return tuple(Dependency(o, tuple(inputs)) for o in outputs)


# ------------------------------------------------------------------------------ the kinds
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


def _controller(name, description, params, model, outputs, crosscheck):
    signals = (*CONTROLLER_INPUTS, *outputs)
    return Kind(name, description, params, model, signals,
                dense([s.name for s in outputs], [s.name for s in CONTROLLER_INPUTS]),
                (0.0, 10.0, 1e-4), crosscheck)


_CTRL_IN = {**_vec("x", S.x), **_vec("xd", S.xd), **_vec("vd", S.vd),
            **_vec("ad", S.ad)}

PLANT = Kind(
    "Manipulator3DOF",
    "3-DOF P-R-R manipulator (Chen et al., IEEE Access 2018, eqs (1)-(6)) with the disturbance "
    "tau_d = (dist_offset + dist_amp sin(dist_freq t)) [1,1,1] + dist_pos_gain x + tau_ext",
    PlantParams, Plant,
    (inp("u", "force", "joint {i} actuator force/torque (held over the step)"),
     inp("tau_ext", "force", "extra external disturbance on joint {i}"),
     out("x", "position", "joint {i} position", attr="y", offset=0),
     out("v", "velocity", "joint {i} velocity", attr="y", offset=3),
     out("tau_d", "force", "total disturbance acting on joint {i} (model + tau_ext)", attr="disturbance"),
     # computed with tau_d only when read (recording), not every step
     out("energy", unit="J", size=0, description="mechanical energy 0.5 v'M(x)v + (m1+m2+m3) g x1", lazy=True,
         attr="mechanical_energy")),
    (Dependency("tau_d", ("tau_ext",), elementwise=True),),
    (0.0, 10.0, 1e-3),
    CrossCheck(
        1.0, 1e-3, (*_vec("x"), *_vec("v"), *_vec("tau_d"), "energy"), "corrected",
        {**_vec("u", S.u), **_vec("tau_ext")}, 1e-3,
        "The command u of the corrected closed loop (ftmanip run), one row per 1 ms step: an importer "
        "stepping at StepSize sets exactly the values the controller applied, so the arm follows the closed "
        "loop's trajectory (to 1e-13) instead of falling freely.  1 s: the start-up hold, the observers' "
        "convergence and the first tracking transient."),
)

FINITE_TIME_CONTROLLER = _controller(
    "FiniteTimeController",
    "Finite-time sliding-mode trajectory tracking controller with finite-time disturbance and "
    "velocity observers (Chen et al., IEEE Access 2018, eqs (7), (9), (11)-(16)); position feedback only",
    ControllerParams, FiniteTimeController,
    # only u is connected; the diagnostics are published when read (recording), not every step
    (*controller_outputs("command of joint {i} before saturation, (12) or c_tau of (16)", lazy=True),
     out("taud_hat", "force", "filtered disturbance estimate of joint {i}", lazy=True),
     out("s", "none", "sliding variable s = w + Phi + tau_s of (11)/(22), joint {i} "
         "(no unit: as printed it adds w, a velocity, to tau_s, an acceleration)", lazy=True),
     out("omega", "velocity", "disturbance-observer variable w = z - e_v of (9), joint {i}", lazy=True)),
    CrossCheck(
        1.0, 1e-3, (*_vec("u"), *_vec("v_hat"), *_vec("taud_hat")), "corrected", _CTRL_IN, 1e-3,
        "Inputs x, xd, vd, ad of the corrected closed loop at each of its 1 ms samples, stepped at that "
        "step (the controller's sample period).  The FMU runs with its default parameters (the rules set none): t_switch = 4.2 s as in the "
        "paper, so this 1 s is the start-up law (16) with saturation and both observers; the law (11)-(12) "
        "is in ClosedLoop's experiment (1 s like the other components: past 4.2 s the input file would need "
        "a coarser grid).  Reference: the "
        "command and the observers' estimates (v_hat, taud_hat of the paper's Figs. 3 and 4), 9 variables."),
)

COMPUTED_TORQUE_CONTROLLER = _controller(
    "ComputedTorqueController",
    "Computed-torque PD trajectory tracking controller with a super-twisting velocity observer "
    "(the baseline of Chen et al., IEEE Access 2018); position feedback only",
    ComputedTorqueParams, ComputedTorqueController,
    controller_outputs("computed torque of joint {i} before saturation (c_tau of (16) before t_switch)"),
    CrossCheck(
        1.0, 1e-3, ("u[1]", *_vec("x_hat"), *_vec("v_hat")), "baseline", _CTRL_IN, 1e-3,
        "As for FiniteTimeController, recorded from the baseline closed loop (Manipulator_baseline), whose "
        "parameters are this FMU's defaults (t_switch = 0.25 s: the PD law from then on).  Reference: the "
        "command of joint 1 and the observer's estimates, 7 variables, at every communication point (1001 rows).  "
        "With the tuned gains (omega_n = 300 rad/s on joints 2 and 3) u[2] and u[3] cross their whole range (7) "
        "within one step after the switch (16), a jump that the older band check of fmpy.util.validate_result "
        "counts as an outlier at any resolution of the reference, so they are left out; the estimates carry the "
        "loop's behaviour.", ref_rows=1001),
)

COMPUTED_TORQUE_PID_CONTROLLER = _controller(
    "ComputedTorquePIDController",
    "Computed-torque PID trajectory tracking controller with conditional-integration anti-windup and "
    "a super-twisting velocity observer (a baseline for Chen et al., IEEE Access 2018); position feedback only",
    ComputedTorquePIDParams, ComputedTorquePIDController,
    controller_outputs("computed torque of joint {i} before saturation (c_tau of (16) before t_switch)"),
    CrossCheck(
        1.0, 1e-3, ("u[1]", *_vec("x_hat"), *_vec("v_hat")), "pid", _CTRL_IN, 1e-3,
        "As for ComputedTorqueController, recorded from the PID closed loop (Manipulator_pid), with the same "
        "7 variables for the same reason, at every communication point (1001 rows).", ref_rows=1001),
)

ADRC_CONTROLLER = _controller(
    "ADRCController",
    "Active disturbance rejection controller (linear extended state observer, Gao's bandwidth "
    "parametrisation) on the computed-torque model (a baseline for Chen et al., IEEE Access 2018); "
    "position feedback only",
    ADRCParams, ADRCController,
    (*controller_outputs("command of joint {i} before saturation, M(x) (a - z3) + G(x) or c_tau of (16)"),
     out("taud_hat", "force", "extended state observer's estimate -M(x) z3 of the torque the model leaves "
         "out, joint {i}")),
    CrossCheck(
        1.0, 1e-3, (*_vec("u"), *_vec("v_hat"), *_vec("taud_hat")), "adrc", _CTRL_IN, 1e-3,
        "As for ComputedTorqueController, recorded from the ADRC closed loop (Manipulator_adrc).  Reference: the "
        "command, the extended state observer's velocity and disturbance estimates, 9 variables, at every "
        "communication point (1001 rows), as for ComputedTorqueController.", ref_rows=1001),
)

ENCODER = Kind(
    "Encoder",
    "Joint position encoder: quantization per joint, additive Gaussian noise with a seed, "
    "a delay of whole samples (the sensor of a position-feedback controller)",
    EncoderParams, Encoder,
    (inp("x", "position", "true position of joint {i}"),
     out("y", "position", "measured position of joint {i}")),
    (Dependency("y", ("x",), elementwise=True),),
    (0.0, 10.0, 1e-4),
    CrossCheck(
        1.0, 1e-3, tuple(_vec("y")), "encoder", _vec("x", S.x), 1e-3,
        "The joint positions of the encoder closed loop (Manipulator_encoder) every 1 ms, stepped at 1 ms.  "
        "With its default parameters the encoder is ideal (no quantization, noise or delay; the rules set no "
        "parameters), so y is x at each step: this checks the sampling and the direct feedthrough."),
    summary="quantized, noisy, delayed"
)

REFERENCE_TRAJECTORY = Kind(
    "ReferenceTrajectory",
    "Sinusoidal joint reference x_d, v_d, a_d (Chen et al., IEEE Access 2018, Section V)",
    TrajectoryParams, Trajectory,
    (out("xd", "position", "reference position of joint {i}", attr="y", offset=0),
     out("vd", "velocity", "reference velocity of joint {i}", attr="y", offset=3),
     out("ad", "acceleration", "reference acceleration of joint {i}", attr="y", offset=6)),
    (), (0.0, 10.0, 1e-3),
    CrossCheck(
        10.0, 1e-2, (*_vec("xd"), *_vec("vd"), *_vec("ad")),
        why="A function of time only: any step gives the same values; the DefaultExperiment's 10 s in 10 ms "
            "steps, one per point of the band."),
)

ACTUATOR = Kind(
    "Actuator",
    "Joint actuator between controller and plant: per joint a first-order lag with time constant T_a "
    "(exact zero-order-hold discretisation), a rate limit and torque limits; ideal by default",
    ActuatorParams, Actuator,
    (inp("u", "force", "commanded force/torque of joint {i}"),
     out("tau", "force", "force/torque of joint {i} delivered over the step: the lag's mean over it"),
     out("tau_lag", "force", "the lag's state at t of joint {i}", attr="x")),
    (Dependency("tau", ("u",), elementwise=True),),
    (0.0, 10.0, 1e-3),
    CrossCheck(
        1.0, 1e-3, tuple(_vec("tau")), "actuator", _vec("u", S.u), 1e-3,
        "The command u of the actuator closed loop (Manipulator_actuator) every 1 ms, stepped at 1 ms.  "
        "With its default parameters the actuator is ideal (T_a = 0, no rate limit, infinite limits), so tau "
        "is u at each step: this checks the sampling and the direct feedthrough."),
    summary="lag T_a, rate and torque limits; tau_lag the lag's state"
)

# the corrected closed loop as one FMU (fmus/ClosedLoop)
CLOSED_LOOP_CROSSCHECK = CrossCheck(
    10.0, 1e-2, (*_vec(S.x), *_vec(S.u), *_vec(S.taud_hat)), None,
    _vec(S.tau_ext), None,
    "The DefaultExperiment (the corrected scenario, 10 s, outputs every 10 ms; the FMU steps at 1 ms "
    "inside, so any communication step that is a multiple of 1 ms gives the same result).  No external "
    "torque: the input file holds plant.tau_ext at zero (FMPy's cross-check skips an FMU with inputs and "
    "no input file).  Reference: the positions, the commands and the disturbance estimate, 9 of the 40 "
    "outputs, at every communication point (1001 rows): with every other one, 0.3 % of taud_hat[3]'s "
    "samples fell outside the band of fmpy.util.validate_result (the older check FMPy's cross-check "
    "runner uses) during the observers' start-up.", ref_rows=1001)

# every kind, by FMU name
KINDS: Dict[str, Kind] = {k.name: k for k in (
    PLANT, FINITE_TIME_CONTROLLER, REFERENCE_TRAJECTORY, COMPUTED_TORQUE_CONTROLLER, ENCODER,
    COMPUTED_TORQUE_PID_CONTROLLER, ADRC_CONTROLLER, ACTUATOR)}


def get(name: str) -> Kind:
    """The kind of an FMU by its name; ValueError naming the known ones."""
    try:
        return KINDS[name]
    except KeyError:
        raise ValueError(f"FMU {name!r} has no kind: must be one of {', '.join(KINDS)}") from None
