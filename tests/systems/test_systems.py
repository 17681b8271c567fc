"""The system descriptions (ftmanip.systems.catalogue): every system's co-simulation of FMUs equals its
in-process reference bit for bit, the encoder is transparent when ideal, and the descriptions
agree with the FMUs they name."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description

from ftmanip.systems import inprocess
from ftmanip.build import ssp
from ftmanip.build.project import fmu_path
from ftmanip.models.encoder import EncoderParams
from ftmanip.master import simulate
from ftmanip.models.parameters import flatten, unflatten
from ftmanip.models.encoder import ENCODER
from ftmanip.systems.catalogue import FMU_NAMES, SYSTEMS, get
from ftmanip.systems.description import ComponentDescription, with_params, with_sensor

T = 1.0  # past the start-up switch (0.25 s): both laws and the observers run


@pytest.mark.parametrize("name", sorted(n for n in SYSTEMS if n != "Manipulator_paper"))  # paper: E2, diverges
def test_cosimulation_equals_reference(built, name):
    """Every system: ftmanip run and the in-process loop (the same models, wired by the same
    connections, in the same order) agree bit for bit in every recorded column, and record the
    same columns in the same order (ftmanip.core.names.columns)."""
    system = SYSTEMS[name]
    co = simulate(ssp.ssp_path(system), stop_time=T)
    ref = inprocess.simulate(system, stop_time=T)
    assert ref.dtype.names == co.dtype.names == ("time", *inprocess.columns(system))
    assert np.array_equal(co["time"], ref["time"])
    for c in ref.dtype.names:
        assert np.array_equal(co[c], ref[c]), c


@pytest.mark.parametrize("name", ["Manipulator_encoder", "Manipulator_actuator"])
def test_jacobi_cosimulation_equals_jacobi_reference_through_a_third_component(built, name):
    """Jacobi: the sensor or actuator between controller and plant gets the previous step's
    values too (a delay per component on the path), in both loops alike."""
    system = SYSTEMS[name]
    co = simulate(ssp.ssp_path(system), stop_time=0.2, algorithm="jacobi")
    ref = inprocess.simulate(system, stop_time=0.2, algorithm="jacobi")
    for c in ref.dtype.names:
        assert np.array_equal(co[c], ref[c]), c


def test_ideal_encoder_is_transparent():
    """An encoder with zero resolution, noise and delay changes nothing, bit for bit."""
    corrected = SYSTEMS["Manipulator_corrected"]
    with_ideal = with_sensor(corrected, ComponentDescription("encoder", ENCODER, EncoderParams()))
    a, b = inprocess.simulate(corrected, stop_time=T), inprocess.simulate(with_ideal, stop_time=T)
    for c in a.dtype.names:
        assert np.array_equal(a[c], b[c]), c
    assert np.array_equal(b["encoder.y[3]"], b["plant.x[3]"])


def test_real_encoder_quantizes_what_the_controller_sees():
    r = inprocess.simulate(SYSTEMS["Manipulator_encoder"], stop_time=0.1)
    q = SYSTEMS["Manipulator_encoder"].component("encoder").params.resolution
    for j in (1, 2, 3):
        y, x = r[f"encoder.y[{j}]"], r[f"plant.x[{j}]"]
        assert np.all(np.abs(y - x) <= q[j - 1] / 2 * (1 + 1e-9))
        assert np.allclose(y / q[j - 1], np.round(y / q[j - 1]), rtol=0, atol=1e-6)
        assert np.any(y != x)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_recorded_signals_are_outputs_of_the_fmus(built, name):
    system = SYSTEMS[name]
    for comp, var in inprocess.outputs(system):
        md = read_model_description(str(fmu_path(system.fmus()[comp])))
        outputs = {v.name for v in md.modelVariables if v.causality == "output"}
        recorded = {c.split(".", 1)[1] for c in inprocess.columns(system) if c.startswith(f"{comp}.{var}")}
        assert recorded and recorded <= outputs, (comp, var)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_parameters_round_trip_through_their_fmi_names(name):
    for c in SYSTEMS[name].components:
        flat = flatten(c.params)
        assert unflatten(type(c.params), flat.__getitem__) == c.params, c.name


def test_every_kind_is_used_and_every_fmu_has_its_folder_and_lookup():
    """The FMUs to build are exactly the registry's kinds (each used by some system), each with its
    slave script under fmus/, and they are the slave scripts there but ClosedLoop's."""
    from ftmanip.build.fmu import slave_scripts
    from ftmanip.models.registry import KINDS

    assert sorted(FMU_NAMES) == sorted(KINDS) and len(set(FMU_NAMES)) == len(FMU_NAMES)
    assert sorted(p.stem for p in slave_scripts()) == sorted([*FMU_NAMES, "ClosedLoop"])
    assert get("baseline") is SYSTEMS["Manipulator_baseline"]
    with pytest.raises(ValueError, match="'corrected', 'paper'|'paper', 'corrected'"):
        get("nonesuch")


def test_with_params_changes_one_component_only():
    corrected = SYSTEMS["Manipulator_corrected"]
    heavier = with_params(corrected, "plant", manipulator={"m1": 1.1}, friction_viscous=(1.0, 0.0, 0.0))
    assert heavier.component("plant").params.manipulator.m1 == 1.1
    assert heavier.component("plant").params.friction_viscous == (1.0, 0.0, 0.0)
    assert heavier.component("controller") == corrected.component("controller")
    assert corrected.component("plant").params.manipulator.m1 == 1.0
    with pytest.raises(ValueError, match=r"m1 = -1.0 is out of range: must be in \(0, 1e\+06\]"):
        with_params(corrected, "plant", manipulator={"m1": -1.0})
