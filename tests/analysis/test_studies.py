"""The studies behind docs/paper-reproduction.md run and say what the report says (quick ones)."""

import re

from ftmanip.analysis import studies


def test_energy_study_shows_E1():
    table = studies.markdown("energy")
    printed, lagrangian = (float(v) for v in re.findall(r"\| ([0-9.e+-]+) \|$", table, re.M))
    assert printed > 0.1 and lagrangian < 1e-9


def test_joint1_force_range_E3():
    lo, hi = studies.joint1_force_range()
    assert -163.0 < lo < -162.0 and 223.0 < hi < 224.0


def test_unknown_study_is_refused_naming_the_choices():
    try:
        studies.markdown("nosuch")
    except ValueError as exc:
        assert "nosuch" in str(exc) and "energy" in str(exc)
    else:
        raise AssertionError("unknown study accepted")


def test_each_ablation_row_undoes_something_of_the_corrected_scenario():
    """A row that sets what the corrected scenario already has would undo nothing (it happened:
    per_joint_bounds=False); each row must change at least one controller parameter."""
    from ftmanip.systems.scenarios import CORRECTED

    c = CORRECTED.controller
    for key, (_, changes) in {**studies.ABLATIONS, **studies.VARIANTS}.items():
        assert any(getattr(c, k) != v for k, v in changes.items()), key


def test_observer_bound_15_with_the_section_v_values():
    # (15) by hand: ||e_x(0)|| = pi sqrt(11/9), ||e_v(0)|| = sqrt(70); sigma0 = sigma2 = 1.5, xi = 0.8
    import math

    n = math.pi * math.sqrt(11 / 9) + math.sqrt(70)
    expected = (math.log(1.5 * n ** 0.2 + 1.5) - math.log(1.5)) / (1.5 * 0.2)
    assert abs(studies.observer_time_bound() - expected) < 1e-12 and 3.2 < expected < 3.3
