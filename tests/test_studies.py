"""The studies behind docs/paper-reproduction.md run and say what the report says (quick ones)."""

import re

from ftmanip import studies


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
