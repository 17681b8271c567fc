"""A sweep's tables: its summary (``ftmanip sweep`` prints it) and the Markdown of the docs'
``sweep SPEC`` blocks (statistics per system and level, why the misses miss, the convergence and
command tables of ftmanip.analysis.comparison, the sensitivity indices of ftmanip.analysis.sensitivity)."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

from ftmanip.analysis.metrics import WINDOWS
from ftmanip.analysis.sweep.execution import sweep
from ftmanip.analysis.sweep.spec import load_spec, system_name


def summary(rows: list, tolerance: float) -> str:
    """A Markdown table of a sweep: samples, failures, the success rate (max |x - xd| on the window
    <= tolerance) and the tracking error's median, 90th percentile and maximum; then the failure
    reasons, counted."""
    ok = [r for r in rows if r.get("status") == "ok"]
    err = np.array([r["tracking_max"] for r in ok]) if ok else np.array([np.nan])
    good = sum(bool(r.get("success")) for r in ok)
    lines = ["| samples | failed | success (<= %g) | median error | 90 %% | max |" % tolerance, "|---|---|---|---|---|---|",
             f"| {len(rows)} | {len(rows) - len(ok)} | {good}/{len(rows)} ({100 * good / max(len(rows), 1):.0f} %) | "
             f"{np.median(err):.2e} | {np.quantile(err, 0.9):.2e} | {np.max(err):.2e} |"]
    reasons = {}
    for r in rows:
        if r.get("status") != "ok":
            reasons[r.get("reason", "")] = reasons.get(r.get("reason", ""), 0) + 1
    for reason, n in sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0])):  # most first, then by reason
        lines.append(f"\n{n} failed: {reason}")
    return "\n".join(lines)


# --- the doc's tables (ftmanip docs: ``sweep SPEC`` blocks) ---------------------------------------

def _stats(rows: list) -> tuple:
    """(n, failed, successes, median, 90 %, max of tracking_max over the rows that ran)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    err = np.array([r["tracking_max"] for r in ok], float)
    good = sum(bool(r.get("success")) for r in ok)
    if not len(err):
        return len(rows), len(rows), 0, math.nan, math.nan, math.nan
    return len(rows), len(rows) - len(ok), good, float(np.median(err)), float(np.quantile(err, 0.9)), float(err.max())


def _rate(good: int, n: int) -> str:
    return f"{good}/{n} ({100 * good / n:.0f} %)" if n else "-"


def _e(v) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.2e}"


def _level(v) -> str:
    return f"{v:g}"


def _median(values) -> float:
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.median(values)) if values else math.nan


def _by_system(spec, rows) -> dict:
    first = system_name(spec.systems[0])
    out = {system_name(p): [] for p in spec.systems}
    for r in rows:
        out.setdefault(r.get("system") or first, []).append(r)
    return out


def tables(spec, rows: list) -> str:
    """The Markdown tables of a finished sweep: the summary per system; the success rate and error
    per level of each grid factor (one table per system and pair of levels for a two-factor grid);
    for random factors, their median value among the successes and the misses; then why the misses
    miss (worst joint, actuator limit active on the window, the disturbance estimate against beta0
    and its rate against beta1, the velocity observer's error), per system; then the convergence
    times and the command's activity per system (ftmanip.analysis.comparison)."""
    tol = spec.tolerance
    systems = _by_system(spec, rows)
    lines = [f"| system | samples | failed | success (<= {tol:g}) | median error | 90 % | max |",
             "|---|---|---|---|---|---|---|"]
    for name, rs in systems.items():
        n, failed, good, med, q90, mx = _stats(rs)
        lines.append(f"| {name} | {n} | {failed} | {_rate(good, n)} | {_e(med)} | {_e(q90)} | {_e(mx)} |")
    grid = [f for f in spec.factors if f.kind == "grid" and len(f.values) > 1]  # a single level is a setting
    random = [f for f in spec.factors if f.kind != "grid"]
    if len(grid) == 2 and not random:
        fa, fb = grid
        for name, rs in systems.items():
            cell = {(r[f"factor: {fa.label}"], r[f"factor: {fb.label}"]): r for r in rs}
            lines += ["", f"{name}: max abs(x - xd) on the window (worst joint; a miss in bold), {fa.label} "
                      f"(rows) against {fb.label} (columns):", "",
                      f"| {fa.label} | " + " | ".join(_level(b) for b in fb.values) + " |",
                      "|---|" + "---|" * len(fb.values)]
            for a in fa.values:
                cells = []
                for b in fb.values:
                    r = cell.get((a, b))
                    if r is None:
                        cells.append("")
                    elif r.get("status") != "ok":
                        cells.append("failed")
                    else:
                        text = f"{r['tracking_max']:.1e} (j{r.get('worst_joint')})"
                        cells.append(text if r.get("success") else f"**{text}**")
                lines.append(f"| {_level(a)} | " + " | ".join(cells) + " |")
    else:
        for f in grid:
            lines += ["", f"| {f.label} | " + " | ".join(f"{n}: success, max error" for n in systems) + " |",
                      "|---|" + "---|" * len(systems)]
            for v in f.values:
                cells = []
                for rs in systems.values():
                    n, _, good, _, _, mx = _stats([r for r in rs if r.get(f"factor: {f.label}") == v])
                    cells.append(f"{_rate(good, n)}, {_e(mx)}")
                lines.append(f"| {_level(v)} | " + " | ".join(cells) + " |")
    if random:
        lines += ["", "| factor | " + " | ".join(f"{n}: median among successes / misses" for n in systems) + " |",
                  "|---|" + "---|" * len(systems)]
        for f in random:
            cells = []
            for rs in systems.values():
                ok = [r for r in rs if r.get("status") == "ok"]
                hit = _median([r[f"factor: {f.label}"] for r in ok if r.get("success")])
                miss = _median([r[f"factor: {f.label}"] for r in ok if not r.get("success")])
                cells.append(f"{hit:.4g} / {miss:.4g}".replace("nan", "-"))
            lines.append(f"| {f.label} | " + " | ".join(cells) + " |")
    lines += ["", "Why the misses miss (medians over the misses, against the successes where both exist; "
              "limit: share of the window's samples with u != tau on the worst joint; estimate: max "
              "norm(taud_hat) from t_switch + 1 s on, over beta0; its rate over beta1; observer: max "
              f"abs(v_hat - v), t >= {WINDOWS.velocity:g}):", "",
              "| system | misses | worst joint 1 / 2 / 3 | limit active on the window | estimate / beta0 "
              "| rate / beta1 | velocity observer error |", "|---|---|---|---|---|---|---|"]
    for name, rs in systems.items():
        ok = [r for r in rs if r.get("status") == "ok"]
        miss = [r for r in ok if not r.get("success")]
        hit = [r for r in ok if r.get("success")]
        joints = [sum(r.get("worst_joint") == j for r in miss) for j in (1, 2, 3)]
        sat = [r.get(f"sat_window[{r.get('worst_joint')}]") for r in miss]
        n_sat = sum(bool(x) for x in sat if x is not None)

        def pair(key, bound=None):
            def ratio(r):
                v = r.get(key)
                b = r.get(bound) if bound else 1.0
                return None if v is None or not b else v / b
            a, b = _median([ratio(r) for r in miss]), _median([ratio(r) for r in hit])
            return f"{_e(a)} / {_e(b)}" if miss and hit else _e(a if miss else b)

        lines.append(f"| {name} | {len(miss)} of {len(ok)} | {' / '.join(map(str, joints))} | "
                     f"{n_sat} of {len(miss)} (median {_median(sat):.2f})".replace("nan", "-") + " | "
                     f"{pair('dist_hat_max', 'beta0')} | {pair('dist_hat_rate_max', 'beta1')} | "
                     f"{pair('velocity_err_max')} |")
    reasons = {}
    for r in rows:
        if r.get("status") != "ok":
            key = (r.get("system"), r.get("reason", ""))
            reasons[key] = reasons.get(key, 0) + 1
    for (name, reason), n in sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0])):  # not the rows' arrival order
        lines.append(f"\n{name}: {n} failed: {reason}")
    from ftmanip.analysis.comparison import table as comparison_table

    lines += ["", comparison_table(spec, rows)]
    if spec.method != "random":
        from ftmanip.analysis.sensitivity import tables as sensitivity_tables

        lines += ["", sensitivity_tables(spec, rows)]
    return "\n".join(lines)


def markdown(spec_path, results=None, figures=None, workers: int | None = None, check: bool = False) -> str:
    """Run (or resume) the sweep of ``spec_path`` and return its tables for the docs.

    Parameters
    ----------
    spec_path : path
        The spec, normally ``studies/NAME.toml`` of the checkout.
    results : path, optional
        Folder of the Parquet table ``<spec stem>.parquet`` (default: ``results/``, not committed).
        A finished table is reused: the sweep runs only the samples it does not hold.
    figures : path, optional
        Folder of the figures (default ``docs/figures/robustness/<spec stem>/``), two per system
        (ftmanip.analysis.plot.plot_sweep), ``<system>_sweep_error_distribution.png`` and
        ``<system>_sweep_success_map.png``.
    workers : int, optional
        Local worker processes (default: one per core).
    check : bool
        Write nothing (``ftmanip docs --check``): the table is resumed from a copy of the one in
        ``results`` and the figures are drawn into a temporary folder; the text is the same.

    Returns
    -------
    str
        The command line, the figures' links and the tables of :func:`tables`.
    """
    from ftmanip.core import layout
    from ftmanip.build.project import build_all
    from ftmanip.analysis.plot import plot_sweep

    import tempfile

    spec_path = Path(spec_path)
    root = layout.root()
    spec = load_spec(spec_path)
    stem = spec_path.stem
    results = Path(results) if results is not None else root / "results"
    figures = Path(figures) if figures is not None else root / "docs" / "figures" / "robustness" / stem
    list(build_all())  # the FMUs and SSPs current, as ftmanip sweep does (build_all is a generator)
    with tempfile.TemporaryDirectory(prefix="ftmanip-docs-check-") as scratch:
        if check:
            kept = results / f"{stem}.parquet"
            output, drawn = Path(scratch) / kept.name, Path(scratch) / "figures"
            if kept.is_file():
                shutil.copyfile(kept, output)
        else:
            results.mkdir(parents=True, exist_ok=True)
            output, drawn = results / f"{stem}.parquet", figures
        rows = sweep(spec, output, workers=workers, progress=False)
        written = []
        for p in spec.systems:
            written += [figures / f.name for f in plot_sweep(output, drawn, system=system_name(p),
                                                              prefix=f"{system_name(p)}_", tolerance=spec.tolerance)]

    def rel(p: Path) -> str:
        try:
            return p.resolve().relative_to(root).as_posix()
        except ValueError:
            return p.name

    n = spec.count()
    kinds = {"_sweep_success_map": "success map", "_sweep_error_distribution": "error distribution",
             "_sensitivity": "sensitivity indices"}

    def label(p: Path) -> str:
        end, kind = next((e, k) for e, k in kinds.items() if p.stem.endswith(e))
        return f"{p.stem.removesuffix(end)} {kind}"

    def href(p: Path) -> str:
        return Path(rel(p)).relative_to("docs").as_posix() if rel(p).startswith("docs/") else rel(p)

    links = ", ".join(f"[{label(p)}]({href(p)})" for p in written)
    head = (f"`ftmanip sweep {rel(spec_path)} --output results/{stem}.parquet --workers 2` "
            f"({n} samples on each of {len(spec.systems)} system(s); window "
            f"{list(spec.window) if spec.window else f'[{WINDOWS.tracking:g}, stop time]'}; figures: {links})")
    return head + "\n\n" + tables(spec, rows)
