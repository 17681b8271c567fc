"""Convergence times and the targets of the corrected scenario, computed from a result.

"Converged at T" means: the error is at or below the threshold at every recorded sample from T
to the end of the run, and at least ``hold`` seconds of run remain after T.  The signals are
found by their names in the system description (ftmanip.systems.signals.Signals), the windows the errors
are measured on are :data:`WINDOWS` (for ``ftmanip run``, the sweeps, the studies and the docs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ftmanip.core.results import vector
from ftmanip.systems.signals import SIGNALS

# thresholds for the paper's Ta, Tc, Ttol (same as the targets of the corrected scenario)
THRESHOLDS = {"Ta": 1.0, "Tc": 0.5, "Ttol": 1e-2}
HOLD = 1.0


@dataclass(frozen=True)
class Windows:
    """Where each error is measured: from ``start`` (s) to the end of the run, after the time the
    paper's figures show it converging (Ta ~ 1 s, Tc ~ 4.2 s, Ttol ~ 8.5 s)."""

    tracking: float = 8.5      # max |x - xd| (and a sweep's default window)
    velocity: float = 5.0      # max |v_hat - v|, after the velocity observer's Tc
    disturbance: float = 2.0   # mean |taud_hat - tau_d|, after the disturbance observer's Ta
    command: float = 0.25      # the command's statistics, after the start-up hold (16)


WINDOWS = Windows()


def errors(result, signals=SIGNALS) -> dict:
    """Per-sample (n, 3) error arrays: tracking, velocity observer, disturbance observer (the
    last only for a controller that estimates the disturbance); ``signals``: the system's
    names (ftmanip.systems.description.SystemDescription.signals)."""
    s = signals
    out = {
        "tracking": np.abs(vector(result, s.x) - vector(result, s.xd)),
        "velocity": np.abs(vector(result, s.v_hat) - vector(result, s.v)),
    }
    if s.has(result, s.taud_hat):
        out["disturbance"] = np.abs(vector(result, s.taud_hat) - vector(result, s.tau_d))
    return out


def converged_time(t, err, threshold, hold=HOLD):
    """First T after which max_j err <= threshold until the end (None if never, or if fewer
    than ``hold`` seconds of run follow T)."""
    e = err.max(axis=1) if err.ndim == 2 else err
    bad = np.nonzero(~(e <= threshold))[0]
    if len(bad) == 0:
        T = float(t[0])
    elif bad[-1] == len(t) - 1:
        return None
    else:
        T = float(t[bad[-1] + 1])
    return T if t[-1] - T >= hold else None


@dataclass
class Summary:
    Ta: float | None
    Tc: float | None
    Ttol: float | None
    tracking_max: list          # max |x - x_d| on [WINDOWS.tracking, end] per joint
    velocity_max: list          # max |v_hat - v| on [WINDOWS.velocity, end]
    disturbance_mean: list | None  # mean |taud_hat - tau_d| on [WINDOWS.disturbance, end] (None: no estimate)

    def meets_targets(self) -> bool:
        return (max(self.tracking_max) <= 1e-2 and max(self.velocity_max) <= 0.5
                and (self.disturbance_mean is None or max(self.disturbance_mean) <= 1.0))


def summarize(result, signals=SIGNALS) -> Summary:
    t = result["time"]
    e = errors(result, signals)

    def window(name, t0, op):
        if name not in e:
            return None
        m = t >= t0
        return [float(v) for v in op(e[name][m], axis=0)] if m.any() else [float("nan")] * 3

    return Summary(
        Ta=converged_time(t, e["disturbance"], THRESHOLDS["Ta"]) if "disturbance" in e else None,
        Tc=converged_time(t, e["velocity"], THRESHOLDS["Tc"]),
        Ttol=converged_time(t, e["tracking"], THRESHOLDS["Ttol"]),
        tracking_max=window("tracking", WINDOWS.tracking, np.max),
        velocity_max=window("velocity", WINDOWS.velocity, np.max),
        disturbance_mean=window("disturbance", WINDOWS.disturbance, np.mean),
    )


def command_stats(result, t0: float = 0.0, signals=SIGNALS) -> dict:
    """Per joint, over t >= t0: peak |u|, RMS u, and the total variation of u per second
    (sum |u_{k+1} - u_k| / duration, a chattering measure: large when u switches)."""
    t = result["time"]
    m = t >= t0
    u = vector(result, signals.u)[m]
    duration = float(t[m][-1] - t[m][0]) if m.sum() > 1 else float("nan")
    return {"peak": np.abs(u).max(axis=0).tolist(), "rms": np.sqrt((u ** 2).mean(axis=0)).tolist(),
            "tv_per_s": (np.abs(np.diff(u, axis=0)).sum(axis=0) / duration).tolist()}
