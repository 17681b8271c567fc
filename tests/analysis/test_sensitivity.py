"""Global sensitivity analysis (ftmanip.analysis.sensitivity) through the sweep's spec, design and rows:
Sobol indices of the Ishigami function against their known values, a factor that does nothing,
Morris screening, the spec checks, the tables and the bar charts."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("SALib")

from ftmanip.analysis import sensitivity, sweep  # noqa: E402
from ftmanip.analysis.sweep import Factor, Spec  # noqa: E402

A, B = 7.0, 0.1  # the Ishigami function's usual constants
# its indices (T. Ishigami, T. Homma 1990; A. Saltelli et al., "Global Sensitivity Analysis: The
# Primer", Wiley 2008): V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2
_V = A ** 2 / 8 + B * math.pi ** 4 / 5 + B ** 2 * math.pi ** 8 / 18 + 0.5
_V1 = 0.5 * (1 + B * math.pi ** 4 / 5) ** 2
_V2 = A ** 2 / 8
_V13 = B ** 2 * math.pi ** 8 * (1 / 18 - 1 / 50)
S1 = {"x1": _V1 / _V, "x2": _V2 / _V, "x3": 0.0, "idle": 0.0}
ST = {"x1": (_V1 + _V13) / _V, "x2": _V2 / _V, "x3": _V13 / _V, "idle": 0.0}


def ishigami(x1, x2, x3):
    return math.sin(x1) + A * math.sin(x2) ** 2 + B * x3 ** 4 * math.sin(x1)


def spec(method, samples, seed=3):
    pi = math.pi
    factors = tuple(Factor(n, (f"plant.{n}",), "uniform", (-pi, pi)) for n in ("x1", "x2", "x3", "idle"))
    factors += (Factor("setting", ("plant.s",), "grid", (0.5,)),)
    return Spec(Path("ishigami.ssp"), factors, samples, seed, method=method)


def rows_of(sp):
    """The sweep's rows for the design, the output in ``y`` (``idle`` does nothing)."""
    out = []
    for s in sweep.samples(sp, base={}):
        f = s["factors"]
        assert f["setting"] == 0.5 and s["set"]["plant.s"] == 0.5
        out.append({"system": "ishigami", "id": s["id"], "status": "ok",
                    "y": ishigami(f["x1"], f["x2"], f["x3"]), **{f"factor: {k}": v for k, v in f.items()}})
    return out


def test_sobol_indices_of_ishigami_agree_with_the_known_values_within_their_intervals():
    sp = spec("sobol", 1024)
    rows = rows_of(sp)
    assert len(rows) == 1024 * (4 + 2)  # Saltelli's design without second order: N (D + 2)
    res = sensitivity.indices(sp, rows, output=lambda r: r["y"])["ishigami"]
    assert res["names"] == ["x1", "x2", "x3", "idle"] and res["failed"] == 0
    for i, n in enumerate(res["names"]):
        assert abs(res["S1"][i] - S1[n]) <= res["S1_conf"][i], (n, res["S1"][i], S1[n], res["S1_conf"][i])
        assert abs(res["ST"][i] - ST[n]) <= res["ST_conf"][i], (n, res["ST"][i], ST[n], res["ST_conf"][i])
        assert res["S1_conf"][i] < 0.1 and res["ST_conf"][i] < 0.1  # intervals that say something
    # the factor that does nothing: both indices near zero, the others clearly not
    assert abs(res["S1"][3]) < 0.02 and abs(res["ST"][3]) < 0.01
    assert min(res["ST"][:3]) > 0.2


def test_morris_screening_finds_the_factor_that_does_nothing():
    sp = spec("morris", 40)
    rows = rows_of(sp)
    assert len(rows) == 40 * (4 + 1)
    res = sensitivity.indices(sp, rows, output=lambda r: r["y"])["ishigami"]
    mu = dict(zip(res["names"], res["mu_star"]))
    assert mu["idle"] == 0.0 and dict(zip(res["names"], res["sigma"]))["idle"] == 0.0
    assert min(mu["x1"], mu["x2"], mu["x3"]) > 1.0
    assert all(c >= 0.0 for c in res["mu_star_conf"])


def test_a_sweep_with_a_design_is_resumable_and_reported(tmp_path):
    """Rows are keyed by design row: a table missing rows reports them, a failed run counts as
    the worst error; the sweep's tables carry the indices; the plot is one bar chart."""
    sp = spec("sobol", 16)
    rows = rows_of(sp)
    for r in rows:  # as run_sample writes them: the default output is log10 tracking_max
        r["tracking_max"] = 10.0 ** (-3 + 0.1 * r["y"])
        r["success"] = r["tracking_max"] <= 1e-2
    assert sensitivity.indices(sp, rows[:-3])["ishigami"] == {"n": len(rows), "missing": 3}
    rows[5].update(status="failed", tracking_max=None)
    res = sensitivity.indices(sp, rows)["ishigami"]
    assert res["failed"] == 1 and res["n"] == 16 * 6
    text = sweep.tables(sp, rows)
    assert "first-order S1 and total ST Sobol indices" in text and "| x2 |" in text
    assert text.index("| x2 |") < text.index("| idle |")  # ordered by ST
    written = sensitivity.plot(sp, rows, tmp_path)
    assert [p.name for p in written] == ["ishigami_sensitivity.png"] and written[0].stat().st_size > 5000


@pytest.mark.parametrize("body, words", [
    ('method = "fast"', ["method = 'fast'", "'sobol'", "'morris'"]),
    ('method = "sobol"\nsamples = 12\n[[factor]]\nvariable = "plant.m1"\nuniform = [0.9, 1.1]',
     ["samples = 12", "power of 2"]),
    ('method = "morris"\n[[factor]]\nvariable = "plant.m1"\nnormal = [1.0, 0.1]', ["plant.m1", "uniform"]),
    ('method = "sobol"\nsamples = 8\n[[factor]]\nvariable = "plant.m1"\ngrid = [0.9, 1.1]', ["plant.m1", "uniform"]),
    ('method = "sobol"\nsamples = 8', ["at least one uniform factor"]),
])
def test_bad_sensitivity_specs_are_refused_in_one_line(tmp_path, body, words):
    path = tmp_path / "s.toml"
    path.write_text(body + "\n")
    with pytest.raises(ValueError) as exc:
        sweep.load_spec(path)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, (w, msg)


def test_a_design_spec_loads_with_its_own_digest(tmp_path):
    path = tmp_path / "s.toml"
    text = '[[factor]]\nname = "m"\nvariable = "plant.m1"\nuniform = [0.9, 1.1]\nrelative = true\n'
    path.write_text('method = "morris"\nsamples = 3\n' + text)
    sp = sweep.load_spec(path)
    assert sp.method == "morris"
    ids = [s["id"] for s in sweep.samples(sp, base={"plant.m1": 1.0})]
    assert ids == list(range(3 * 2))
    values = np.array([s["set"]["plant.m1"] for s in sweep.samples(sp, base={"plant.m1": 1.0})])
    assert values.min() >= 0.9 - 1e-12 and values.max() <= 1.1 + 1e-12
    path.write_text(text)
    assert sweep.load_spec(path).digest != sp.digest  # a design is another sweep


def test_ftmanip_plot_of_a_design_table_draws_the_indices(tmp_path, monkeypatch):
    """A sweep table written with a morris spec (its metadata): plot_sweep, which ``ftmanip plot``
    calls for a Parquet file, adds one bar chart of the indices per system."""
    from ftmanip.analysis.plot import plot_sweep

    path = tmp_path / "s.toml"
    path.write_text('systems = ["a.ssp", "b.ssp"]\nmethod = "morris"\nsamples = 4\nseed = 2\n'
                    '[[factor]]\nname = "x1"\nvariable = "plant.m1"\nuniform = [0.0, 1.0]\n'
                    '[[factor]]\nname = "idle"\nvariable = "plant.m2"\nuniform = [0.0, 1.0]\n')
    sp = sweep.load_spec(path)
    rows = []
    for name in ("a", "b"):
        for s in sweep.samples(sp, base={}):
            e = 10.0 ** (-3 - s["factors"]["x1"] * (2 if name == "a" else 1))
            rows.append({"system": name, "id": s["id"], "status": "ok", "tracking_max": e, "success": True,
                         **{f"factor: {k}": v for k, v in s["factors"].items()}})
    monkeypatch.setattr(sweep.storage, "build_ids", lambda ssp: {})  # no SSPs here
    table = tmp_path / "s.parquet"
    sweep.write_table(rows, table, sp, sources={})  # no SSPs to digest here
    written = plot_sweep(table, tmp_path / "fig")
    assert {p.name for p in written if "sensitivity" in p.name} == {"a_sensitivity.png", "b_sensitivity.png"}
    only_b = plot_sweep(table, tmp_path / "fig_b", system="b", prefix="b_")
    assert [p.name for p in only_b if "sensitivity" in p.name] == ["b_sensitivity.png"]
    res = sensitivity.indices(sp, rows)
    assert res["a"]["mu_star"][0] == pytest.approx(2 * res["b"]["mu_star"][0]) and res["a"]["mu_star"][1] == 0.0


@pytest.mark.parametrize("method, samples", [("sobol", 8), ("sobol", 4), ("morris", 3), ("morris", 5)])
@pytest.mark.parametrize("factors", [1, 3])
def test_the_spec_counts_the_rows_of_its_design(tmp_path, method, samples, factors):
    """Spec.count (which the limits and the docs use, without drawing) is the length of the design
    SALib draws: N (D + 2) for Saltelli's without second-order terms, r (D + 1) for Morris's; a
    single-level grid (a setting) adds no dimension."""
    body = "".join(f'[[factor]]\nname = "f{i}"\nvariable = "plant.m{i + 1}"\nuniform = [0.9, 1.1]\n'
                   for i in range(factors))
    path = tmp_path / "s.toml"
    path.write_text(f'method = "{method}"\nsamples = {samples}\n' + body
                    + '[[factor]]\nname = "set"\nvariable = "plant.m3"\ngrid = [1.0]\n' * (factors < 3))
    sp = sweep.load_spec(path)
    assert sp.count() == len(sweep.design(sp)) == len(sweep.samples(sp, base={}))
