"""Studies behind docs/paper-reproduction.md: the errata's evidence (E1 energy, E3 joint-1 limits,
the ablation of each correction), error versus step and controller rate, and the measurements
behind each statement of the report (t_switch, the start-up hold, the printed configuration's
divergence, the bounds beta0/beta1 and (15), the sliding-mode terms, the transient).
``ftmanip study NAME`` runs one and prints a Markdown table; ``ftmanip docs`` puts each table in
its place in the docs (ftmanip.analysis.report)."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ftmanip.analysis import metrics
from ftmanip.systems import inprocess
from ftmanip.analysis.metrics import WINDOWS
from ftmanip.core.results import vector
from ftmanip.systems.scenarios import CORRECTED, PAPER, Scenario
from ftmanip.systems.signals import SIGNALS as S

# the windows as the tables' headers name them (ftmanip.analysis.metrics.WINDOWS)
_TRACKING, _VELOCITY, _DISTURBANCE = (f"t >= {t:g}" for t in (WINDOWS.tracking, WINDOWS.velocity, WINDOWS.disturbance))


def replace_controller(scenario: Scenario, **changes) -> Scenario:
    return dataclasses.replace(scenario, controller=scenario.controller.replace(**changes))


def run(scenario: Scenario, **kw):
    """(result, summary, diverged_at or None, wall seconds)."""
    t0 = time.perf_counter()
    try:
        r = inprocess.simulate(scenario, **kw)
        t_div = None
    except inprocess.Diverged as exc:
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


STEPS = (2e-3, 1e-3, 5e-4, 2e-4, 1e-4)


def error_vs_step(steps=STEPS, scenario: Scenario = CORRECTED, fine: float = 2.5e-5):
    """Rows (h, tracking max on [8.5, 10], velocity max t >= 5, disturbance mean t >= 2,
    max over t of |x - x_fine| against the run at h = ``fine`` (1 ms grid), diverged_at).
    (Cost per step: benchmarks/, not here: a table must not depend on the machine.)"""
    r_fine = run(scenario, step=fine, output_interval=1e-3)[0]
    x_fine = vector(r_fine, S.x)
    rows = []
    for h in steps:
        r, s, t_div, _ = run(scenario, step=h, output_interval=max(1e-3, h))
        if s is None:
            rows.append((h, math.nan, math.nan, math.nan, math.nan, t_div))
            continue
        every = round(max(1e-3, h) / 1e-3)
        x = vector(r, S.x)
        dev = float(np.abs(x - x_fine[::every][: len(x)]).max())
        rows.append((h, max(s.tracking_max), max(s.velocity_max), max(s.disturbance_mean), dev, None))
    return rows


def energy_drift(c32_as_printed: bool, T: float = 5.0, h: float = 1e-3) -> float:
    """E1: max |E(t) - E(0)| in free motion (g = 0, no disturbance, u = 0) from x = [0.1, 0.3, 1.0],
    v = [0, 2, -3]."""
    from ftmanip.models.dynamics import ManipulatorParams
    from ftmanip.models.plant import DisturbanceParams, Plant, PlantParams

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
    "E4b": ("explicit Euler sliding-mode terms, raw phi_hat in tau_s", dict(discretization="explicit", filtered_tau_s=False)),
    "E4c": ("explicit Euler sliding-mode terms, filtered phi_hat in tau_s", dict(discretization="explicit")),
    "E4d": ("raw (unfiltered) phi_hat in tau_s", dict(filtered_tau_s=False)),
    "E5": ("no -Delta_u in (12) (tau = the unsaturated law)", dict(delta_u_feedback=False)),
    "E7": ("switch (16) at the paper's Tc = 4.2 s", dict(t_switch=4.2)),
    "S1a": ("(12) at t_k instead of the middle of the hold", dict(hold_midpoint=False)),
    "S1b": ("first-order observers", dict(second_order_observers=False)),
}
# a variant that is not a correction (so not in the ablation): per-joint bounds of E4
VARIANTS = {"E4 per joint": ("per-joint switching bounds beta0 norm(p_j)", dict(per_joint_bounds=True))}


def ablation():
    """The corrected scenario with one correction undone at a time, then the variants."""
    rows = [("none", "corrected scenario", *run(CORRECTED)[1:])]
    for key, (what, changes) in {**ABLATIONS, **VARIANTS}.items():
        rows.append((key, what, *run(replace_controller(CORRECTED, **changes))[1:]))
    return rows


def convergence_table():
    """(scenario, summary or None, diverged_at) for both scenarios."""
    out = []
    for sc in (PAPER, CORRECTED):
        _, s, t_div, _ = run(sc)
        out.append((sc.name, s, t_div))
    return out


# --- the measurements behind the report's statements (docs/paper-reproduction.md) ---------------

T_SWITCHES = (0.0, 0.1, 0.15, 0.2, 0.25, 0.3, 0.5, 1.0, 2.0, 4.2)


def tracking_time(result, threshold: float):
    """First time from which max_j |x_j - x_d,j| <= threshold to the end (metrics.converged_time)."""
    return metrics.converged_time(result["time"], metrics.errors(result)["tracking"], threshold)


def t_switch_sweep(values=T_SWITCHES):
    """Rows (t_switch, summary or None, T(1e-3), |e3(end)|, diverged at) of the corrected scenario."""
    rows = []
    for ts in values:
        r, s, t_div, _ = run(replace_controller(CORRECTED, t_switch=ts))
        e3 = None if t_div is not None else abs(float(r[S.column(S.x, 3)][-1] - r[S.column(S.xd, 3)][-1]))
        rows.append((ts, s, None if t_div is not None else tracking_time(r, 1e-3), e3, t_div))
    return rows


def hold_variants(scenario: Scenario):
    """The start-up hold c_tau of (16), which the paper leaves open: ours, P only, gravity only, none."""
    c = scenario.controller
    return [("PD hold (as shipped)", scenario),
            ("proportional only (hold_kd = 0)", replace_controller(scenario, hold_kd=(0.0, 0.0, 0.0))),
            ("gravity only (hold_kp = hold_kd = 0)",
             replace_controller(scenario, hold_kp=(0.0, 0.0, 0.0), hold_kd=(0.0, 0.0, 0.0))),
            ("none ((12) from t = 0: t_switch = 0)", replace_controller(scenario, t_switch=0.0))] if c else []


def paper_divergence(steps=(1e-4, 5e-5, 2e-5, 1e-5)):
    """Rows (variant, diverged at or None, max tracking error on [8.5, 10] or None): what the
    printed configuration's overflow depends on."""
    rows = []
    for h in steps:
        rows.append((f"h = {h:g} s", *_outcome(PAPER, step=h)))
    for what, sc in hold_variants(PAPER)[1:]:
        rows.append((f"h = 1e-4 s, {what}", *_outcome(sc)))
    rows.append(("h = 1e-4 s, C[3,2] as printed (plant and controller model)", *_outcome(PAPER, c32_as_printed=True)))
    return rows


def _outcome(scenario, **kw):
    r, s, t_div, _ = run(scenario, **kw)
    return t_div, None if s is None else max(s.tracking_max)


def disturbance_bounds(scenario: Scenario = CORRECTED):
    """Along the run: max ||tau_d|| and max ||tau_d'|| (tau_d' = dist_amp dist_freq cos(dist_freq t)
    [1, 1, 1] + dist_pos_gain v, exact from the recorded v) with where they peak, over the whole run
    and from t_switch on; against beta0 and beta1 of (2)."""
    r = run(scenario)[0]
    t = r["time"]
    d = scenario.plant.disturbance
    tau = vector(r, S.tau_d)
    v = vector(r, S.v)
    rate = d.dist_amp * d.dist_freq * np.cos(d.dist_freq * t)[:, None] + d.dist_pos_gain * v
    out = {}
    for name, a in (("norm(tau_d)", np.linalg.norm(tau, axis=1)), ("norm(tau_d')", np.linalg.norm(rate, axis=1))):
        after = t >= scenario.controller.t_switch
        k, ka = int(np.argmax(a)), int(np.argmax(np.where(after, a, -np.inf)))
        out[name] = (float(a[k]), float(t[k]), float(a[ka]), float(t[ka]))
    return out


def inverse_mass_range(scenario: Scenario = CORRECTED, n: int = 100001):
    """(min, max) of lambda_max(M^-1) over x3 in [0, 2 pi] (it depends on x3 only)."""
    from ftmanip.models.dynamics import ManipulatorModel

    model = ManipulatorModel(scenario.plant.manipulator)
    lam = [model.at(x3, 0.0, 0.0)[3] for x3 in np.linspace(0.0, 2.0 * math.pi, n)]
    return float(min(lam)), float(max(lam))


def observer_time_bound(scenario: Scenario = PAPER) -> float:
    """The paper's bound (15) on Tc for the observer (14) with the scenario's values:
    Tc <= (ln(sigma0 (||e_x(0)|| + ||e_v(0)||)^(1 - xi) + sigma2) - ln sigma2) / (sigma0 (1 - xi)),
    e_x(0) = x_hat(0) - x(0), e_v(0) = v_hat(0) - v(0)."""
    c, p = scenario.controller, scenario.plant
    ex = math.dist(c.x_hat0, p.x0)
    ev = math.dist(c.v_hat0, p.v0)
    return ((math.log(c.sigma0 * (ex + ev) ** (1.0 - c.xi) + c.sigma2) - math.log(c.sigma2))
            / (c.sigma0 * (1.0 - c.xi)))


def zero_from(t, a, tol: float = 1e-12):
    """First time from which max_j |a_j| <= tol to the end (None if never)."""
    return metrics.converged_time(t, np.abs(a), tol, hold=0.0)


SLIDING_GAINS = (("epsilon", "epsilon"), ("varsigma", "varsigma"), ("beta1", "beta1"), ("varpi_x", "varpi_x"))


def sliding_terms():
    """When the sliding variables s and w of (9), (11) stay exactly zero in the corrected scenario,
    and how the tracking error responds to the gains of the sliding-mode terms x0.1 and x10
    (varpi_x, an exponent in (0, 1), to 0.3 and 0.7).  Returns (s zero from, w zero from, rows
    (gain, value, max tracking error on [8.5, 10] or None, diverged at))."""
    r = run(CORRECTED)[0]
    t = r["time"]
    s = vector(r, S.s)
    w = vector(r, S.omega)
    rows = []
    c = CORRECTED.controller
    for name in ("epsilon", "varsigma", "beta1"):
        for f in (0.1, 10.0):
            rows.append((name, getattr(c, name) * f, *_outcome(replace_controller(CORRECTED, **{name: getattr(c, name) * f}))[::-1]))
    for v in (0.3, 0.7):
        rows.append(("varpi_x", v, *_outcome(replace_controller(CORRECTED, varpi_x=v))[::-1]))
    return zero_from(t, s), zero_from(t, w), rows


def transient(scenario: Scenario = CORRECTED, until: float = 1.0):
    """Peaks over [0, until]: per joint max |taud_hat|, max |tau_d|, max |v|;
    and the range of x1."""
    r = run(scenario, stop_time=max(until, 1e-3) + scenario.step)[0]
    m = r["time"] <= until + 1e-12
    col = lambda name: vector(r, name)[m]  # noqa: E731
    x1 = r[S.column(S.x, 1)][m]
    return {"taud_hat": np.abs(col(S.taud_hat)).max(axis=0).tolist(),
            "tau_d": np.abs(col(S.tau_d)).max(axis=0).tolist(),
            "v": np.abs(col(S.v)).max(axis=0).tolist(),
            "x1": (float(x1.min()), float(x1.max()))}


RATE_VARIANTS = (("corrected (S1 on)", {}),
                 ("(12) at t_k, not the middle of the hold", dict(hold_midpoint=False)),
                 ("first-order observers", dict(second_order_observers=False)),
                 ("neither (the discretisation before S1)", dict(hold_midpoint=False, second_order_observers=False)))


def rate(steps=(1e-3, 1e-4)):
    """Rows (variant, h, tracking max per joint or None, diverged at): what the sampled-data
    discretisation S1 contributes at a 1 kHz and a 10 kHz controller."""
    rows = []
    for what, changes in RATE_VARIANTS:
        for h in steps:
            _, s, t_div, _ = run(replace_controller(CORRECTED, **changes), step=h, output_interval=max(h, 1e-3))
            rows.append((what, h, None if s is None else s.tracking_max, t_div))
    return rows


def order_of(hs, errs) -> float:
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


# a moderate friction level for this arm (not from the paper, which gives none): linear guide of
# joint 1 2 N + 2 N.s/m, revolute joints 0.1 N.m + 0.02 N.m.s/rad
FRICTION = dict(friction_coulomb=(2.0, 0.1, 0.1), friction_viscous=(2.0, 0.02, 0.02))


# the controllers compared on the same plant, reference and disturbance: (label, system)
CONTROLLERS = (("finite-time (corrected)", "Manipulator_corrected"), ("computed-torque PD", "Manipulator_baseline"),
               ("computed-torque PID", "Manipulator_pid"), ("ADRC", "Manipulator_adrc"))


def controller_cases():
    """(case, systems): the same plant, reference and disturbance under each of
    :data:`CONTROLLERS`, nominal and under robustness factors."""
    from ftmanip.models.encoder import ENCODER
    from ftmanip.systems.catalogue import QUANTIZING_ENCODER, SYSTEMS
    from ftmanip.systems.description import ComponentDescription, with_params, with_sensor

    systems = [SYSTEMS[name] for _, name in CONTROLLERS]
    heavier = {"manipulator": {f"m{j}": 1.1 for j in (1, 2, 3)}}
    encoder = ComponentDescription("encoder", ENCODER, QUANTIZING_ENCODER)
    return [
        ("nominal", systems),
        ("plant masses +10%", [with_params(s, S.plant, **heavier) for s in systems]),
        ("friction (studies.FRICTION)", [with_params(s, S.plant, **FRICTION) for s in systems]),
        ("encoder 2^18 counts/rev, 1 um", [with_sensor(s, encoder) for s in systems]),
    ]


def controllers():
    """Rows (case, controller, summary, command stats on [0.25, 10] or None, diverged at)."""
    rows = []
    for case, systems in controller_cases():
        for (label, _), system in zip(CONTROLLERS, systems):
            r, s, t_div, _ = run(system)
            rows.append((case, label, s, metrics.command_stats(r, 0.25) if t_div is None else None, t_div))
    return rows


def _fmt(v, spec=".2e"):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def _vec(v, spec=".2e"):
    return ", ".join(_fmt(x, spec) for x in v)


def _diverged(t_div) -> str:
    return f"diverged at t = {t_div:.4g} s"


def _convergence() -> str:
    lines = [f"| scenario | Ta (s) | Tc (s) | Ttol (s) | tracking <= 1e-3 from (s) | max abs(x - xd), {_TRACKING} (joints 1, 2, 3) "
             f"| max abs(v_hat - v), {_VELOCITY} | mean abs(taud_hat - tau_d), {_DISTURBANCE} |",
             "|---|---|---|---|---|---|---|---|",
             "| paper's figures | ~1.0 | ~4.2 | ~8.5 | | | | |"]
    for sc in (PAPER, CORRECTED):
        r, s, t_div, _ = run(sc)
        if s is None:
            lines.append(f"| {sc.name} (h = {sc.step:g} s) | {_diverged(t_div)} | | | | | | |")
        else:
            lines.append(f"| {sc.name} (h = {sc.step:g} s) | {_fmt(s.Ta, '.3f')} | {_fmt(s.Tc, '.3f')} | "
                         f"{_fmt(s.Ttol, '.3f')} | {_fmt(tracking_time(r, 1e-3), '.3f')} | {_vec(s.tracking_max)} | "
                         f"{_fmt(max(s.velocity_max))} | {_fmt(max(s.disturbance_mean))} |")
    return "\n".join(lines)


def _step() -> str:
    rows = error_vs_step()
    lines = [f"| h (s) | max abs(x - xd), {_TRACKING} | max abs(v_hat - v), {_VELOCITY} | mean abs(taud_hat - tau_d), {_DISTURBANCE} "
             "| max abs(x - x(h = 2.5e-5)) |", "|---|---|---|---|---|"]
    for h, e, v, d, dev, t_div in rows:
        lines.append(f"| {h:g} | {_diverged(t_div)} | | | |" if t_div is not None else
                     f"| {h:g} | {_fmt(e)} | {_fmt(v)} | {_fmt(d)} | {_fmt(dev)} |")
    ok = [(h, e) for h, e, *_, t_div in rows if t_div is None]
    if len(ok) >= 2:
        hs, es = zip(*ok)
        lines += ["", f"Fitted order (least squares of log error against log h over the rows that run): tracking "
                      f"h^{order_of(hs, es):.2f}."]
    return "\n".join(lines)


def _ablation() -> str:
    lines = [f"| undone | what runs instead | max abs(x - xd), {_TRACKING} | max abs(v_hat - v), {_VELOCITY} | mean abs(taud_hat - tau_d), {_DISTURBANCE} | targets |",
             "|---|---|---|---|---|---|"]
    for key, what, s, t_div, _ in ablation():
        if s is None:
            lines.append(f"| {key} | {what} | {_diverged(t_div)} | | | missed |")
        else:
            lines.append(f"| {key} | {what} | {_fmt(max(s.tracking_max))} | {_fmt(max(s.velocity_max))} | "
                         f"{_fmt(max(s.disturbance_mean))} | {'met' if s.meets_targets() else 'missed'} |")
    return "\n".join(lines)


def _jacobi() -> str:
    lines = [f"| variant | Gauss-Seidel: max abs(x - xd), {_TRACKING} | Jacobi (one-step command delay) |", "|---|---|---|"]
    for what, sc in (("corrected", CORRECTED), ("E4d: raw phi_hat in tau_s", replace_controller(CORRECTED, filtered_tau_s=False))):
        cells = []
        for algo in ("gauss-seidel", "jacobi"):
            _, s_, t_div, _ = run(sc, algorithm=algo)
            cells.append(_diverged(t_div) if s_ is None else _fmt(max(s_.tracking_max)))
        lines.append(f"| {what} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def _energy() -> str:
    return "\n".join(["| C[3,2] | max abs(E(t) - E(0)) over 5 s (J) |", "|---|---|",
                      f"| -l2 l3 m3 sin(x3)/2 (as printed) | {energy_drift(True):.3e} |",
                      f"| +l2 l3 m3 sin(x3)/2 (Lagrangian) | {energy_drift(False):.3e} |"])


def _joint1() -> str:
    umin, umax = joint1_force_range()
    lines = [f"Exact tracking of x_d1 needs u1 in [{umin:.2f}, {umax:.2f}] N over [0, 10] s.", "",
             f"| margin (N) | u_upper1 (N) | u_lower1 (N) | joint 1: max abs(x - xd), {_TRACKING} | targets |",
             "|---|---|---|---|---|"]
    lines += [f"| {m:+.1f} | {up:.2f} | {low:.2f} | {_fmt(e)} | {'met' if ok else 'missed'} |"
              for m, up, low, e, ok in joint1_sweep()]
    return "\n".join(lines)


def _controllers() -> str:
    lines = [f"| case | controller | Ttol (s) | max abs(x - xd), {_TRACKING} (joints 1, 2, 3) | peak abs(u) | RMS u | "
             "total variation of u per s |", "|---|---|---|---|---|---|---|"]
    for case, label, s, c, t_div in controllers():
        if s is None:
            lines.append(f"| {case} | {label} | {_diverged(t_div)} | | | | |")
        else:
            lines.append(f"| {case} | {label} | {_fmt(s.Ttol, '.3f')} | {_vec(s.tracking_max)} | "
                         f"{_vec(c['peak'], '.1f')} | {_vec(c['rms'], '.1f')} | {_vec(c['tv_per_s'], '.3g')} |")
    return "\n".join(lines)


def _tswitch() -> str:
    lines = ["| t_switch (s) | Ta (s) | Tc (s) | Ttol (s) | tracking <= 1e-3 from (s) | abs(e3(10 s)) | "
             f"max abs(x - xd), {_TRACKING} (joints 1, 2, 3) |",
             "|---|---|---|---|---|---|---|"]
    for ts, s, t3, e3, t_div in t_switch_sweep():
        if s is None:
            lines.append(f"| {ts:g} | {_diverged(t_div)} | | | | | |")
        else:
            lines.append(f"| {ts:g} | {_fmt(s.Ta, '.3f')} | {_fmt(s.Tc, '.3f')} | {_fmt(s.Ttol, '.3f')} | "
                         f"{_fmt(t3, '.3f')} | {_fmt(e3)} | {_vec(s.tracking_max)} |")
    return "\n".join(lines)


def _hold() -> str:
    lines = [f"| c_tau of (16), corrected scenario | Ttol (s) | tracking <= 1e-3 from (s) | max abs(x - xd), {_TRACKING} |",
             "|---|---|---|---|"]
    for what, sc in hold_variants(CORRECTED):
        r, s, t_div, _ = run(sc)
        lines.append(f"| {what} | {_diverged(t_div)} | | |" if s is None else
                     f"| {what} | {_fmt(s.Ttol, '.3f')} | {_fmt(tracking_time(r, 1e-3), '.3f')} | {_fmt(max(s.tracking_max))} |")
    return "\n".join(lines)


def _divergence() -> str:
    lines = [f"| paper scenario, variant | outcome over 10 s | max abs(x - xd), {_TRACKING} |", "|---|---|---|"]
    for what, t_div, e in paper_divergence():
        lines.append(f"| {what} | {_diverged(t_div) if t_div is not None else 'no overflow'} | {_fmt(e)} |")
    return "\n".join(lines)


def _bounds() -> str:
    lo, hi = inverse_mass_range()
    b = disturbance_bounds()
    c = CORRECTED.controller
    lines = ["| quantity | value | against |", "|---|---|---|",
             f"| lambda_max(M^-1) over x3 in [0, 2 pi] | {lo:.1f} to {hi:.1f} | |"]
    for name, bound, label in (("norm(tau_d)", c.beta0, "beta0"), ("norm(tau_d')", c.beta1, "beta1")):
        peak, t_peak, after, t_after = b[name]
        lines.append(f"| max {name}, corrected run | {peak:.2f} at t = {t_peak:.3f} s | {label} = {bound:g}: "
                     f"{'holds' if peak <= bound else 'violated'} |")
        lines.append(f"| max {name}, t >= t_switch | {after:.2f} at t = {t_after:.3f} s | {label} = {bound:g}: "
                     f"{'holds' if after <= bound else 'violated'} |")
    lines.append(f"| bound (15) on Tc, Section V values | {observer_time_bound():.2f} s | paper's Fig. 3: Tc ~ 4.2 s |")
    return "\n".join(lines)


def _sliding() -> str:
    s0, w0, rows = sliding_terms()
    lines = [f"In the corrected scenario s is exactly 0 (abs <= 1e-12) from t = {_fmt(s0, '.3f')} s and w from "
             f"t = {_fmt(w0, '.3f')} s to the end.", "",
             f"| gain | value | max abs(x - xd), {_TRACKING} |", "|---|---|---|",
             f"| (corrected) | | {_fmt(max(run(CORRECTED)[1].tracking_max))} |"]
    for name, value, e, t_div in rows:
        lines.append(f"| {name} | {value:g} | {_diverged(t_div) if t_div is not None else _fmt(e)} |")
    return "\n".join(lines)


def _transient() -> str:
    p, until = transient(), 1.0
    return "\n".join([
        f"Over the first {until:g} s of the corrected scenario (switch (16) at {CORRECTED.controller.t_switch:g} s; "
        f"per joint 1, 2, 3):", "",
        "| quantity | peak |", "|---|---|",
        f"| abs(taud_hat) (N, N.m, N.m) | {_vec(p['taud_hat'], '.0f')} |",
        f"| abs(tau_d) | {_vec(p['tau_d'], '.2f')} |",
        f"| abs(v) (m/s, rad/s, rad/s); kappa = {CORRECTED.controller.kappa:g} | {_vec(p['v'], '.1f')} |",
        f"| x1 (m) | {p['x1'][0]:.2f} to {p['x1'][1]:.2f} |"])


def _rate() -> str:
    lines = [f"| discretisation | h (s) | max abs(x - xd), {_TRACKING} (joints 1, 2, 3) |", "|---|---|---|"]
    for what, h, e, t_div in rate():
        lines.append(f"| {what} | {h:g} | {_diverged(t_div) if t_div is not None else _vec(e)} |")
    return "\n".join(lines)


# name -> (table, under a minute on a 2-core machine: checked against the docs by the tests)
STUDIES = {
    "convergence": (_convergence, True),
    "step": (_step, False),
    "ablation": (_ablation, True),
    "joint1": (_joint1, True),
    "energy": (_energy, True),
    "jacobi": (_jacobi, True),
    "controllers": (_controllers, False),
    "tswitch": (_tswitch, True),
    "hold": (_hold, True),
    "divergence": (_divergence, False),
    "bounds": (_bounds, True),
    "sliding": (_sliding, True),
    "transient": (_transient, True),
    "rate": (_rate, False),
}


def markdown(name: str) -> str:
    """Run study ``name`` and return its Markdown table."""
    if name not in STUDIES:
        raise ValueError(f"study = {name!r} is not allowed: must be one of {', '.join(STUDIES)}")
    return STUDIES[name][0]()
