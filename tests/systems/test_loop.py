"""Unit tests of the in-process loop, ftmanip.systems.loop (Loop and columns)."""

from __future__ import annotations

import json
import math
import struct

import pytest

from ftmanip.models.encoder import ENCODER, EncoderParams
from ftmanip.systems.catalogue import SYSTEMS
from ftmanip.systems.description import ComponentDescription, SystemDescription, vector_connections
from ftmanip.systems.loop import GAUSS_SEIDEL, JACOBI, Loop, columns

# every system but the paper's, which diverges by design
RUNNABLE = sorted(n for n in SYSTEMS if n != "Manipulator_paper")


def _bits(v):
    if isinstance(v, (list, tuple)):
        return tuple(_bits(q) for q in v)
    return struct.pack("<d", v)


def _tf(k, h):
    """The FMU's time of point k (ftmanip.systems.inprocess)."""
    return 0.0 if k == 0 else (k - 1) * h + h


def _run(lp, h, k0, steps):
    """Points k0 .. k0 + steps - 1, each read in full and advanced; the rows, bit for bit."""
    rows = []
    for k in range(k0, k0 + steps):
        lp.point(_tf(k, h), full=True)
        rows.append(_bits(lp.row()))
        lp.advance(k * h, h)
    return rows


def _feedthrough_edges(system):
    """(source, destination) of every connection into an input with direct feedthrough."""
    kinds = {c.name: c.kind for c in system.components}
    edges = set()
    for src, _, dst, dv in system.connections:
        name = dv.split("[")[0]
        if any(name in d.inputs for d in kinds[dst].feedthrough):
            edges.add((src, dst))
    return edges


# --- construction -----------------------------------------------------------------------------
def test_an_unknown_algorithm_is_refused():
    with pytest.raises(ValueError, match="algorithm = 'newton' is not allowed: must be 'gauss-seidel' or 'jacobi'"):
        Loop(SYSTEMS["Manipulator_corrected"], "newton")


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_gauss_seidel_order_puts_sources_before_their_direct_consumers(name):
    system = SYSTEMS[name]
    lp = Loop(system)
    assert sorted(lp.order) == sorted(c.name for c in system.components)
    pos = {n: i for i, n in enumerate(lp.order)}
    edges = _feedthrough_edges(system)
    assert edges, name  # every closed loop has some direct feedthrough (trajectory -> controller)
    for src, dst in edges:
        assert pos[src] < pos[dst], (src, dst)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_jacobi_steps_in_component_order(name):
    system = SYSTEMS[name]
    assert Loop(system, JACOBI).order == [c.name for c in system.components]


def _two_encoders(wires):
    comps = (ComponentDescription("a", ENCODER, EncoderParams()), ComponentDescription("b", ENCODER, EncoderParams()))
    scenario = SYSTEMS["Manipulator_corrected"].scenario
    return SystemDescription("Loopy", comps, wires, scenario, "two encoders")


def test_an_algebraic_loop_is_refused_under_gauss_seidel_only():
    system = _two_encoders(vector_connections(("a", "y", "b", "x"), ("b", "y", "a", "x")))
    with pytest.raises(ValueError, match=r"Loopy: algebraic loop through direct feedthrough between a, b: "
                                         r"run it with algorithm='jacobi'"):
        Loop(system, GAUSS_SEIDEL)
    lp = Loop(system, JACOBI)
    lp.point(0.0, full=True)
    lp.advance(0.0, 1e-3)
    lp.point(1e-3, full=True)
    assert lp.finite()


def test_an_input_connected_only_in_part_is_refused():
    system = _two_encoders((("a", "y[1]", "b", "x[1]"), ("a", "y[3]", "b", "x[3]")))
    with pytest.raises(ValueError, match=r"Loopy: input b.x is connected only in part"):
        Loop(system)


def test_element_wiring_may_permute_elements():
    wires = (("a", "y[1]", "b", "x[3]"), ("a", "y[2]", "b", "x[1]"), ("a", "y[3]", "b", "x[2]"))
    lp = Loop(_two_encoders(wires))
    assert lp.order == ["a", "b"]
    lp.fixed[("a", "x")] = [1.0, 2.0, 3.0]
    lp.point(0.0, full=True)
    assert lp.values[("a", "y")] == [1.0, 2.0, 3.0]
    assert lp.values[("b", "y")] == [2.0, 3.0, 1.0]  # b.x[3] = a.y[1] etc.


def test_unconnected_inputs_are_fixed_at_their_start_and_drive_the_models():
    system = SYSTEMS["Manipulator_corrected"]
    lp, ref = Loop(system), Loop(system)
    assert lp.fixed == {("plant", "tau_ext"): [0.0, 0.0, 0.0]}
    lp.fixed[("plant", "tau_ext")] = [1.5, 0.0, -0.25]
    lp.point(0.0, full=True)
    ref.point(0.0, full=True)
    d, d0 = lp.values[("plant", "tau_d")], ref.values[("plant", "tau_d")]
    assert [a - b for a, b in zip(d, d0)] == pytest.approx([1.5, 0.0, -0.25], abs=1e-12)
    assert lp.values[("plant", "x")] == ref.values[("plant", "x")]  # x is a state output


# --- one step by hand ---------------------------------------------------------------------------
def _models(system):
    return {c.name: c.kind.model(c.params) for c in system.components}


def test_gauss_seidel_first_point_by_hand():
    """At t_0 every source comes first: the encoder sees x(0), the controller the encoder's y(0)
    and the reference at 0; the plant samples again with the controller's u(0) before advancing."""
    system = SYSTEMS["Manipulator_encoder"]
    m = _models(system)
    lp = Loop(system)
    lp.point(0.0, full=True)
    x0 = m["plant"].x
    y0 = m["encoder"].output(0.0, x0)
    m["trajectory"].output(0.0)
    u0 = m["controller"].output(0.0, y0, m["trajectory"].xd, m["trajectory"].vd, m["trajectory"].ad)
    assert _bits(lp.values[("encoder", "y")]) == _bits(y0)
    assert _bits(lp.values[("controller", "u")]) == _bits(u0)
    h = system.step
    lp.advance(0.0, h)
    m["plant"].output(0.0, u0, [0.0, 0.0, 0.0])
    for name in ("plant", "encoder", "controller", "trajectory"):
        m[name].advance(h, 0.0)
    lp.point(h, full=True)
    assert _bits(lp.values[("plant", "x")]) == _bits(m["plant"].x)
    assert _bits(lp.values[("plant", "v")]) == _bits(m["plant"].v)


def test_jacobi_uses_the_previous_points_values_by_hand():
    system = SYSTEMS["Manipulator_encoder"]
    h = system.step
    m = _models(system)
    lp = Loop(system, JACOBI)
    zero = [0.0, 0.0, 0.0]
    # values of the previous point: at t_0 the start values (zeros)
    prev = {"x": zero, "y": zero, "u": zero, "xd": zero, "vd": zero, "ad": zero}
    for k in range(4):
        tf, t = _tf(k, h), k * h
        lp.point(tf, full=True)
        m["plant"].output(tf, prev["u"], zero)
        m["encoder"].output(tf, prev["x"])
        m["controller"].output(tf, prev["y"], prev["xd"], prev["vd"], prev["ad"])
        m["trajectory"].output(tf)
        now = {"x": m["plant"].x, "y": list(m["encoder"].y), "u": list(m["controller"].u),
               "xd": m["trajectory"].xd, "vd": m["trajectory"].vd, "ad": m["trajectory"].ad}
        assert _bits(lp.values[("plant", "x")]) == _bits(now["x"])
        assert _bits(lp.values[("encoder", "y")]) == _bits(now["y"])
        assert _bits(lp.values[("controller", "u")]) == _bits(now["u"])
        assert _bits(lp.values[("trajectory", "xd")]) == _bits(now["xd"])
        if k == 0:
            # Jacobi at t_0: the encoder saw the start value 0, not x(0) as Gauss-Seidel does
            assert now["y"] == zero and now["x"] != zero
        lp.advance(t, h)
        # then every model with inputs samples those of t_k and all advance
        m["plant"].output(t, now["u"], zero)
        m["encoder"].output(t, now["x"])
        m["controller"].output(t, now["y"], now["xd"], now["vd"], now["ad"])
        for name in ("plant", "encoder", "controller", "trajectory"):
            m[name].advance(h, t)
        prev = now


def test_gauss_seidel_and_jacobi_differ_but_both_stay_finite():
    system = SYSTEMS["Manipulator_encoder"]
    h = system.step
    gs, ja = _run(Loop(system), h, 0, 5), _run(Loop(system, JACOBI), h, 0, 5)
    assert gs != ja
    cols = columns(system)
    i = cols.index("encoder.y[1]")
    assert struct.unpack("<d", ja[0][i])[0] == 0.0 and struct.unpack("<d", gs[0][i])[0] != 0.0


# --- state --------------------------------------------------------------------------------------
@pytest.mark.parametrize("algorithm", [GAUSS_SEIDEL, JACOBI])
@pytest.mark.parametrize("name", ["Manipulator_corrected", "Manipulator_encoder", "Manipulator_actuator",
                                  "Manipulator_baseline", "Manipulator_adrc"])
def test_get_set_state_restores_a_bit_identical_continuation(name, algorithm):
    system = SYSTEMS[name]
    h = system.step
    lp = Loop(system, algorithm)
    _run(lp, h, 0, 6)
    state = json.loads(json.dumps(lp.get_state()))
    reference = _run(lp, h, 6, 6)

    fresh = Loop(system, algorithm)
    fresh.set_state(state)
    assert _run(fresh, h, 6, 6) == reference

    lp.set_state(json.loads(json.dumps(state)))  # the same loop, moved on: back again
    assert _run(lp, h, 6, 6) == reference


def test_state_values_round_trip_scalars_and_vectors():
    lp = Loop(SYSTEMS["Manipulator_corrected"])
    lp.point(0.0, full=True)
    state = lp.get_state()
    assert {(n, o) for n, o, _ in state["values"]} == set(lp.values)
    other = Loop(SYSTEMS["Manipulator_corrected"])
    other.set_state(json.loads(json.dumps(state)))
    assert {k: _bits(v) for k, v in other.values.items()} == {k: _bits(v) for k, v in lp.values.items()}
    assert isinstance(other.values[("plant", "energy")], float)


# --- columns, row, refresh, finite ------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_columns_are_components_times_outputs_with_elements(name):
    system = SYSTEMS[name]
    expected = []
    for c in system.components:
        for s in c.kind.outputs:
            if s.size:
                expected += [f"{c.name}.{s.name}[{j}]" for j in range(1, s.size + 1)]
            else:
                expected.append(f"{c.name}.{s.name}")
    assert columns(system) == tuple(expected)
    assert len(set(expected)) == len(expected)
    assert Loop(system, JACOBI).columns() == tuple(expected)


@pytest.mark.parametrize("name", RUNNABLE)
def test_row_matches_columns_after_a_full_point(name):
    system = SYSTEMS[name]
    lp = Loop(system)
    lp.point(0.0, full=True)
    row = lp.row()
    cols = lp.columns()
    assert len(row) == len(cols)
    assert all(isinstance(v, float) for v in row)
    # element j of an output is its value's j-th element
    at = dict(zip(cols, row))
    for c in system.components:
        for s in c.kind.outputs:
            v = lp.values[(c.name, s.name)]
            if s.size:
                assert [at[f"{c.name}.{s.name}[{j}]"] for j in range(1, s.size + 1)] == list(v)
            else:
                assert at[f"{c.name}.{s.name}"] == v


def test_a_point_not_full_reads_only_the_connected_outputs():
    system = SYSTEMS["Manipulator_corrected"]
    lp = Loop(system)
    before = dict(lp.values)
    lp.point(0.0, full=False)
    read = {k for k in lp.values if k not in before or _bits(lp.values[k]) != _bits(before[k])}
    connected = {(src, sv.split("[")[0]) for src, sv, _, _ in system.connections}
    assert read <= connected
    assert ("plant", "energy") not in lp.values  # lazy and unconnected: never read


def test_refresh_samples_one_component_and_returns_all_its_outputs():
    system = SYSTEMS["Manipulator_corrected"]
    lp = Loop(system)
    lp.point(0.0, full=True)
    out = lp.refresh("controller", 0.0)
    assert list(out) == [s.name for s in system.component("controller").kind.outputs]
    assert _bits(out["u"]) == _bits(lp.values[("controller", "u")])  # same inputs: same sample
    with pytest.raises(KeyError):
        lp.refresh("nobody", 0.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_finite_detects_a_non_finite_connected_output(bad):
    lp = Loop(SYSTEMS["Manipulator_corrected"])
    lp.point(0.0)
    assert lp.finite()
    lp.values[("controller", "u")] = [0.0, bad, 0.0]
    assert not lp.finite()


def test_c32_as_printed_changes_the_plant_model():
    system = SYSTEMS["Manipulator_corrected"]
    a, b = Loop(system), Loop(system, c32_as_printed=True)
    assert a.models["plant"].model.c32 == -b.models["plant"].model.c32 != 0.0
    assert a.models["controller"].model.c32 == -b.models["controller"].model.c32

