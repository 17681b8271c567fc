"""Global sensitivity analysis of a sweep: ``method = "sobol"`` or ``method = "morris"`` in a spec.

A sweep spec (ftmanip.analysis.sweep) normally draws its random factors independently.  With a method, the
samples are instead the design of that method, drawn with SALib (J. Herman, W. Usher, "SALib: an
open-source Python library for sensitivity analysis", JOSS 2017; T. Iwanaga, W. Usher,
J. Herman, "Toward SALib 2.0", Socio-Environmental Systems Modelling 2022) over the spec's
uniform factors, and the analysis reports how much each factor drives the tracking error:

* ``sobol``: Saltelli's design for the first-order and total Sobol indices (A. Saltelli et al.,
  "Variance based sensitivity analysis of model output", Computer Physics Communications 181,
  2010), ``samples`` = N base samples (a power of 2), N (D + 2) runs per system for D factors;
  S1 is the share of the output's variance that a factor explains alone, ST the share it takes
  part in (with interactions);
* ``morris``: Morris's elementary effects (M. D. Morris, Technometrics 33, 1991; mu* of
  F. Campolongo, J. Cariboni, A. Saltelli, Environmental Modelling & Software 22, 2007),
  ``samples`` = r trajectories, r (D + 1) runs per system; mu* the mean absolute effect of a
  factor over its range, sigma the spread of the effects (nonlinearity and interactions).

The output analysed is log10 of the worst tracking error on the window (``tracking_max``): the
errors span decades, and a variance of the error itself would be the variance of its few worst
samples.  A sample that failed (diverged) counts as the worst finite error of its system.  The
samples are the Parquet rows of the sweep (resumable like any sweep: the design is fixed by the
spec, the sample id is the design row), the indices are computed from them, with bootstrap
confidence intervals (95 %).

Only uniform factors take part; a grid factor with one level is a setting (as in any sweep); other
factors are refused with a one-line error.
"""

from __future__ import annotations

import math

import numpy as np

from ftmanip.analysis.sweep.sampling import MORRIS_LEVELS, design, problem
from ftmanip.analysis.sweep.spec import METHODS, system_name

CONF_LEVEL = 0.95
RESAMPLES = 200


def log_error(row) -> float | None:
    """The default output: log10 of the worst tracking error on the window (None if failed)."""
    v = row.get("tracking_max")
    ok = row.get("status") == "ok" and v is not None and math.isfinite(v) and v > 0
    return math.log10(v) if ok else None


def indices(spec, rows: list, output=log_error) -> dict:
    """Per system, the indices of each varied factor with their confidence intervals.

    Parameters
    ----------
    spec : ftmanip.analysis.sweep.Spec
        A spec with ``method`` "sobol" or "morris".
    rows : list of dict
        The sweep's rows (``system``, ``id``, ...); every design row of a system must be there.
    output : callable
        row -> the analysed value, or None for a failed sample (counted as the worst value).

    Returns
    -------
    dict
        {system: {"n": runs, "failed": count, "names": [...], and "S1", "S1_conf", "ST",
        "ST_conf" (sobol) or "mu_star", "mu_star_conf", "sigma" (morris): lists per name}};
        a system with missing rows maps to {"n": ..., "missing": count}.
    """
    p = problem(spec)
    X = np.array([[pt[n] for n in p["names"]] for pt in design(spec)])
    out = {}
    for ssp in spec.systems:
        name = system_name(ssp)
        by_id = {r["id"]: r for r in rows if (r.get("system") or name) == name}
        missing = sum(i not in by_id for i in range(len(X)))
        if missing:
            out[name] = {"n": len(X), "missing": missing}
            continue
        y = [output(by_id[i]) for i in range(len(X))]
        finite = [v for v in y if v is not None]
        worst = max(finite) if finite else 0.0
        Y = np.array([worst if v is None else v for v in y])
        res = {"n": len(X), "failed": len(y) - len(finite), "names": list(p["names"])}
        if spec.method == "sobol":
            from SALib.analyze import sobol

            s = sobol.analyze(p, Y, calc_second_order=False, num_resamples=RESAMPLES, conf_level=CONF_LEVEL,
                              seed=spec.seed)
            keys = ("S1", "S1_conf", "ST", "ST_conf")
        else:
            from SALib.analyze import morris

            s = morris.analyze(p, X, Y, num_resamples=RESAMPLES, conf_level=CONF_LEVEL, num_levels=MORRIS_LEVELS,
                               seed=spec.seed)
            keys = ("mu_star", "mu_star_conf", "sigma")
        res.update({k: [float(v) for v in np.asarray(s[k])] for k in keys})
        out[name] = res
    return out


def tables(spec, rows: list) -> str:
    """Markdown: per system, each factor's indices with their 95 % confidence intervals, factors
    in decreasing order of ST (sobol) or mu* (morris)."""
    result = indices(spec, rows)
    what = ("first-order S1 and total ST Sobol indices" if spec.method == "sobol"
            else "Morris mu* (mean absolute elementary effect) and sigma")
    lines = [f"Global sensitivity of log10 max abs(x - xd) on the window: {what}, +- the half-width of the "
             f"{100 * CONF_LEVEL:.0f} % bootstrap confidence interval ({spec.method}, SALib):"]
    for name, res in result.items():
        lines.append("")
        if "missing" in res:
            lines.append(f"{name}: {res['missing']} of {res['n']} samples missing; rerun the sweep to finish it")
            continue
        lines.append(f"{name} ({res['n']} runs, {res['failed']} failed):")
        lines.append("")
        if spec.method == "sobol":
            lines += ["| factor | S1 | ST |", "|---|---|---|"]
            order = sorted(range(len(res["names"])), key=lambda i: -res["ST"][i])
            lines += [f"| {res['names'][i]} | {res['S1'][i]:.3f} +- {res['S1_conf'][i]:.3f} | "
                      f"{res['ST'][i]:.3f} +- {res['ST_conf'][i]:.3f} |" for i in order]
        else:
            lines += ["| factor | mu* (decades) | sigma |", "|---|---|---|"]
            order = sorted(range(len(res["names"])), key=lambda i: -res["mu_star"][i])
            lines += [f"| {res['names'][i]} | {res['mu_star'][i]:.3f} +- {res['mu_star_conf'][i]:.3f} | "
                      f"{res['sigma'][i]:.3f} |" for i in order]
    return "\n".join(lines)


def plot(spec, rows: list, out_dir, prefix: str = "", systems=None) -> list:
    """One bar chart per system (of ``systems``, default all) of the indices with their confidence
    intervals, ``<prefix><system>_sensitivity.png``; returns the written paths."""
    from pathlib import Path

    from matplotlib.figure import Figure

    from ftmanip.core.files import atomic_path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, res in indices(spec, rows).items():
        if "missing" in res or (systems is not None and name not in systems):
            continue
        names = res["names"]
        x = np.arange(len(names))
        fig = Figure(figsize=(max(5.0, 0.9 * len(names) + 2), 4), dpi=110)
        ax = fig.subplots()
        if spec.method == "sobol":
            ax.bar(x - 0.2, res["S1"], 0.4, yerr=res["S1_conf"], capsize=3, label="first order S1")
            ax.bar(x + 0.2, res["ST"], 0.4, yerr=res["ST_conf"], capsize=3, label="total ST")
            ax.set_ylabel("Sobol index of log10 max |x - x_d|")
        else:
            ax.bar(x - 0.2, res["mu_star"], 0.4, yerr=res["mu_star_conf"], capsize=3, label="mu*")
            ax.bar(x + 0.2, res["sigma"], 0.4, label="sigma")
            ax.set_ylabel("elementary effect on log10 max |x - x_d|")
        ax.set_xticks(x, names, rotation=30, ha="right", fontsize="small")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.legend(fontsize="small")
        ax.set_title(f"{name}: {spec.method} ({res['n']} runs)")
        fig.tight_layout()
        path = out / f"{prefix}{name}_sensitivity.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png")
        written.append(path)
    return written


def spec_of(table):
    """The spec a sweep table was written with (its metadata), or None if it names no
    sensitivity method."""
    import tempfile
    from pathlib import Path

    from ftmanip.analysis.sweep.spec import load_spec

    text = (table.schema.metadata or {}).get(b"ftmanip.sweep.spec", b"").decode()
    if "method" not in text:
        return None
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "spec.toml"
        path.write_text(text)
        spec = load_spec(path)
    return spec if spec.method in METHODS else None
