"""Names of generated C: identifiers that compile and clash with nothing."""

import pytest

from seds_casadi.app.deploy import default_name
from seds_casadi.core.exceptions import InputError
from seds_casadi.io.cnames import check_name, name_problem


@pytest.mark.parametrize("name, problem", [
    ("int", "a C keyword"), ("_Bool", "not letters"), ("restrict", "a C keyword"),
    ("typeof", "a C keyword"), ("class", "a C++ keyword"), ("exp", "C standard library"),
    ("casadi_f0", "CasADi's own prefix"), ("9lives", "not letters"), ("a-b", "not letters"),
    ("x" * 64, "not letters"), ("", "not letters"), (None, "not letters"),
])
def test_reserved_and_malformed_names_are_refused(name, problem):
    assert problem in name_problem(name)
    with pytest.raises(InputError, match=r"^--name: expected a C identifier"):
        check_name(name, "--name")


@pytest.mark.parametrize("name", ["seds", "Int", "int_model", "model_2", "x" * 63])
def test_ordinary_names_pass(name):
    assert check_name(name) == name


@pytest.mark.parametrize("stem, name", [("int", "m_int"), ("9lives", "m_9lives"), ("my model", "my_model"),
                                        ("exp", "m_exp"), ("casadi_x", "m_casadi_x")])
def test_default_names_from_file_names_are_valid(stem, name):
    assert default_name(f"/a/{stem}.json") == name
    assert name_problem(name) is None
