"""Unit tests of the parameter declarations, ftmanip.models.parameters."""

from __future__ import annotations

import dataclasses
import math

import pytest

from ftmanip.models.dynamics import ManipulatorParams
from ftmanip.models.parameters import (JOINT_UNITS, POSITIVE, Declaration, Parameters, check, declarations, flatten,
                                       nested, param, spec, unflatten)
from ftmanip.models.plant import DisturbanceParams, PlantParams
from ftmanip.models.registry import KINDS
from ftmanip.systems.catalogue import SYSTEMS


@dataclasses.dataclass(frozen=True)
class Inner(Parameters):
    a: float = param(1.0, unit="kg", min=0.0, description="inner a", eq="eq 2")
    flag: bool = param(True, description="a switch")


@dataclasses.dataclass(frozen=True)
class Demo(Parameters):
    free: float = param(0.5, description="unbounded")
    pos: float = param(1.0, unit="s", **POSITIVE, description="strictly positive")
    nonneg: float = param(0.0, min=0.0, description="not negative")
    below: float = param(-1.0, max=0.0, max_open=True, description="strictly negative")
    unit_interval: float = param(0.5, min=0.0, max=1.0, min_open=True, description="in (0, 1]", eq="eq 9")
    vec: tuple = param((1.0, 2.0, 3.0), quantity="force", min=0.0, description="per joint", eq="Section V")
    same: tuple = param((0.0, 0.0, 0.0), unit="rad/s", description="one unit")
    mode: str = param("b", choices=("a", "b", "c"), description="a choice")
    inner: Inner = nested(Inner, "inner: ")


# --- range checks ----------------------------------------------------------------------------
@pytest.mark.parametrize("field, value, message", [
    ("pos", 0.0, "pos = 0.0 is out of range: must be > 0"),
    ("pos", -2.5, "pos = -2.5 is out of range: must be > 0"),
    ("nonneg", -1e-300, "nonneg = -1e-300 is out of range: must be >= 0"),
    ("below", 0.0, "below = 0.0 is out of range: must be < 0"),
    ("unit_interval", 0.0, "unit_interval = 0.0 is out of range: must be in (0, 1], i.e. 0 < value <= 1"),
    ("unit_interval", 1.5, "unit_interval = 1.5 is out of range: must be in (0, 1], i.e. 0 < value <= 1"),
    ("free", math.inf, "free = inf is out of range: must be finite"),
    ("free", math.nan, "free = nan is out of range: must be finite"),
    ("pos", math.inf, "pos = inf is out of range: must be finite and > 0"),
    ("unit_interval", -math.inf, "unit_interval = -inf is out of range: must be finite and in (0, 1], "
                                 "i.e. 0 < value <= 1"),
    ("free", "fast", "free = 'fast' is out of range: must be a real number"),
    ("free", None, "free = None is out of range: must be a real number"),
])
def test_a_value_out_of_range_is_refused_naming_parameter_value_and_range(field, value, message):
    with pytest.raises(ValueError) as info:
        Demo(**{field: value})
    assert str(info.value) == message


def test_bounds_themselves_follow_open_and_closed():
    Demo(nonneg=0.0, unit_interval=1.0)  # closed ends are allowed
    Demo(pos=5e-324, below=-5e-324)      # just inside the open ends


def test_a_vector_element_is_named_by_its_index():
    with pytest.raises(ValueError) as info:
        Demo(vec=(1.0, 2.0, -3.0))
    assert str(info.value) == "vec[3] = -3.0 is out of range: must be >= 0"


def test_a_vector_of_the_wrong_length_is_refused():
    with pytest.raises(ValueError, match="vec has 2 elements: must have 3"):
        Demo(vec=(1.0, 2.0))


def test_a_scalar_for_a_vector_is_broadcast_and_values_become_floats():
    d = Demo(vec=2, same=[1, 2, 3], pos=3)
    assert d.vec == (2.0, 2.0, 2.0) and all(type(v) is float for v in d.vec)
    assert d.same == (1.0, 2.0, 3.0) and isinstance(d.same, tuple)
    assert d.pos == 3.0 and type(d.pos) is float


def test_a_choice_outside_the_choices_is_refused():
    with pytest.raises(ValueError) as info:
        Demo(mode="d")
    assert str(info.value) == "mode = 'd' is not allowed: must be one of 'a', 'b', 'c'"


def test_a_boolean_stays_a_boolean():
    assert Inner(flag=False).flag is False


def test_check_returns_the_checked_value():
    m = spec(next(f for f in dataclasses.fields(Demo) if f.name == "unit_interval"))
    assert check("w", "0.25", m) == 0.25
    with pytest.raises(ValueError, match=r"^w = 2 is out of range"):
        check("w", 2, m)


def test_replace_is_checked_like_the_constructor():
    d = Demo()
    assert d.replace(pos=2.0).pos == 2.0 and d.pos == 1.0
    with pytest.raises(ValueError, match="pos = -1.0 is out of range"):
        d.replace(pos=-1.0)


def test_param_refuses_an_unknown_quantity():
    with pytest.raises(ValueError, match="quantity 'speed' is not one of"):
        param((0.0, 0.0, 0.0), quantity="speed", description="x")


def test_registry_parameters_refuse_out_of_range_values_by_name():
    with pytest.raises(ValueError, match=r"^m1 = -1.0 is out of range: must be in \(0, "):
        ManipulatorParams(m1=-1.0)
    with pytest.raises(ValueError, match=r"^max_step = 0.0 is out of range: must be > 0$"):
        PlantParams(max_step=0.0)


# --- declarations ---------------------------------------------------------------------------
def test_declarations_expand_vectors_and_inline_nested_sets_in_field_order():
    names = [d.name for d in declarations(Demo)]
    assert names == ["free", "pos", "nonneg", "below", "unit_interval", "vec[1]", "vec[2]", "vec[3]",
                     "same[1]", "same[2]", "same[3]", "mode", "a", "flag"]


def test_declarations_give_a_vector_the_joints_units():
    decl = {d.name: d for d in declarations(Demo)}
    assert [decl[f"vec[{j}]"].unit for j in (1, 2, 3)] == list(JOINT_UNITS["force"])
    assert [decl[f"same[{j}]"].unit for j in (1, 2, 3)] == ["rad/s"] * 3
    assert [decl[f"vec[{j}]"].start for j in (1, 2, 3)] == [1.0, 2.0, 3.0]
    assert decl["vec[2]"].description == "per joint (Section V), joint 2"
    assert decl["vec[2]"].min == 0.0 and decl["vec[2]"].max is None


def test_declarations_of_scalars_choices_booleans_and_nested():
    decl = {d.name: d for d in declarations(Demo)}
    assert decl["pos"] == Declaration("pos", "Real", 1.0, "s", "strictly positive", 0.0, None)
    assert decl["unit_interval"].description == "in (0, 1] (eq 9)"
    assert decl["mode"] == Declaration("mode", "Integer", 1, None, "a choice; 0: a, 1: b, 2: c", 0, 2)
    assert decl["flag"] == Declaration("flag", "Boolean", True, None, "inner: a switch", None, None)
    assert decl["a"].description == "inner: inner a (eq 2)" and decl["a"].unit == "kg"


def test_declarations_take_the_start_values_of_an_instance():
    d = Demo(vec=(4.0, 5.0, 6.0), mode="c", inner=Inner(a=7.0, flag=False))
    decl = {x.name: x.start for x in declarations(Demo, d)}
    assert [decl[f"vec[{j}]"] for j in (1, 2, 3)] == [4.0, 5.0, 6.0]
    assert decl["mode"] == 2 and decl["a"] == 7.0 and decl["flag"] is False


def test_declarations_of_the_plant():
    decl = {d.name: d for d in declarations(PlantParams)}
    # the nested manipulator and disturbance inline their names
    for f in dataclasses.fields(ManipulatorParams) + dataclasses.fields(DisturbanceParams):
        assert f.name in decl
    for name, quantity in (("x0", "position"), ("v0", "velocity"), ("friction_viscous", "damping"),
                           ("friction_coulomb", "force")):
        assert [decl[f"{name}[{j}]"].unit for j in (1, 2, 3)] == list(JOINT_UNITS[quantity])
        assert name not in decl
    assert decl["x0[1]"].start == -math.pi / 3


@pytest.mark.parametrize("name", sorted(KINDS))
def test_declaration_names_are_unique_and_types_known(name):
    decl = declarations(KINDS[name].params)
    names = [d.name for d in decl]
    assert len(names) == len(set(names))
    assert {d.type for d in decl} <= {"Real", "Integer", "Boolean"}
    for d in decl:
        if d.type == "Real":
            assert type(d.start) is float and math.isfinite(d.start)


# --- flatten / unflatten -------------------------------------------------------------------------
def _roundtrip(params):
    flat = flatten(params)
    back = unflatten(type(params), flat.__getitem__)
    assert back == params
    assert flatten(back) == flat
    return flat


@pytest.mark.parametrize("name", sorted(KINDS))
def test_flatten_unflatten_round_trip_the_default_of_every_kind(name):
    params = KINDS[name].params()
    flat = _roundtrip(params)
    assert list(flat) == [d.name for d in declarations(KINDS[name].params)]


def test_flatten_unflatten_round_trip_every_system_component():
    seen = 0
    for system in SYSTEMS.values():
        for c in system.components:
            _roundtrip(c.params)
            seen += 1
    assert seen > len(SYSTEMS)


def test_flatten_unflatten_round_trip_a_changed_nested_plant():
    plant = PlantParams(manipulator=ManipulatorParams(m2=2.5, l3=0.35),
                        disturbance=DisturbanceParams(dist_amp=0.0, dist_freq=3.0),
                        x0=(0.1, -0.2, 0.3), friction_coulomb=(0.5, 0.25, 0.125))
    flat = _roundtrip(plant)
    assert flat["m2"] == 2.5 and flat["l3"] == 0.35 and flat["dist_amp"] == 0.0
    assert [flat[f"x0[{j}]"] for j in (1, 2, 3)] == [0.1, -0.2, 0.3]
    back = unflatten(PlantParams, flat.__getitem__)
    assert isinstance(back.manipulator, ManipulatorParams) and isinstance(back.disturbance, DisturbanceParams)


def test_flatten_unflatten_round_trip_choices_booleans_and_nested_prefix():
    d = Demo(mode="a", inner=Inner(a=3.0, flag=False), vec=(0.0, 1.5, 2.0))
    flat = _roundtrip(d)
    assert flat["mode"] == 0 and flat["flag"] is False and flat["a"] == 3.0


def test_unflatten_refuses_a_choice_index_out_of_range():
    flat = flatten(Demo())
    flat["mode"] = 3
    with pytest.raises(ValueError) as info:
        unflatten(Demo, flat.__getitem__)
    assert str(info.value) == "mode = 3 is out of range: must be one of 0 (a), 1 (b), 2 (c)"


def test_unflatten_refuses_an_out_of_range_value_naming_it():
    flat = flatten(PlantParams())
    flat["friction_velocity[2]"] = 0.0
    with pytest.raises(ValueError, match=r"^friction_velocity\[2\] = 0.0 is out of range: must be > 0$"):
        unflatten(PlantParams, flat.__getitem__)


def test_unflatten_asks_for_every_name_once():
    flat = flatten(KINDS["FiniteTimeController"].params())
    asked = []

    def get(name):
        asked.append(name)
        return flat[name]

    unflatten(KINDS["FiniteTimeController"].params, get)
    assert sorted(asked) == sorted(flat)
