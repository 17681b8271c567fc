"""The scenarios: ``paper`` (Section V as printed), ``corrected`` (the smallest set of
documented changes that makes the paper's claims hold) and ``robust`` (the corrected design with
margins for the robustness claim: R1-R2, docs/robustness.md).  Each change names the erratum it
answers (E1-E7 of docs/paper-reproduction.md)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ftmanip.models.finite_time import ControllerParams
from ftmanip.models.plant import PlantParams
from ftmanip.models.trajectory import TrajectoryParams


@dataclass(frozen=True)
class Scenario:
    name: str
    plant: PlantParams = field(default_factory=PlantParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    trajectory: TrajectoryParams = field(default_factory=TrajectoryParams)
    step: float = 1e-4          # default communication / sample step (docs: error versus step)
    stop_time: float = 10.0
    changes: tuple = ()         # (erratum, change) pairs, for the report


PAPER = Scenario("paper", controller=ControllerParams(velocity_observer="paper", discretization="explicit"))

# Joint 1 limits (E3): exact tracking of x_d1 = sin 8t needs u1 in [-162.35, 223.21] N
# (studies.joint1_force_range); the limits are that range rounded up to whole newtons, the smallest
# that lets the error go to zero.  Below it joint 1 is clipped at every peak of a_d1 and its error
# stays finite (``ftmanip study joint1``).
JOINT1_U_UPPER = 224.0
JOINT1_U_LOWER = 163.0

CORRECTED = Scenario(
    "corrected",
    controller=ControllerParams(
        velocity_observer="super-twisting",
        discretization="implicit",
        filtered_tau_s=True,
        filter_time=0.005,
        t_switch=0.25,
        u_upper=(JOINT1_U_UPPER, 80.0, 80.0),
        u_lower=(JOINT1_U_LOWER, 60.0, 60.0),
        hold_midpoint=True,
        second_order_observers=True,
    ),
    step=1e-3,
    changes=(
        ("E1", "C[3,2] = +l2 l3 m3 sin(x3)/2 (Lagrangian of (4)); in the plant and the controller's model"),
        ("E2", "velocity observer: super-twisting (Davila, Fridman, Levant 2005) instead of (14)"),
        ("E3", f"joint 1 limits u_upper = {JOINT1_U_UPPER:g} N, u_lower = {JOINT1_U_LOWER:g} N (joints 2, 3 keep 80/60 N.m)"),
        ("E4", "implicit (backward) Euler discretisation of every sliding-mode term (no chattering), and the "
               "disturbance estimate in tau_s through a 5 ms type-2 filter (robust to a one-step command delay)"),
        ("E7", "switch time of (16) t_switch = 0.25 s, after the super-twisting observer has converged"),
        ("S1", "sampled-data discretisation at a 1 kHz controller rate: (12) evaluated at the middle of the hold "
               "interval and the disturbance observer's known terms by the trapezoidal rule (not a change of the "
               "law: at h = 1 ms the tracking error falls from 2.4e-2 to 2.0e-3)"),
    ),
)

# The robust scenario: the corrected design with what its robustness studies (docs/robustness.md)
# show it lacks, still within the paper's structure.  R1: E3 set the joint-1 limits to the nominal
# arm's exact need, so any heavier arm, friction or a larger disturbance saturates joint 1; the
# limits get a margin of about a third (300 N = 1.34 x 224 N, 220 N = 1.35 x 163 N), which covers
# masses +20 %, or +10 % with a doubled disturbance and the FRICTION level of ftmanip.analysis.studies.
# R2: beta0 >= ||tau_d|| and beta1 >= ||tau_d'|| of (2) for the disturbance up to twice Section
# V's: (2 + 2 sin t) [1, 1, 1] + 0.2 x has ||tau_d|| <= sqrt(3) (4 + 0.2) = 7.3 and ||tau_d'|| <=
# sqrt(3) (2 + 0.2 x 8) = 6.2 along the reference; 10 and 10.  (A shorter filter time of the
# disturbance estimate, 2 ms, would follow a 20 rad/s disturbance but loses the lighter, shorter
# arm: not taken, see docs/robustness.md, studies/filter.toml and studies/filter_costs.toml.)
ROBUST_U_UPPER = 300.0
ROBUST_U_LOWER = 220.0
ROBUST_BETA = 10.0

ROBUST = Scenario(
    "robust",
    controller=CORRECTED.controller.replace(u_upper=(ROBUST_U_UPPER,) + CORRECTED.controller.u_upper[1:],
                                            u_lower=(ROBUST_U_LOWER,) + CORRECTED.controller.u_lower[1:],
                                            beta0=ROBUST_BETA, beta1=ROBUST_BETA),
    step=CORRECTED.step,
    changes=CORRECTED.changes + (
        ("R1", f"joint 1 limits with a margin: u_upper = {ROBUST_U_UPPER:g} N, u_lower = {ROBUST_U_LOWER:g} N "
               f"(E3's {JOINT1_U_UPPER:g}/{JOINT1_U_LOWER:g} N are the nominal arm's exact need)"),
        ("R2", f"beta0 = beta1 = {ROBUST_BETA:g}: the bounds of (2) for the disturbance up to twice Section V's "
               f"(corrected: {CORRECTED.controller.beta0:g}, {CORRECTED.controller.beta1:g})"),
    ),
)

SCENARIOS = {s.name: s for s in (PAPER, CORRECTED, ROBUST)}


def get(name: str) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise ValueError(f"scenario = {name!r} is not allowed: must be one of {', '.join(map(repr, SCENARIOS))}") from None
