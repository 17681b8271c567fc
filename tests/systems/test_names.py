"""Signal names and evaluation windows, each declared once: ftmanip.systems.signals.Signals against the
systems' components and wiring and the reference's columns; ftmanip.analysis.metrics.WINDOWS shared by
``ftmanip run``'s summary and a sweep's row."""

from __future__ import annotations

import pytest

from ftmanip.analysis import metrics
from ftmanip.systems import inprocess
from ftmanip.systems.catalogue import SYSTEMS

EVERY_LAW = ("x", "v", "tau_d", "xd", "vd", "ad", "u", "tau", "x_hat", "v_hat")


@pytest.mark.parametrize("system", SYSTEMS.values(), ids=lambda s: s.name)
def test_the_signals_are_the_systems_components_and_wires(system):
    s = system.signals
    names = {c.name for c in system.components}
    assert {s.plant, s.trajectory, s.controller} <= names
    cols = set(inprocess.columns(system))
    for role in EVERY_LAW:
        assert set(s.columns(getattr(s, role))) <= cols, role
    if system.component(s.controller).fmu == "FiniteTimeController":
        for role in ("taud_hat", "s", "omega"):
            assert set(s.columns(getattr(s, role))) <= cols, role
    wires = {(a + "." + va, b + "." + vb) for a, va, b, vb in system.connections}
    feeds = {b: a for a, b in wires}  # input: the output wired to it
    for j in (1, 2, 3):
        src = feeds[s.column(s.of(s.plant, "u"), j)]
        if src != s.column(s.u, j):  # a component between controller and plant (an actuator) fed by u[j]
            between = src.split(".")[0]
            assert between not in (s.plant, s.controller, s.trajectory), src
            assert (s.column(s.u, j), s.column(s.of(between, "u"), j)) in wires, src
        for ref in (s.xd, s.vd, s.ad):
            assert (s.column(ref, j), s.column(s.of(s.controller, ref.split(".")[1]), j)) in wires


def test_a_system_without_a_role_says_which():
    import dataclasses

    system = SYSTEMS["Manipulator_corrected"]
    bare = dataclasses.replace(system, components=tuple(c for c in system.components if c.name != "trajectory"))
    with pytest.raises(KeyError, match="no trajectory component 'trajectory'"):
        bare.signals


def test_the_summary_and_a_sweep_row_measure_on_the_same_windows():
    """``ftmanip run``'s summary (metrics.summarize) and a sweep sample's row (the default window)
    read the same errors on the same windows: equal to the last bit."""
    from ftmanip.analysis.sweep import evaluate

    r = inprocess.simulate(SYSTEMS["Manipulator_corrected"])
    s = metrics.summarize(r)
    row = evaluate(r, None, 1e-2, {})
    t = r["time"]
    assert t[-1] > metrics.WINDOWS.tracking > metrics.WINDOWS.velocity > metrics.WINDOWS.disturbance > 0
    assert [row[f"tracking_max[{j}]"] for j in (1, 2, 3)] == s.tracking_max
    assert row["velocity_err_max"] == max(s.velocity_max)
    assert row["Ttol"] == s.Ttol and row["Tc"] == s.Tc and row["Ta"] == s.Ta
    # a window that starts later sees no more than the default one
    late = evaluate(r, (metrics.WINDOWS.tracking + 1.0, float(t[-1])), 1e-2, {})
    assert late["tracking_max"] <= row["tracking_max"]
