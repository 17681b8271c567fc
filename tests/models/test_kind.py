"""Unit tests of the kind machinery (ftmanip.models.kind) and of every kind of the registry.

The Kind/Connector tests build small kinds of their own; the registry tests build each kind's model
from its default parameters and check the Model protocol of ftmanip.models.kind: output() then
advance(), get_state() through JSON, set_state() restoring a bit-identical continuation.
"""

from __future__ import annotations

import json
import math
import struct
from types import SimpleNamespace

import pytest

from ftmanip.models import registry
from ftmanip.models.kind import Dependency, Kind, Connector, dense, inp, out
from ftmanip.models.parameters import JOINT_UNITS
from ftmanip.models.registry import KINDS


class _Dummy:
    """A do-nothing model class for kinds built in these tests."""

    def __init__(self, params=None):
        self.params = params


def _kind(signals, feedthrough=(), name="K"):
    return Kind(name, "a test kind", object, _Dummy, tuple(signals), tuple(feedthrough))


# --- Connector ---------------------------------------------------------------------------------
@pytest.mark.parametrize("causality", ["in", "Output", "parameter", ""])
def test_signal_rejects_a_causality_other_than_input_or_output(causality):
    with pytest.raises(ValueError, match=r"signal s: causality .* must be input or output"):
        Connector("s", causality)


def test_signal_accepts_input_and_output():
    assert Connector("a", "input").causality == "input"
    assert Connector("b", "output").causality == "output"


def test_signal_rejects_an_unknown_quantity_naming_the_known_ones():
    with pytest.raises(ValueError, match="quantity 'torque' is not one of") as info:
        Connector("s", "output", quantity="torque")
    for q in JOINT_UNITS:
        assert q in str(info.value)


@pytest.mark.parametrize("quantity", sorted(JOINT_UNITS))
def test_units_of_a_vector_with_a_quantity_are_the_joints_units(quantity):
    s = Connector("s", "output", quantity=quantity)
    assert s.units == tuple(JOINT_UNITS[quantity])
    assert len(s.units) == 3


def test_units_of_a_scalar_with_a_quantity_is_the_first_joints_unit():
    s = Connector("s", "output", quantity="force", size=0)
    assert s.units == (JOINT_UNITS["force"][0],)


def test_units_with_a_unit_repeat_it_per_element():
    assert Connector("s", "output", unit="J", size=0).units == ("J",)
    assert Connector("s", "output", unit="K", size=2).units == ("K", "K")
    assert Connector("s", "output", unit="V").units == ("V", "V", "V")


def test_units_without_quantity_or_unit_are_none():
    assert Connector("s", "input").units == (None, None, None)
    assert Connector("s", "input", size=0).units == (None,)


def test_quantity_wins_over_unit():
    s = Connector("s", "output", quantity="velocity", unit="furlong")
    assert s.units == tuple(JOINT_UNITS["velocity"])


def test_inp_and_out_set_causality_and_start():
    i = inp("u", "force", "command {i}")
    o = out("x", "position", "position {i}")
    assert (i.causality, i.quantity, i.description, i.start) == ("input", "force", "command {i}", 0.0)
    assert (o.causality, o.quantity, o.start) == ("output", "position", None)
    assert inp("u", start=(1.0, 2.0, 3.0)).start == (1.0, 2.0, 3.0)
    assert out("e", unit="J", size=0, lazy=True).lazy


def test_reader_without_attr_reads_the_attribute_of_its_name():
    m = SimpleNamespace(x=[1.0, 2.0, 3.0], y=[9.0] * 3)
    assert Connector("x", "output").reader()(m) == [1.0, 2.0, 3.0]
    assert Connector("x", "output").attribute == "x"


def test_reader_with_attr_reads_that_attribute():
    m = SimpleNamespace(x=[1.0, 2.0, 3.0], state=[7.0, 8.0, 9.0])
    s = Connector("x", "output", attr="state")
    assert s.attribute == "state"
    assert s.reader()(m) == [7.0, 8.0, 9.0]


def test_reader_with_offset_reads_a_slice_of_the_longer_vector():
    y = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    m = SimpleNamespace(y=y)
    assert Connector("a", "output", attr="y", offset=0).reader()(m) == [0.0, 1.0, 2.0]
    assert Connector("b", "output", attr="y", offset=3).reader()(m) == [3.0, 4.0, 5.0]
    assert Connector("c", "output", attr="y", offset=5, size=2).reader()(m) == [5.0, 6.0]


def test_reader_with_offset_follows_the_current_value():
    m = SimpleNamespace(y=[0.0] * 6)
    read = Connector("v", "output", attr="y", offset=3).reader()
    m.y = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]  # the model replaces its vector: the reader sees the new one
    assert read(m) == [4.0, 5.0, 6.0]


def test_reader_of_a_scalar_with_offset_reads_one_float():
    m = SimpleNamespace(y=[0.5, 1.5, 2.5])
    v = Connector("e", "output", attr="y", offset=2, size=0).reader()(m)
    assert v == 2.5 and isinstance(v, float)


def test_reader_of_a_scalar_without_offset_reads_the_attribute():
    m = SimpleNamespace(energy=4.25)
    assert Connector("energy", "output", size=0).reader()(m) == 4.25


# --- Kind -----------------------------------------------------------------------------------
def test_kind_rejects_duplicate_signal_names():
    with pytest.raises(ValueError, match="kind K: duplicate signal names"):
        _kind([inp("x"), out("x")])


def test_kind_rejects_feedthrough_of_an_input():
    with pytest.raises(ValueError, match="feedthrough of 'u', which is not an output"):
        _kind([inp("u"), out("y")], [Dependency("u", ("u",))])


def test_kind_rejects_feedthrough_of_an_unknown_output():
    with pytest.raises(ValueError, match="feedthrough of 'z', which is not an output"):
        _kind([inp("u"), out("y")], [Dependency("z", ("u",))])


def test_kind_rejects_feedthrough_on_outputs_or_unknown_names_naming_them():
    with pytest.raises(ValueError, match=r"kind K: y depends on w, q, not inputs"):
        _kind([inp("u"), out("y"), out("w")], [Dependency("y", ("u", "w", "q"))])


def test_kind_inputs_outputs_keep_declaration_order():
    sigs = [out("a"), inp("p"), out("b"), inp("q"), out("c", size=0, unit="J")]
    k = _kind(sigs)
    assert [s.name for s in k.inputs] == ["p", "q"]
    assert [s.name for s in k.outputs] == ["a", "b", "c"]
    assert k.connector("b") is sigs[2]
    with pytest.raises(KeyError):
        k.connector("nope")


def test_direct_lists_only_the_outputs_with_feedthrough():
    k = _kind([inp("p"), inp("q"), out("a"), out("b"), out("c")],
              [Dependency("a", ("p",)), Dependency("c", ("p", "q"), elementwise=True)])
    assert k.direct() == {"a": ("p",), "c": ("p", "q")}


def test_state_outputs_are_those_without_feedthrough_and_not_lazy():
    k = _kind([inp("p"), out("a"), out("b"), out("c", lazy=True), out("d")],
              [Dependency("a", ("p",))])
    assert [s.name for s in k.state_outputs()] == ["b", "d"]


def test_dense_makes_every_output_depend_on_every_input():
    deps = dense(["a", "b"], ["p", "q"])
    assert deps == (Dependency("a", ("p", "q")), Dependency("b", ("p", "q")))
    assert all(not d.elementwise and isinstance(d.inputs, tuple) for d in deps)
    k = _kind([inp("p"), inp("q"), out("a"), out("b")], deps)
    assert k.direct() == {"a": ("p", "q"), "b": ("p", "q")}
    assert k.state_outputs() == ()


def test_registry_get_names_the_known_kinds():
    for name, kind in KINDS.items():
        assert registry.get(name) is kind
    with pytest.raises(ValueError, match="FMU 'Nope' has no kind: must be one of") as info:
        registry.get("Nope")
    for name in KINDS:
        assert name in str(info.value)


# --- every kind of the registry ---------------------------------------------------------------
KIND_NAMES = sorted(KINDS)


def _inputs(kind, k: int, scale: float = 1.0):
    """Deterministic, step-dependent input values, one list per input of ``kind`` (in order)."""
    out_ = []
    for i, s in enumerate(kind.inputs):
        n = max(s.size, 1)
        vals = [scale * (0.05 * (i + 1) + 0.01 * j + 0.002 * k) for j in range(n)]
        out_.append(vals if s.size else vals[0])
    return out_


def _read(kind, model):
    return {s.name: s.reader()(model) for s in kind.outputs}


def _bits(value):
    """The exact bits of a float or of a list of floats (tells -0.0 from 0.0, NaN == NaN)."""
    if isinstance(value, (list, tuple)):
        return tuple(_bits(v) for v in value)
    return struct.pack("<d", float(value))


def _run(kind, model, t0: float, h: float, steps: int, k0: int = 0):
    rows = []
    for k in range(steps):
        t = t0 + k * h
        model.output(t, *_inputs(kind, k0 + k))
        rows.append({n: _bits(v) for n, v in _read(kind, model).items()})
        model.advance(h, t)
        rows.append({s.name: _bits(s.reader()(model)) for s in kind.state_outputs()})
    return rows


@pytest.mark.parametrize("name", KIND_NAMES)
def test_kind_is_consistent(name):
    kind = KINDS[name]
    assert kind.name == name
    # inputs and outputs partition the signals, each in declaration order
    assert kind.inputs == tuple(s for s in kind.connectors if s.causality == "input")
    assert len(kind.inputs) + len(kind.outputs) == len(kind.connectors)
    assert [kind.connectors.index(s) for s in kind.outputs] == sorted(kind.connectors.index(s) for s in kind.outputs)
    for d in kind.feedthrough:
        assert kind.connector(d.output).causality == "output"
        assert all(kind.connector(i).causality == "input" for i in d.inputs)
    for s in kind.connectors:
        assert len(s.units) == max(s.size, 1)
    start, stop, step = kind.default_experiment
    assert 0.0 <= start < stop and 0.0 < step <= stop - start


@pytest.mark.parametrize("name", KIND_NAMES)
def test_model_of_default_params_follows_the_protocol(name):
    kind = KINDS[name]
    model = kind.model(kind.params())
    for method in ("output", "advance", "get_state", "set_state"):
        assert callable(getattr(model, method, None)), f"{name}: no {method}"
    model.output(0.0, *_inputs(kind, 0))
    for s in kind.outputs:  # every output is readable, with its size
        v = s.reader()(model)
        if s.size:
            assert len(v) == s.size, s.name
            assert all(isinstance(q, float) and math.isfinite(q) for q in v), s.name
        else:
            assert isinstance(v, float) and math.isfinite(v), s.name
    model.advance(1e-3, 0.0)
    state = model.get_state()
    assert json.loads(json.dumps(state)) == state


@pytest.mark.parametrize("name", KIND_NAMES)
@pytest.mark.parametrize("t0", [0.0, 5.0])  # before and after every law's t_switch
def test_set_state_restores_a_bit_identical_continuation(name, t0):
    kind = KINDS[name]
    h = kind.default_experiment[2]
    model = kind.model(kind.params())
    _run(kind, model, t0, h, 3)
    state = json.loads(json.dumps(model.get_state()))
    t1 = t0 + 3 * h
    reference = _run(kind, model, t1, h, 4, k0=3)

    # the same model, moved on and with a sample taken after the state: set_state drops it
    if kind.inputs:
        model.output(t1 + 4 * h, *_inputs(kind, 99, scale=-3.0))
    model.set_state(state)
    assert _run(kind, model, t1, h, 4, k0=3) == reference

    # a fresh model of the same parameters
    fresh = kind.model(kind.params())
    fresh.set_state(json.loads(json.dumps(state)))
    assert _run(kind, fresh, t1, h, 4, k0=3) == reference


@pytest.mark.parametrize("name", [n for n in KIND_NAMES if KINDS[n].inputs])
def test_the_last_output_call_counts(name):
    """output() does not change the state: sampling again at the same t with other inputs is
    as if only the last sample had been taken."""
    kind = KINDS[name]
    h = kind.default_experiment[2]
    a = kind.model(kind.params())
    b = kind.model(kind.params())
    for k in range(3):
        t = k * h
        a.output(t, *_inputs(kind, k + 50, scale=2.0))
        a.output(t, *_inputs(kind, k))
        b.output(t, *_inputs(kind, k))
        assert {n: _bits(v) for n, v in _read(kind, a).items()} == {n: _bits(v) for n, v in _read(kind, b).items()}
        a.advance(h, t)
        b.advance(h, t)
    assert json.dumps(a.get_state()) == json.dumps(b.get_state())


@pytest.mark.parametrize("name", [n for n in KIND_NAMES if KINDS[n].inputs and KINDS[n].state_outputs()])
def test_state_outputs_after_advance_do_not_depend_on_the_next_inputs(name):
    kind = KINDS[name]
    h = kind.default_experiment[2]
    model = kind.model(kind.params())
    model.output(0.0, *_inputs(kind, 0))
    model.advance(h, 0.0)
    after = {s.name: _bits(s.reader()(model)) for s in kind.state_outputs()}
    model.output(h, *_inputs(kind, 7, scale=-5.0))
    assert {s.name: _bits(s.reader()(model)) for s in kind.state_outputs()} == after


# --- the registry finds the kinds -------------------------------------------------------------
GAIN = '''
from dataclasses import dataclass

from ftmanip.models.kind import Dependency, Kind, inp, out
from ftmanip.models.parameters import Parameters, param


@dataclass(frozen=True)
class GainParams(Parameters):
    k: float = param(2.0, unit="1", description="gain")


class Gain:
    def __init__(self, params=None):
        self.p, self.y = params or GainParams(), [0.0] * 3

    def output(self, t, u):
        self.y = [self.p.k * x for x in u]

    def advance(self, h, t=None):
        pass

    def get_state(self):
        return {}

    def set_state(self, state):
        pass


GAIN = Kind("Gain", "a gain", GainParams, Gain, (inp("u", "force"), out("y", "force")),
            (Dependency("y", ("u",), elementwise=True),))
'''


def test_a_new_component_module_is_registered_by_being_there(tmp_path):
    """Adding a component is its module: the registry of a package copy with one more module
    holds its kind, and a kind declared twice is refused by name."""
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    import ftmanip

    pkg = tmp_path / "ftmanip"
    shutil.copytree(Path(ftmanip.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__", "sources"))
    (pkg / "models" / "gain.py").write_text(GAIN)
    code = "from ftmanip.models.registry import KINDS; print(sorted(KINDS))"
    run = lambda: subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,  # noqa: E731
                                 env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"})
    p = run()
    assert p.returncode == 0, p.stderr
    assert eval(p.stdout) == sorted([*KINDS, "Gain"])
    (pkg / "models" / "gain2.py").write_text(GAIN)
    p = run()
    assert p.returncode != 0 and "kind Gain is declared twice: ftmanip.models.gain and ftmanip.models.gain2" in p.stderr
