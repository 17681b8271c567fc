"""ftmanip.build.crosscheck_experiments: a component that declares no experiment gets one derived
from a system that uses it, the same as the one declared where the declaration follows that rule."""

import dataclasses

import pytest

from ftmanip.build import crosscheck, crosscheck_experiments as ce
from ftmanip.models.registry import KINDS
from ftmanip.systems.catalogue import SYSTEMS


@pytest.mark.parametrize("name, system", [("Encoder", "Manipulator_encoder"), ("Actuator", "Manipulator_actuator")])
def test_the_derived_experiment_is_the_declared_one_but_its_reason(name, system):
    derived = ce.derived(KINDS[name], SYSTEMS[system])
    assert dataclasses.replace(derived, why="") == dataclasses.replace(ce.EXPERIMENTS[name], why="")
    assert derived.why.startswith(f"Derived from {system}")


def test_an_fmu_without_a_declared_experiment_gets_the_derived_one(monkeypatch):
    monkeypatch.delitem(ce.EXPERIMENTS, "Encoder")
    experiments = crosscheck._experiments()
    assert list(experiments) == list(crosscheck.EXPERIMENTS)  # every FMU, in build order
    derived = experiments["Encoder"]
    assert derived.source == "encoder" and derived.inputs == {f"x[{j}]": f"plant.x[{j}]" for j in (1, 2, 3)}
    assert derived.ref_every * (derived.ref_rows - 1) == round(derived.stop / derived.step)


def test_a_kind_without_inputs_records_nothing():
    derived = ce.derived(KINDS["ReferenceTrajectory"], SYSTEMS["Manipulator_corrected"])
    assert derived.source is None and not derived.inputs
    assert derived.columns == tuple(f"{v}[{j}]" for v in ("xd", "vd", "ad") for j in (1, 2, 3))
