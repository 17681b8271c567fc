"""ftmanip.core.names: element names are built and parsed back by one helper."""

import pytest

from ftmanip.core import names


@pytest.mark.parametrize("name, size", [("x", 3), ("tau_d", 1), ("plant.x", 3), ("energy", 0), ("a", 12)])
def test_split_inverts_elements(name, size):
    out = names.elements(name, size)
    assert len(out) == max(size, 1)
    assert [names.split(e) for e in out] == ([(name, i) for i in range(1, size + 1)] if size else [(name, None)])
    assert {names.base(e) for e in out} == {name}


@pytest.mark.parametrize("text", ["x[", "x[]", "x[a]", "x]", "x[1", "x"])
def test_a_name_that_is_no_element_stays_whole(text):
    assert names.split(text) == (text, None)


def test_element_names_of_a_joint_vector():
    assert [names.element("u", j) for j in names.JOINTS] == ["u[1]", "u[2]", "u[3]"] == names.elements("u")
