"""Studies behind docs/paper-reproduction.md: the joint-1 limits (E3), error versus step, and the
ablation of each correction.  ``ftmanip study NAME`` runs one and prints a Markdown table."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from . import metrics, reference
from .scenarios import CORRECTED, PAPER, Scenario


def replace_controller(scenario: Scenario, **changes) -> Scenario:
    return dataclasses.replace(scenario, controller=scenario.controller.replace(**changes))


def run(scenario: Scenario, **kw):
    """(result, summary, diverged_at or None, wall seconds)."""
    t0 = time.perf_counter()
    try:
        r = reference.simulate(scenario, **kw)
        t_div = None
    except reference.Diverged as exc:
        r, t_div = exc.result, exc.t
    wall = time.perf_counter() - t0
    s = metrics.summarize(r) if t_div is None else None
    return r, s, t_div, wall


def joint1_force_range(scenario: Scenario = CORRECTED, n: int = 200001):
    """(min, max) of the force joint 1 needs to follow x_d1 exactly (E3):
    u1 = m11 a_d1 + (m1 + m2 + m3) g + tau_d1(t, x_d1) over [0, stop_time]."""
    m = scenario.plant.manipulator
    d = scenario.plant.disturbance
    t = np.linspace(0.0, scenario.stop_time, n)
    traj = scenario.trajectory
    A, w, ph, off = traj.amplitude[0], traj.omega[0], traj.phase[0], traj.offset[0]
    xd = A * np.sin(w * t + ph) + off
    ad = -A * w * w * np.sin(w * t + ph)
    mt = m.m1 + m.m2 + m.m3
    u = mt * ad + mt * m.g + d.dist_offset + d.dist_amp * np.sin(d.dist_freq * t) + d.dist_pos_gain * xd
    return float(u.min()), float(u.max())


def joint1_sweep(margins=(-10.0, -5.0, -2.0, -1.0, 0.0, 1.0, 5.0, 20.0)):
    """The corrected scenario with u_upper1 = max(u1) + m, u_lower1 = -min(u1) + m (E3).
    Rows (m, u_upper1, u_lower1, joint-1 max abs(x - xd) on [8.5, 10] or None, targets met)."""
    umin, umax = joint1_force_range()
    rows = []
    for m in margins:
        sc = replace_controller(CORRECTED, u_upper=(umax + m,) + CORRECTED.controller.u_upper[1:],
                                u_lower=(-umin + m,) + CORRECTED.controller.u_lower[1:])
        _, s, _, _ = run(sc)
        rows.append((m, umax + m, -umin + m, None if s is None else s.tracking_max[0],
                     s is not None and s.meets_targets()))
    return rows


def error_vs_step(steps=(1e-3, 5e-4, 2e-4, 1e-4, 5e-5), scenario: Scenario = CORRECTED, fine: float = 2.5e-5):
    """Rows (h, tracking max on [8.5, 10], velocity max t >= 5, disturbance mean t >= 2,
    max over t of |x - x_fine| against the run at h = ``fine`` (1 ms grid), microseconds per step
    of the in-process loop, diverged_at)."""
    r_fine = run(scenario, step=fine)[0]
    x_fine = np.column_stack([r_fine[f"plant.x[{j}]"] for j in (1, 2, 3)])
    rows = []
    for h in steps:
        r, s, t_div, wall = run(scenario, step=h, output_interval=max(1e-3, h))
        us = 1e6 * wall / round(scenario.stop_time / h)
        if s is None:
            rows.append((h, math.nan, math.nan, math.nan, math.nan, us, t_div))
            continue
        every = round(max(1e-3, h) / 1e-3)
        x = np.column_stack([r[f"plant.x[{j}]"] for j in (1, 2, 3)])
        dev = float(np.abs(x - x_fine[::every][: len(x)]).max())
        rows.append((h, max(s.tracking_max), max(s.velocity_max), max(s.disturbance_mean), dev, us, None))
    return rows


def energy_drift(c32_as_printed: bool, T: float = 5.0, h: float = 1e-3) -> float:
    """E1: max |E(t) - E(0)| in free motion (g = 0, no disturbance, u = 0) from x = [0.1, 0.3, 1.0],
    v = [0, 2, -3]."""
    from .dynamics import ManipulatorParams
    from .plant import DisturbanceParams, Plant, PlantParams

    plant = Plant(PlantParams(ManipulatorParams(g=0.0), DisturbanceParams(0.0, 0.0, 0.0, 0.0),
                              x0=(0.1, 0.3, 1.0), v0=(0.0, 2.0, -3.0)), c32_as_printed=c32_as_printed)
    e0 = plant.energy()
    worst = 0.0
    for k in range(round(T / h)):
        plant.step(k * h, h, (0.0, 0.0, 0.0))
        worst = max(worst, abs(plant.energy() - e0))
    return worst


ABLATIONS = {
    "E2": ("velocity observer (14) as printed", dict(velocity_observer="paper")),
    "E3": ("joint-1 limits 80/60 N as printed", dict(u_upper=(80.0, 80.0, 80.0), u_lower=(60.0, 60.0, 60.0))),
    "E4a": ("global bound beta0 lambda_max(M^-1) for every joint", dict(per_joint_bounds=False)),
    "E4b": ("explicit Euler sliding-mode terms, raw phi_hat in tau_s", dict(discretization="explicit", filtered_tau_s=False)),
    "E4c": ("explicit Euler sliding-mode terms, filtered phi_hat in tau_s", dict(discretization="explicit")),
    "E4d": ("raw (unfiltered) phi_hat in tau_s", dict(filtered_tau_s=False)),
    "E5": ("no -Delta_u in (12) (tau = the unsaturated law)", dict(delta_u_feedback=False)),
    "E7": ("switch (16) at the paper's Tc = 4.2 s", dict(t_switch=4.2)),
}


def ablation():
    """The corrected scenario with one correction undone at a time."""
    rows = [("none", "corrected scenario", *run(CORRECTED)[1:])]
    for key, (what, changes) in ABLATIONS.items():
        rows.append((key, what, *run(replace_controller(CORRECTED, **changes))[1:]))
    return rows


def convergence_table():
    """(scenario, summary or None, diverged_at) for both scenarios."""
    out = []
    for sc in (PAPER, CORRECTED):
        _, s, t_div, _ = run(sc)
        out.append((sc.name, s, t_div))
    return out


# a moderate friction level for this arm (not from the paper, which gives none): linear guide of
# joint 1 2 N + 2 N.s/m, revolute joints 0.1 N.m + 0.02 N.m.s/rad
FRICTION = dict(friction_coulomb=(2.0, 0.1, 0.1), friction_viscous=(2.0, 0.02, 0.02))


def controller_cases():
    """(case, finite-time system, computed-torque system): the same plant, reference and
    disturbance under both controllers, nominal and under robustness factors."""
    from .systems import ENCODER, SYSTEMS, Component, with_params, with_sensor

    ftc, ct = SYSTEMS["Manipulator_corrected"], SYSTEMS["Manipulator_baseline"]
    heavier = {"manipulator": {f"m{j}": 1.1 for j in (1, 2, 3)}}
    encoder = Component("encoder", "Encoder", ENCODER)
    return [
        ("nominal", ftc, ct),
        ("plant masses +10%", with_params(ftc, "plant", **heavier), with_params(ct, "plant", **heavier)),
        ("friction (studies.FRICTION)", with_params(ftc, "plant", **FRICTION), with_params(ct, "plant", **FRICTION)),
        ("encoder 2^18 counts/rev, 1 um", with_sensor(ftc, encoder), with_sensor(ct, encoder)),
    ]


def controllers():
    """Rows (case, controller, summary, command stats on [0.25, 10] or None, diverged at)."""
    rows = []
    for case, *systems in controller_cases():
        for label, system in zip(("finite-time (corrected)", "computed torque"), systems):
            r, s, t_div, _ = run(system)
            rows.append((case, label, s, metrics.command_stats(r, 0.25) if t_div is None else None, t_div))
    return rows


def _fmt(v, spec=".2e"):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def markdown(name: str) -> str:
    """Run study ``name`` and return its Markdown table."""
    if name == "convergence":
        lines = ["| scenario | Ta (s) | Tc (s) | Ttol (s) | max abs(x - xd), t >= 8.5 | max abs(v_hat - v), t >= 5 | mean abs(taud_hat - tau_d), t >= 2 |",
                 "|---|---|---|---|---|---|---|",
                 "| paper's figures | ~1.0 | ~4.2 | ~8.5 | | | |"]
        for sc, s, t_div in convergence_table():
            if s is None:
                lines.append(f"| {sc} | diverged at t = {t_div:.4g} s | | | | | |")
            else:
                lines.append(f"| {sc} | {_fmt(s.Ta, '.3f')} | {_fmt(s.Tc, '.3f')} | {_fmt(s.Ttol, '.3f')} | "
                             f"{_fmt(max(s.tracking_max))} | {_fmt(max(s.velocity_max))} | {_fmt(max(s.disturbance_mean))} |")
        return "\n".join(lines)
    if name == "step":
        lines = ["| h (s) | max abs(x - xd), t >= 8.5 | max abs(v_hat - v), t >= 5 | mean abs(taud_hat - tau_d), t >= 2 "
                 "| max abs(x - x(h = 2.5e-5)) | us per step |",
                 "|---|---|---|---|---|---|"]
        for h, e, v, d, dev, us, t_div in error_vs_step():
            if t_div is not None:
                lines.append(f"| {h:g} | diverged at t = {t_div:.4g} s | | | | {us:.1f} |")
            else:
                lines.append(f"| {h:g} | {_fmt(e)} | {_fmt(v)} | {_fmt(d)} | {_fmt(dev)} | {us:.1f} |")
        return "\n".join(lines)
    if name == "ablation":
        lines = ["| undone | what runs instead | max abs(x - xd), t >= 8.5 | max abs(v_hat - v), t >= 5 | mean abs(taud_hat - tau_d), t >= 2 | targets |",
                 "|---|---|---|---|---|---|"]
        for key, what, s, t_div, _ in ablation():
            if s is None:
                lines.append(f"| {key} | {what} | diverged at t = {t_div:.4g} s | | | missed |")
            else:
                lines.append(f"| {key} | {what} | {_fmt(max(s.tracking_max))} | {_fmt(max(s.velocity_max))} | "
                             f"{_fmt(max(s.disturbance_mean))} | {'met' if s.meets_targets() else 'missed'} |")
        return "\n".join(lines)
    if name == "jacobi":
        lines = ["| variant | Gauss-Seidel: max abs(x - xd), t >= 8.5 | Jacobi (one-step command delay) |", "|---|---|---|"]
        for what, sc in (("corrected", CORRECTED), ("E4d: raw phi_hat in tau_s", replace_controller(CORRECTED, filtered_tau_s=False))):
            cells = []
            for algo in ("gauss-seidel", "jacobi"):
                _, s_, t_div, _ = run(sc, algorithm=algo)
                cells.append(f"diverged at t = {t_div:.4g} s" if s_ is None else _fmt(max(s_.tracking_max)))
            lines.append(f"| {what} | {cells[0]} | {cells[1]} |")
        return "\n".join(lines)
    if name == "energy":
        return "\n".join(["| C[3,2] | max abs(E(t) - E(0)) over 5 s (J) |", "|---|---|",
                          f"| -l2 l3 m3 sin(x3)/2 (as printed) | {energy_drift(True):.3e} |",
                          f"| +l2 l3 m3 sin(x3)/2 (Lagrangian) | {energy_drift(False):.3e} |"])
    if name == "joint1":
        umin, umax = joint1_force_range()
        lines = [f"Exact tracking of x_d1 needs u1 in [{umin:.2f}, {umax:.2f}] N over [0, 10] s.", "",
                 "| margin (N) | u_upper1 (N) | u_lower1 (N) | joint 1: max abs(x - xd), t >= 8.5 | targets |",
                 "|---|---|---|---|---|"]
        lines += [f"| {m:+.1f} | {up:.2f} | {low:.2f} | {_fmt(e)} | {'met' if ok else 'missed'} |"
                  for m, up, low, e, ok in joint1_sweep()]
        return "\n".join(lines)
    if name == "controllers":
        lines = ["| case | controller | Ttol (s) | max abs(x - xd), t >= 8.5 (joints 1, 2, 3) | peak abs(u) | RMS u | "
                 "total variation of u per s |", "|---|---|---|---|---|---|---|"]
        vec = lambda v, spec=".2e": ", ".join(_fmt(x, spec) for x in v)  # noqa: E731
        for case, label, s, c, t_div in controllers():
            if s is None:
                lines.append(f"| {case} | {label} | diverged at t = {t_div:.4g} s | | | | |")
            else:
                lines.append(f"| {case} | {label} | {_fmt(s.Ttol, '.3f')} | {vec(s.tracking_max)} | "
                             f"{vec(c['peak'], '.1f')} | {vec(c['rms'], '.1f')} | {vec(c['tv_per_s'], '.3g')} |")
        return "\n".join(lines)
    raise ValueError(f"study = {name!r} is not allowed: must be one of {', '.join(STUDIES)}")


STUDIES = ("convergence", "step", "ablation", "joint1", "energy", "jacobi", "controllers")
