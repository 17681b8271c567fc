"""What the robustness studies add (docs/robustness.md): sweeps over several systems with the
same draws, factor weights, ``sweep.markdown`` for the docs' generated blocks, the robust scenario
(differing from the corrected one exactly in R1-R2) and its SSP."""

from __future__ import annotations

import dataclasses
import math

import pyarrow.parquet as pq
import pytest

from ftmanip.build import ssp
from ftmanip.analysis import sweep
from ftmanip.core import layout
from ftmanip.models.plant import Plant, PlantParams
from ftmanip.systems.scenarios import CORRECTED, ROBUST
from ftmanip.analysis.studies import FRICTION
from ftmanip.models.encoder import ENCODER
from ftmanip.systems.catalogue import QUANTIZING_ENCODER, SYSTEMS
from ftmanip.systems.description import ComponentDescription, with_params, with_sensor

TWO = f"""
systems = ["{layout.ssp_dir() / 'Manipulator_corrected.ssp'}", "{layout.ssp_dir() / 'Manipulator_baseline.ssp'}"]
stop_time = 0.4
window = [0.3, 0.4]
samples = 1
seed = 5

[[factor]]
name = "masses"
variables = ["plant.m1", "plant.m2", "plant.m3"]
grid = [1.0, 1.1]
relative = true

[[factor]]
name = "friction level"
variables = ["plant.friction_coulomb[1]", "plant.friction_viscous[1]"]
weights = [2.0, 3.0]
uniform = [0.5, 1.0]
"""


def spec_file(tmp_path, text=TWO):
    p = tmp_path / "two.toml"
    p.write_text(text)
    return p


def test_weights_and_systems_in_the_spec(tmp_path):
    spec = sweep.load_spec(spec_file(tmp_path))
    assert [sweep.system_name(p) for p in spec.systems] == ["Manipulator_corrected", "Manipulator_baseline"]
    s = sweep.samples(spec, base={"plant.m1": 1.0, "plant.m2": 1.0, "plant.m3": 1.0})
    assert [x["id"] for x in s] == [0, 1]
    for x in s:
        level = x["factors"]["friction level"]
        assert 0.5 <= level <= 1.0
        assert x["set"]["plant.friction_coulomb[1]"] == level * 2.0
        assert x["set"]["plant.friction_viscous[1]"] == level * 3.0


@pytest.mark.parametrize("extra, message", [
    ('ssp = "ssp/Manipulator_corrected.ssp"\n', "give ssp or systems, not both"),
])
def test_bad_system_lists_are_refused(tmp_path, extra, message):
    with pytest.raises(ValueError, match=message):
        sweep.load_spec(spec_file(tmp_path, extra + TWO))


def test_bad_weights_are_refused(tmp_path):
    with pytest.raises(ValueError, match="weights needs one finite number per variable"):
        sweep.load_spec(spec_file(tmp_path, TWO.replace("weights = [2.0, 3.0]", "weights = [2.0]")))


def test_markdown_runs_both_systems_on_the_same_draws(built, tmp_path):
    spec_path = spec_file(tmp_path)
    md = sweep.markdown(spec_path, results=tmp_path / "results", figures=tmp_path / "figures", workers=2)
    rows = pq.read_table(tmp_path / "results" / "two.parquet").to_pylist()
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    assert sorted((r["system"], r["id"]) for r in rows) == sorted((n, i) for n in ("Manipulator_corrected",
                                                                               "Manipulator_baseline") for i in (0, 1))
    by = {}
    for r in rows:
        by.setdefault(r["id"], {})[r["system"]] = r
    for pair in by.values():   # the same draw on each system
        a, b = pair["Manipulator_corrected"], pair["Manipulator_baseline"]
        assert a["factor: friction level"] == b["factor: friction level"] and a["factor: masses"] == b["factor: masses"]
    assert "| Manipulator_corrected | 2 | 0 |" in md and "| Manipulator_baseline | 2 | 0 |" in md
    assert "| masses |" in md and "Why the misses miss" in md
    for name in ("Manipulator_corrected", "Manipulator_baseline"):
        assert (tmp_path / "figures" / f"{name}_sweep_error_distribution.png").is_file()
        assert (tmp_path / "figures" / f"{name}_sweep_success_map.png").is_file()
    assert all(r["beta0"] == 5.0 for r in rows if r["system"] == "Manipulator_corrected")
    assert all(0.0 <= r["sat_window[1]"] <= 1.0 and r["worst_joint"] in (1, 2, 3) for r in rows)
    # a second call resumes: nothing left to run, the same tables
    assert sweep.markdown(spec_path, results=tmp_path / "results", figures=tmp_path / "figures") == md


def test_robust_differs_from_corrected_exactly_in_r1_r2():
    assert ROBUST.plant == CORRECTED.plant and ROBUST.trajectory == CORRECTED.trajectory
    assert (ROBUST.step, ROBUST.stop_time) == (CORRECTED.step, CORRECTED.stop_time)
    a, b = dataclasses.asdict(CORRECTED.controller), dataclasses.asdict(ROBUST.controller)
    assert {k for k in a if a[k] != b[k]} == {"u_upper", "u_lower", "beta0", "beta1"}
    assert b["u_upper"][1:] == a["u_upper"][1:] and b["u_lower"][1:] == a["u_lower"][1:]
    assert b["u_upper"][0] > a["u_upper"][0] and b["u_lower"][0] > a["u_lower"][0]
    assert [k for k, _ in ROBUST.changes] == [k for k, _ in CORRECTED.changes] + ["R1", "R2"]
    # the bounds of (2) for twice Section V's disturbance hold along the reference
    bound = math.sqrt(3) * (2 * 2 + 0.2 * 1.0)
    assert b["beta0"] >= bound and b["beta1"] >= math.sqrt(3) * (2 * 1 + 0.2 * 8)


def test_robust_systems_validate(built):
    for name in ("Manipulator_robust", "Manipulator_robust_encoder", "Manipulator_baseline_encoder"):
        assert ssp.validate_ssp(ssp.ssp_path(SYSTEMS[name])) == [], name
    r, c = SYSTEMS["Manipulator_robust"], SYSTEMS["Manipulator_corrected"]
    assert r.component("plant") == c.component("plant") and r.connections == c.connections
    assert SYSTEMS["Manipulator_robust_encoder"].component("encoder").params == QUANTIZING_ENCODER


def test_with_sensor_keeps_a_changed_plant():
    heavier = with_params(SYSTEMS["Manipulator_corrected"], "plant", manipulator={"m1": 1.1})
    both = with_sensor(heavier, ComponentDescription("encoder", ENCODER, QUANTIZING_ENCODER))
    assert both.component("plant").params.manipulator.m1 == 1.1
    assert both.component("encoder").params == QUANTIZING_ENCODER


def test_friction_substep_is_bounded_per_block():
    """Joint 1's guide friction no longer meets joint 3's small inertia: the sub-step with the
    FRICTION level is set by the revolute pair, 1 / (lambda_max(M_23^-1) (0.02 + 0.1 / 1e-3))."""
    plant = Plant(PlantParams(**FRICTION))
    lam = max(plant.model.lambda_max_inv_mass(math.pi * i / 360) for i in range(361))
    assert plant.substep == pytest.approx(1.0 / (lam * (0.02 + 0.1 / 1e-3)))
    assert plant.substep > 2e-5
