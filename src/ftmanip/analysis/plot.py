"""PNG figures of a run, laid out like Chen et al. (IEEE Access 2018), Figs. 3-5.

One column per joint of the P-R-R arm (joint 1 prismatic: m, N; joints 2-3 revolute: rad, N.m),
one row per quantity. Figures are built with the object API (``matplotlib.figure.Figure``,
rendered by Agg), so no pyplot state, no screen and no global backend switch are involved.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ftmanip.core.files import atomic_path
from ftmanip.core.results import read_csv, vector
from ftmanip.systems.signals import SIGNALS as S

DPI = 120
FIGSIZE = (10, 7)
LOG_FLOOR = 1e-16
UNITS = {  # quantity kind -> unit of joints 1, 2, 3
    "pos": ("m", "rad", "rad"),
    "vel": ("m/s", "rad/s", "rad/s"),
    "force": ("N", "N.m", "N.m"),
}


def _abs_log(a: np.ndarray) -> np.ndarray:
    """|a| clipped away from zero for a log axis."""
    return np.maximum(np.abs(a), LOG_FLOOR)


def _joint_figure(path: Path, t: np.ndarray, title: str, rows) -> Path:
    """Save a figure with one column per joint and one row per entry of ``rows``.

    Each row is ``(ylabel, kind, curves, log)``: ``kind`` is a key of ``UNITS``, ``curves`` a list
    of ``(data (n, 3), label, plot kwargs)``, ``log`` a log-scale y axis.
    """
    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    axes = fig.subplots(len(rows), 3, sharex=True, squeeze=False)
    for r, (ylabel, kind, curves, log) in enumerate(rows):
        for j in range(3):
            ax = axes[r, j]
            for data, label, kw in curves:
                ax.plot(t, data[:, j], label=label, **kw)
            if log:
                ax.set_yscale("log")
            ax.set_ylabel(f"{ylabel} [{UNITS[kind][j]}]")
            ax.grid(True, which="major", alpha=0.3)
            if r == 0:
                ax.set_title(f"joint {j + 1} ({'prismatic' if j == 0 else 'revolute'})")
            if r == len(rows) - 1:
                ax.set_xlabel("time [s]")
        if len(curves) > 1:
            axes[r, 0].legend(fontsize="small", loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png")
    fig.clear()  # drop the artists now; the Figure is not registered anywhere else
    return path


def plot_results(csv_or_result, out_dir, prefix: str = "", limits: dict | None = None) -> list[Path]:
    """Write fig3_velocity, fig4_disturbance, fig5_tracking, tracking_error and commands PNGs.

    ``csv_or_result``: a results CSV path or a structured array with a ``time`` field and the
    columns of ``ftmanip.systems.inprocess.columns(CORRECTED)``. ``limits``: optional ``{'u_upper': [3], 'u_lower': [3]}``
    (magnitudes), drawn as dashed lines at +u_upper and -u_lower on the command figure.
    Returns the written paths.
    """
    if isinstance(csv_or_result, (str, os.PathLike)):
        res = read_csv(csv_or_result)
    else:
        res = np.asarray(csv_or_result)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = np.asarray(res["time"], dtype=float)
    V = lambda name: vector(res, name)  # noqa: E731
    x, xd, v, v_hat = V(S.x), V(S.xd), V(S.v), V(S.v_hat)
    tau_d, u, tau = V(S.tau_d), V(S.u), V(S.tau)
    has_estimate = S.has(res, S.taud_hat)  # the baseline controller has none

    est = {"color": "C1", "ls": "--"}   # estimates / references: dashed orange
    true = {"color": "C0"}
    cmd_curves = [(tau, r"$\tau$ (before saturation)", {"color": "C0", "alpha": 0.35}),
                  (u, "$u$", {"color": "C0"})]
    if limits is not None:
        n = len(t)
        cmd_curves += [
            (np.broadcast_to(np.asarray(limits["u_upper"], float), (n, 3)), "$+u_{upper}$",
             {"color": "k", "ls": "--", "lw": 0.8}),
            (np.broadcast_to(-np.asarray(limits["u_lower"], float), (n, 3)), "$-u_{lower}$",
             {"color": "0.4", "ls": "--", "lw": 0.8}),
        ]

    figures = {
        "fig3_velocity": ("Velocity estimation (Fig. 3)", [
            ("velocity", "vel", [(v, "$v$", true), (v_hat, r"$\hat v$", est)], False),
            (r"$|\hat v - v|$", "vel", [(_abs_log(v_hat - v), None, true)], True),
        ]),
        "fig4_disturbance": ("Disturbance estimation (Fig. 4)", [
            ("disturbance", "force", [(tau_d, r"$\tau_d$", true)]
             + ([(V(S.taud_hat), r"$\hat\tau_d$", est)] if has_estimate else []), False),
        ]),
        "fig5_tracking": ("Trajectory tracking (Fig. 5)", [
            ("position", "pos", [(x, "$x$", true), (xd, "$x_d$", est)], False),
        ]),
        "tracking_error": ("Tracking error", [
            (r"$|x - x_d|$", "pos", [(_abs_log(x - xd), None, true)], True),
        ]),
        "commands": ("Control commands", [("command", "force", cmd_curves, False)]),
    }
    return [_joint_figure(out / f"{prefix}{name}.png", t, title, rows)
            for name, (title, rows) in figures.items()]


def _ranks(x) -> np.ndarray:
    """Ranks 0..n-1, ties sharing their mean rank."""
    _, inverse, counts = np.unique(np.asarray(x, float), return_inverse=True, return_counts=True)
    ends = np.cumsum(counts)
    return ((ends - counts + ends - 1) / 2.0)[inverse]


def map_axes(rows: list, factors: list) -> list:
    """The factor columns a success map plots, at most two: among those that vary over ``rows``,
    the ones of most influence on the error (absolute Spearman correlation with max |x - xd|, a
    failed sample counting as the worst).  A factor that is the same in every sample (a setting) is
    never an axis."""
    err = [r["tracking_max"] if r.get("status") == "ok" and r.get("tracking_max") is not None else np.inf
           for r in rows]
    varying = []
    for f in factors:
        values = [r.get(f) for r in rows]
        if any(v is None for v in values) or len(set(values)) < 2:
            continue
        a, b = _ranks(values), _ranks(err)
        sa, sb = a.std(), b.std()
        influence = abs(float(np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb))) if sa > 0 and sb > 0 else 0.0
        varying.append((-influence, factors.index(f), f))
    return [f for _, _, f in sorted(varying)[:2]]


def plot_sweep(path, out_dir, system: str | None = None, prefix: str = "", tolerance: float = 1e-2) -> list[Path]:
    """Figures of a sweep table (``ftmanip sweep``): the distribution of the tracking error
    (log10 of max |x - xd| on the window, failed samples apart), and the success map over the two
    varying factors of most influence on the error (:func:`map_axes`; one such factor: it against
    the error); for a sensitivity design (ftmanip.analysis.sensitivity), the indices as a bar chart per
    system.  ``system``: only the rows of that system
    (a sweep over several); ``prefix`` starts the file names.  Returns the written paths."""
    import pyarrow.parquet as pq

    t = pq.read_table(path)
    rows = t.to_pylist()
    if system is not None:
        rows = [r for r in rows if r.get("system", system) == system]
    tol = tolerance
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    factors = [c for c in t.column_names if c.startswith("factor: ")]
    ok = [r for r in rows if r.get("status") == "ok"]
    written = []

    fig = Figure(figsize=(7, 4.5), dpi=DPI)
    ax = fig.subplots()
    err = np.array([max(r["tracking_max"], LOG_FLOOR) for r in ok])
    if len(err):
        ax.hist(np.log10(err), bins=min(40, max(5, len(err) // 3)), color="C0")
    ax.axvline(np.log10(tol), color="k", ls="--", lw=0.8, label=f"tolerance {tol:g}")
    ax.set_xlabel("log10 max |x - x_d| on the window")
    ax.set_ylabel("samples")
    ax.set_title(f"{system + ': ' if system else ''}{len(ok)} samples ran, {len(rows) - len(ok)} failed, "
                 f"{sum(bool(r['success']) for r in ok)} within the tolerance")
    ax.legend(fontsize="small")
    fig.tight_layout()
    with atomic_path(out / f"{prefix}sweep_error_distribution.png") as tmp:
        fig.savefig(tmp, format="png")
    written.append(out / f"{prefix}sweep_error_distribution.png")

    axes = map_axes(rows, factors)
    if axes:
        fig = Figure(figsize=(7, 5), dpi=DPI)
        ax = fig.subplots()
        fx = axes[0]
        fy = axes[1] if len(axes) > 1 else None
        for label, sel, style in (("within tolerance", [r for r in ok if r["success"]], dict(color="C2", marker="o")),
                                  ("outside", [r for r in ok if not r["success"]], dict(color="C3", marker="x")),
                                  ("failed", [r for r in rows if r.get("status") != "ok"], dict(color="k", marker="s"))):
            if sel:
                y = [r[fy] for r in sel] if fy else [max(r.get("tracking_max") or tol, LOG_FLOOR) for r in sel]
                ax.scatter([r[fx] for r in sel], y, label=label, s=18, **style)
        ax.set_xlabel(fx.removeprefix("factor: "))
        ax.set_ylabel(fy.removeprefix("factor: ") if fy else "max |x - x_d| on the window")
        if not fy:
            ax.set_yscale("log")
        ax.legend(fontsize="small")
        ax.set_title(f"{system + ': ' if system else ''}success map")
        fig.tight_layout()
        with atomic_path(out / f"{prefix}sweep_success_map.png") as tmp:
            fig.savefig(tmp, format="png")
        written.append(out / f"{prefix}sweep_success_map.png")
    from ftmanip.analysis import sensitivity

    spec = sensitivity.spec_of(t)
    if spec is not None:  # a sobol or morris design: the indices, one bar chart per system
        written += sensitivity.plot(spec, rows, out, prefix=prefix.removesuffix(f"{system}_") if system else prefix,
                                    systems=None if system is None else [system])
    return written
