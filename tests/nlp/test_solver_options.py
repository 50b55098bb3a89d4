"""The user's solver options are checked by the solvers' own rules, one option at a time."""

import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.nlp.solver_options import (
    check_solver_options,
    ipopt_option_names,
    solver_option_problems,
)


def test_ipopt_lists_its_own_options():
    names = ipopt_option_names()
    assert {"max_iter", "tol", "mu_strategy", "linear_solver", "print_level"} <= set(names)
    assert len(names) > 200  # the installed Ipopt's full list, advanced options included


@pytest.mark.parametrize("options, problem", [
    ({"max_iter": -5}, ("max_iter", "expected an integer >= 0 (Ipopt's default 3000), got -5")),
    ({"max_itr": 5}, ("max_itr", "expected an Ipopt option (did you mean 'max_iter'?), got an unknown key")),
    ({"max_iter": "many"}, ("max_iter", "expected an integer, got 'many'")),
    ({"tol": "1e-3"}, ("tol", "expected a number, got '1e-3'")),
    ({"tol": -1.0}, ("tol", "expected a number > 0 (Ipopt's default 1e-08), got -1.0")),
    ({"mu_strategy": "fast"}, ("mu_strategy", "expected one of 'monotone', 'adaptive', got 'fast'")),
    ({"print_level": 99}, ("print_level", "expected an integer with 0 <= print_level <= 12 "
                                          "(Ipopt's default 5), got 99")),
    ({"tol": 1e-6, "max_iter": 10, "hessian": "exact", "structured_hessian": False}, None),
])
def test_ipopt_options(options, problem):
    assert solver_option_problems("ipopt", options) == problem


@pytest.mark.parametrize("options, problem", [
    ({"max_itr": 3}, ("max_itr", "expected an option of sqpmethod (did you mean 'max_iter'?), got an "
                                 "unknown key")),
    ({"tol_pr": "small"}, ("tol_pr", "expected a number, got 'small'")),
    ({"print_header": "x"}, ("print_header", "expected true or false, got 'x'")),
    ({"qpsol_options": {"bogus": 1}}, ("qpsol_options", "expected an option of sqpmethod, got an "
                                                        "unknown key 'bogus' in it")),
    ({"max_iter": 20, "tol_du": 1e-5, "qpsol_options": {"printLevel": "none"}}, None),
])
def test_sqp_options(options, problem):
    assert solver_option_problems("sqp", options) == problem


def test_the_python_api_gets_the_same_line():
    with pytest.raises(InputError, match=r"^solver option max_iter: expected an integer >= 0"):
        check_solver_options("ipopt-lbfgs", {"max_iter": -1})
