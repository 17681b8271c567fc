"""Unit tests of ftmanip.systems.signals: the closed loop's signal names by role."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ftmanip.models.registry import KINDS
from ftmanip.systems.catalogue import SYSTEMS
from ftmanip.systems.loop import columns as system_columns
from ftmanip.systems.signals import SIGNALS, Signals, _Signal

VECTOR_SIGNALS = [n for n, v in vars(Signals).items() if isinstance(v, _Signal)]


def test_every_vector_signal_is_component_dot_variable():
    for name in VECTOR_SIGNALS:
        descriptor = vars(Signals)[name]
        assert getattr(SIGNALS, name) == f"{getattr(SIGNALS, descriptor.role)}.{descriptor.variable}"


def test_the_names_follow_the_component_fields():
    renamed = Signals(plant="arm", trajectory="ref", controller="law")
    assert renamed.x == "arm.x" and renamed.tau_d == "arm.tau_d"
    assert renamed.xd == "ref.xd" and renamed.ad == "ref.ad"
    assert renamed.u == "law.u" and renamed.omega == "law.omega"
    assert SIGNALS.x == "plant.x"  # the shared instance is unchanged


def test_the_descriptor_on_the_class_is_itself_with_its_doc():
    d = Signals.x
    assert isinstance(d, _Signal)
    assert d.role == "plant" and d.variable == "x"
    assert d.__doc__
    # the descriptors are not fields: the dataclass has the three component names only
    assert [f.name for f in dataclasses.fields(Signals)] == ["plant", "trajectory", "controller"]


def test_signals_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        SIGNALS.plant = "arm"


@pytest.mark.parametrize("j", [1, 2, 3])
def test_column_is_the_element_name(j):
    assert Signals.column(SIGNALS.v, j) == f"plant.v[{j}]"
    assert SIGNALS.column("anything.at_all", j) == f"anything.at_all[{j}]"


def test_columns_are_the_three_elements_in_order():
    assert SIGNALS.columns(SIGNALS.u) == ("controller.u[1]", "controller.u[2]", "controller.u[3]")
    assert SIGNALS.columns(SIGNALS.xd) == tuple(SIGNALS.column(SIGNALS.xd, j) for j in (1, 2, 3))


def test_of_names_a_component_variable():
    assert Signals.of("controller", "beta0") == "controller.beta0"
    assert SIGNALS.of(SIGNALS.plant, "max_step") == "plant.max_step"


def _result(names):
    return np.zeros(2, dtype=[(n, float) for n in names])


def test_has_looks_for_the_first_element_column():
    result = _result(["time", "plant.x[1]", "plant.x[2]", "plant.x[3]", "controller.u[1]"])
    assert Signals.has(result, SIGNALS.x)
    assert SIGNALS.has(result, SIGNALS.u)
    assert not SIGNALS.has(result, SIGNALS.v)
    assert not SIGNALS.has(result, "plant.x[1]")  # a column is not a signal


def test_has_on_an_unstructured_array_is_false():
    assert not SIGNALS.has(np.zeros(3), SIGNALS.x)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_every_system_has_the_plant_and_trajectory_signals_it_names(name):
    """The names of Signals are real: in every system each plant and trajectory signal, and the
    controller's u, are result columns (a component's output)."""
    system = SYSTEMS[name]
    cols = set(system_columns(system))
    for signal in ("x", "v", "tau_d", "xd", "vd", "ad", "u"):
        assert set(SIGNALS.columns(getattr(system.signals, signal))) <= cols, signal


def test_the_signal_variables_are_outputs_or_inputs_of_the_kinds():
    """Each vector signal is a 3-vector signal of the kind its role's component has in some system."""
    roles = {}
    for system in SYSTEMS.values():
        for c in system.components:
            roles.setdefault(c.name, set()).add(c.kind.name)
    for name in VECTOR_SIGNALS:
        d = vars(Signals)[name]
        kinds = [KINDS[k] for k in roles[getattr(SIGNALS, d.role)]]
        sigs = [k.connector(d.variable) for k in kinds if d.variable in {s.name for s in k.connectors}]
        assert sigs, name
        assert all(s.size == 3 for s in sigs), name
