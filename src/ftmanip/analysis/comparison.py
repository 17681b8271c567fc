"""The per-controller comparison of a sweep: convergence times and command activity per system.

One table per sweep (``ftmanip.analysis.sweep.tables`` appends it), one row per system, medians over the
samples that ran, from the per-sample metrics of ``ftmanip.analysis.sweep.run_sample``:

* Ttol and T 1e-3: the time from which max_j abs(x - xd) stays at or below 1e-2 (1e-3) to the end
  (with at least 1 s left; ftmanip.analysis.metrics.converged_time), and how many samples never get there;
* peak and RMS command per joint, from the switch (16) on (t >= 0.25 s);
* the total variation of u per second per joint, the chattering measure;
* the share of the window's samples at an actuator limit (7) per joint (u != tau).
"""

from __future__ import annotations

import math

import numpy as np

from ftmanip.core import names


def _median(values) -> float:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.median(v)) if v else math.nan


def _time(rows, key) -> str:
    times = [r.get(key) for r in rows]
    never = sum(t is None for t in times)
    med = _median(times)
    text = "-" if math.isnan(med) else f"{med:.2f}"
    return f"{text} ({never} never)" if never else text


def _joints(rows, key, spec) -> str:
    vals = [_median([r.get(e) for r in rows]) for e in names.elements(key)]
    return " / ".join("-" if math.isnan(v) else format(v, spec) for v in vals)


def table(spec, rows: list) -> str:
    """Markdown: per system, medians of the convergence times and the command's activity."""
    from ftmanip.analysis.metrics import WINDOWS
    from ftmanip.analysis.sweep.spec import system_name

    first = system_name(spec.systems[0])
    by = {system_name(p): [] for p in spec.systems}
    for r in rows:
        if r.get("status") == "ok":
            by.setdefault(r.get("system") or first, []).append(r)
    lines = [f"Convergence and command activity (medians over the samples that ran; u from t = {WINDOWS.command:g} s on; "
             "joints 1 / 2 / 3):", "",
             "| system | Ttol (s) | T 1e-3 (s) | peak abs(u) | RMS u | total variation of u per s "
             "| share of the window at a limit |", "|---|---|---|---|---|---|---|"]
    for name, rs in by.items():
        lines.append(f"| {name} | {_time(rs, 'Ttol')} | {_time(rs, 'T_1e-3')} | {_joints(rs, 'peak_u', '.1f')} | "
                     f"{_joints(rs, 'rms_u', '.1f')} | {_joints(rs, 'tv_u_per_s', '.3g')} | "
                     f"{_joints(rs, 'sat_window', '.2f')} |")
    return "\n".join(lines)
