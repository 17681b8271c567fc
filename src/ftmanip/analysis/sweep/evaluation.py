"""What a sample is measured by: the metrics of its co-simulation (ftmanip.analysis.metrics over the
tracking window) and, for the misses, the diagnostics of why."""

from __future__ import annotations

import numpy as np

from ftmanip.analysis import metrics
from ftmanip.analysis.metrics import WINDOWS
from ftmanip.core.results import vector
from ftmanip.systems.signals import SIGNALS

COMMAND_FROM = WINDOWS.command  # s: command statistics after the start-up hold of (16)


def evaluate(r, window, tolerance: float, controller: dict, signals=SIGNALS) -> dict:
    """The metrics of one co-simulation result ``r`` as a flat row: ``status`` ("ok" unless the
    tracking error is not finite), the tracking error's maximum on ``window`` ((start, end), None
    for the default) per joint and overall, ``success`` (that maximum at most ``tolerance``), the
    convergence times, the observers' errors, the command's statistics, and the
    :func:`diagnostics` (``controller``: its beta0, beta1 and t_switch; ``signals``: the
    system's names, ftmanip.systems.signals.Signals).  The default window and the observers' windows
    are ftmanip.analysis.metrics.WINDOWS, cut to the run's end."""
    t = r["time"]
    lo, hi = window if window else (min(WINDOWS.tracking, float(t[-1])), float(t[-1]))
    e = metrics.errors(r, signals)
    m = (t >= lo) & (t <= hi)
    track = e["tracking"][m].max(axis=0)
    finite = bool(np.all(np.isfinite(track)))
    row = dict(status="ok" if finite else "failed", reason="" if finite else "non-finite tracking error",
               tracking_max=float(track.max()), success=bool(finite and track.max() <= tolerance))
    for j in range(3):
        row[f"tracking_max[{j + 1}]"] = float(track[j])
    for name, key in (("Ttol", "tracking"), ("Tc", "velocity"), ("Ta", "disturbance")):
        thr = metrics.THRESHOLDS[name]
        row[name] = metrics.converged_time(t, e[key], thr) if key in e else None
    row["velocity_err_max"] = float(e["velocity"][t >= min(WINDOWS.velocity, t[-1])].max())
    row["disturbance_err_mean"] = (float(e["disturbance"][t >= min(WINDOWS.disturbance, t[-1])].mean())
                                   if "disturbance" in e else None)
    c = metrics.command_stats(r, COMMAND_FROM if t[-1] > COMMAND_FROM else 0.0, signals)
    for j in range(3):
        row[f"peak_u[{j + 1}]"] = c["peak"][j]
        row[f"rms_u[{j + 1}]"] = c["rms"][j]
        row[f"tv_u_per_s[{j + 1}]"] = c["tv_per_s"][j]
    row["T_1e-3"] = metrics.converged_time(t, e["tracking"], 1e-3)  # Ttol: to 1e-2
    row.update(diagnostics(r, (lo, hi), controller, signals))
    return row


def diagnostics(r, window, controller: dict, signals=SIGNALS) -> dict:
    """What a failing sample is measured by, per joint j (worst joint first, then the why):

    * ``worst_joint``: the joint of the largest tracking error on the window;
    * ``sat_window[j]``: fraction of the window's samples where the actuator limit is active
      (u != tau), ``sat_after[j]``: the same from t_switch on;
    * ``dist_hat_max``: max ||taud_hat|| from t_switch + 1 s on: the observer's estimate of all that
      the model leaves out (external disturbance, friction, model mismatch), against ``beta0``;
      ``dist_hat_rate_max``: max ||d taud_hat / dt|| (finite differences) against ``beta1``;
    * ``beta0``, ``beta1``, ``t_switch``: the controller's.
    """
    s = signals
    t = r["time"]
    lo, hi = window
    out = {}
    track = np.abs(vector(r, s.x) - vector(r, s.xd))
    m = (t >= lo) & (t <= hi)
    out["worst_joint"] = int(np.argmax(track[m].max(axis=0))) + 1 if m.any() else None
    ts = controller.get("t_switch", 0.0)
    after = t >= ts
    if s.has(r, s.tau):
        for j in (1, 2, 3):
            sat = r[s.column(s.u, j)] != r[s.column(s.tau, j)]
            out[f"sat_window[{j}]"] = float(sat[m].mean()) if m.any() else None
            out[f"sat_after[{j}]"] = float(sat[after].mean()) if after.any() else None
    if s.has(r, s.taud_hat):
        d = vector(r, s.taud_hat)
        late = t >= ts + 1.0
        if late.sum() > 2:
            out["dist_hat_max"] = float(np.linalg.norm(d[late], axis=1).max())
            rate = np.diff(d[late], axis=0) / np.diff(t[late])[:, None]
            out["dist_hat_rate_max"] = float(np.linalg.norm(rate, axis=1).max())
    out.update({k: controller.get(k) for k in ("beta0", "beta1", "t_switch")})
    return out
