"""The one tuning procedure (ftmanip.analysis.tuning) on the rows of a tuning sweep: the constraints, the
choice per joint group, the gains by the spec's own rule, and the shipped gains checked against it."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ftmanip.analysis import sweep, tuning
from ftmanip.core.layout import root


def synthetic_rows(spec, error, sat=lambda w, j: 0.0, tv=lambda w, j: 0.0, failed=lambda w: False):
    """One row per sample and system of ``spec``, with per-joint figures from the functions of
    the gain factor's value w (and joint j = 1..3)."""
    rows = []
    for p in spec.systems:
        for s in sweep.samples(spec, base={v: 1.0 for f in spec.factors for v in f.variables}):
            w = s["factors"]["omega"]
            r = {"system": sweep.system_name(p), "id": s["id"], "status": "failed" if failed(w) else "ok",
                 **{f"factor: {k}": v for k, v in s["factors"].items()}}
            for j in (1, 2, 3):
                r[f"tracking_max[{j}]"] = error(w, j) * s["factors"]["plant scale"]  # worst at +10 %
                r[f"sat_window[{j}]"] = sat(w, j)
                r[f"tv_u_per_s[{j}]"] = tv(w, j) * tuning.tv_bound()[j - 1]
            rows.append(r)
    return rows


@pytest.fixture(scope="module")
def pd():
    return sweep.load_spec(root() / "studies" / "tuning_pd.toml")


def test_the_least_worst_error_wins_per_joint_group_and_the_gains_follow_the_rule(pd):
    """Error falling with omega on joints 2, 3 and rising on joint 1: joint 1 takes the smallest
    omega, joints 2 and 3 the largest; kp = omega^2 and kd = 2 omega per joint."""
    rows = synthetic_rows(pd, lambda w, j: w * 1e-3 if j == 1 else 1.0 / w)
    assert tuning.per_joint(pd)
    chosen = tuning.choose(pd, rows)
    lo, hi = min(pd.factors[0].values), max(pd.factors[0].values)
    assert chosen[(1,)]["values"] == (lo,) and chosen[(2, 3)]["values"] == (hi,)
    assert chosen[(2, 3)]["error"][2] == pytest.approx(1.1 / hi)  # the worst design point
    assert chosen[(2, 3)]["runs"] == 6  # 3 plants x 2 systems
    g = tuning.gains(pd, chosen)
    assert g["controller.kp[1]"] == lo ** 2 and g["controller.kd[1]"] == 2 * lo
    assert g["controller.kp[3]"] == hi ** 2 and g["controller.kd[2]"] == 2 * hi


@pytest.mark.parametrize("constraint", ["sat", "tv", "failed", "unstable"])
def test_each_constraint_excludes_a_candidate(pd, constraint):
    """The best candidate of joints 2 and 3 (the largest omega) violates one constraint: the next
    one is chosen; a joint-2 violation does not exclude it for joint 1."""
    top = max(pd.factors[0].values)
    bad = dict(sat=dict(sat=lambda w, j: 0.9 if w == top and j == 2 else 0.0),
               tv=dict(tv=lambda w, j: 1.5 if w == top and j == 3 else 0.2),
               failed=dict(failed=lambda w: w == top), unstable={})[constraint]
    if constraint == "unstable":  # joint 2 never acquires at the best omega
        def error(w, j):
            return 3.0 if w == top and j == 2 else 1.0 / w
    else:
        def error(w, j):
            return 1.0 / w
    chosen = tuning.choose(pd, synthetic_rows(pd, error, **bad))
    second = sorted(pd.factors[0].values)[-2]
    assert chosen[(2, 3)]["values"] == (second,)
    if constraint != "failed":
        assert tuning.admissible(tuning.evaluate(pd, synthetic_rows(pd, error, **bad))[-1], (1,))


def test_no_admissible_candidate_chooses_nothing(pd):
    rows = synthetic_rows(pd, lambda w, j: 1.0 / w, sat=lambda w, j: 0.6)
    chosen = tuning.choose(pd, rows)
    assert chosen == {(1,): None, (2, 3): None} and tuning.gains(pd, chosen) == {}
    assert "joints 1: no admissible candidate" in tuning.table(pd, rows)


def test_the_tv_bound_is_a_full_range_sine_at_tv_hz():
    from ftmanip.systems.scenarios import CORRECTED

    c = CORRECTED.controller
    assert tuning.tv_bound()[0] == 2 * (c.u_upper[0] + c.u_lower[0]) * tuning.TV_HZ
    # the bound is the total variation of that sine, sampled at 1 kHz over 1 s
    amp = (c.u_upper[1] + c.u_lower[1]) / 2
    u = [amp * math.sin(2 * math.pi * tuning.TV_HZ * k * 1e-3) for k in range(1001)]
    assert sum(abs(b - a) for a, b in zip(u, u[1:])) == pytest.approx(tuning.tv_bound()[1], rel=1e-3)


def test_a_shipped_gain_that_differs_from_the_choice_is_an_error(pd):
    from ftmanip.models.computed_torque import OMEGA_N

    # rows whose choice is the shipped omega_n per group: the check passes; else it names the gain
    best = {1: OMEGA_N[0], 2: OMEGA_N[1], 3: OMEGA_N[2]}
    rows = synthetic_rows(pd, lambda w, j: abs(w - best[j]) + 1e-3)
    assert "`ssp/Manipulator_baseline.ssp` and `ssp/Manipulator_baseline_encoder.ssp` ship" in \
        tuning.check_shipped(pd, rows)
    rows = synthetic_rows(pd, lambda w, j: abs(w - (best[j] if j == 1 else 50.0)) + 1e-3)
    with pytest.raises(ValueError, match=r"Manipulator_baseline ships controller.kp\[2\] = 90000"):
        tuning.check_shipped(pd, rows)


def test_a_tie_goes_to_the_shipped_gains(pd):
    """Objectives within TIE of the best: the shipped omega_n wins (joint 1: 25 rad/s), not the
    slightly better one; outside the tie the better one wins."""
    from ftmanip.models.computed_torque import OMEGA_N

    def error(w, j, gap):
        return 1e-2 * (1.0 - gap * (w == 10.0))

    rows = synthetic_rows(pd, lambda w, j: error(w, j, 0.5 * tuning.TIE))
    chosen = tuning.choose(pd, rows)
    assert chosen[(1,)]["values"] == (OMEGA_N[0],) and chosen[(2, 3)]["values"] == (OMEGA_N[1],)
    rows = synthetic_rows(pd, lambda w, j: error(w, j, 2.0 * tuning.TIE))
    assert tuning.choose(pd, rows)[(1,)]["values"] == (10.0,)


def test_powers_need_one_finite_number_per_variable(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[[factor]]\nvariables = ["controller.kp[1]", "controller.kd[1]"]\npowers = [2]\ngrid = [10]\n')
    with pytest.raises(ValueError, match="factor 1: powers needs one finite number per variable"):
        sweep.load_spec(path)


def test_docs_check_of_a_tuning_block_writes_nothing(pd, tmp_path, monkeypatch):
    """``ftmanip docs --check`` on a tuning block: the sweep resumes from a copy of the kept table,
    outside ``results/``, which stays as it was; the text is the one a regeneration gives."""
    from ftmanip.analysis import sweep as sweep_package
    from ftmanip.build import project
    from ftmanip.models.computed_torque import OMEGA_N

    best = {1: OMEGA_N[0], 2: OMEGA_N[1], 3: OMEGA_N[2]}
    rows = synthetic_rows(pd, lambda w, j: abs(w - best[j]) + 1e-3)
    seen = []

    def fake_sweep(spec, output, **kw):
        seen.append((Path(output), Path(output).read_bytes() if Path(output).is_file() else None))
        return rows

    monkeypatch.setattr(sweep_package, "sweep", fake_sweep)
    monkeypatch.setattr(project, "build_all", lambda: iter(()))
    results = tmp_path / "results"
    results.mkdir()
    (results / "tuning_pd.parquet").write_bytes(b"the kept table")
    spec_path = root() / "studies" / "tuning_pd.toml"
    checked = tuning.markdown(spec_path, results=results, check=True)
    assert [p.name for p in results.iterdir()] == ["tuning_pd.parquet"]
    assert (results / "tuning_pd.parquet").read_bytes() == b"the kept table"
    (where, data), = seen
    assert results not in where.parents and data == b"the kept table"
    assert tuning.markdown(spec_path, results=results) == checked
    assert seen[-1][0] == results / "tuning_pd.parquet"
