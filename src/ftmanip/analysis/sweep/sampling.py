"""A sweep's samples: each one's factor values and the settings they make, reproducible one by one.

Grid factors span a cartesian product; the random factors are drawn ``samples`` times per grid
point, from a generator seeded by the seed, the grid point and the draw, so that a rerun with
more draws adds samples and keeps the others.  With a ``method`` the samples are instead the
design of that global sensitivity analysis (ftmanip.analysis.sensitivity analyses the rows), drawn with
SALib over the uniform factors: Saltelli's design for Sobol indices, Morris's trajectories.
"""

from __future__ import annotations

import itertools

import numpy as np

from ftmanip.analysis.sweep.spec import METHODS, check_systems, varied

MORRIS_LEVELS = 4  # the grid levels of Morris's trajectories


def base_values(spec) -> dict:
    """The SSP's value of every variable a relative factor scales ({"comp.var": value}), after
    checking the spec against its systems (ftmanip.analysis.sweep.spec.check_systems)."""
    return check_systems(spec)


def samples(spec, base: dict | None = None) -> list[dict]:
    """Every sample: {"id", "factors": {label: value}, "set": {"comp.var": value}, "step"}."""
    base = base_values(spec) if base is None else base
    out = []
    for i, values in _points(spec):
        settings, step = {}, None
        for f in spec.factors:
            for k, v in enumerate(f.variables):  # not i: that is the sample's id
                x = values[f.label] if f.powers is None else values[f.label] ** f.powers[k]
                x = x * base[v] if f.relative else x
                if f.weights is not None:
                    x *= f.weights[k]
                if v == "step":
                    step = x
                else:
                    settings[v] = x
        out.append({"id": i, "factors": values, "set": settings, "step": step})
    return out


def _points(spec):
    """(sample id, {factor: value}) of every sample: the design of a sensitivity method, or the grid
    points times the independent random draws."""
    if spec.method != "random":
        yield from enumerate(design(spec))
        return
    grid = [f for f in spec.factors if f.kind == "grid"]
    random = [f for f in spec.factors if f.kind != "grid"]
    points = list(itertools.product(*[f.values for f in grid])) or [()]
    # id = point + n_points draw: the samples of a sweep with fewer draws keep their ids and values
    for draw in range(spec.samples if random else 1):
        for p, point in enumerate(points):
            rng = np.random.default_rng([spec.seed, p, draw])
            values = dict(zip((f.label for f in grid), point))
            for f in random:
                a, b = f.values
                values[f.label] = float(rng.uniform(a, b) if f.kind == "uniform" else rng.normal(a, b))
            yield p + len(points) * draw, values


def problem(spec) -> dict:
    """The SALib problem of the spec's uniform factors."""
    fs = varied(spec)
    return {"num_vars": len(fs), "names": [f.label for f in fs], "bounds": [list(f.values) for f in fs]}


def design(spec) -> list[dict]:
    """The method's design: one {factor: value} per sample, in sample-id order (settings of
    single-level grid factors included)."""
    p = problem(spec)
    if spec.method == "sobol":
        from SALib.sample import sobol

        X = sobol.sample(p, spec.samples, calc_second_order=False, scramble=True, seed=spec.seed)
    elif spec.method == "morris":
        from SALib.sample import morris

        X = morris.sample(p, spec.samples, num_levels=MORRIS_LEVELS, seed=spec.seed)
    else:
        raise ValueError(f"method = {spec.method!r} is not allowed: must be one of {', '.join(map(repr, METHODS))}")
    fixed = {f.label: f.values[0] for f in spec.factors if f.kind == "grid"}
    return [{**fixed, **dict(zip(p["names"], map(float, x)))} for x in X]
