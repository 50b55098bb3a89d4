"""The one option validator: each constraint accepts what it says and names it when it refuses."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.core.params import (
    Boolean,
    Integer,
    IntegerRange,
    Nothing,
    OddInteger,
    Options,
    Real,
    SquareMatrix,
    Subset,
    Table,
    Text,
    Vector,
    accepts,
    check,
    expected_text,
    validate,
)

CASES = [
    (Integer(1), [1, 7, np.int64(3)], [0, 1.0, True, "2", None]),
    (Integer(0, 5), [0, 5], [-1, 6]),
    (Real(0), [0, 0.5, 3, np.float32(2.0)], [-1e-9, float("nan"), float("inf"), True, "1"]),
    (Real(0, strict=True), [1e-12], [0.0]),
    (Options(("a", "b")), ["a", "b"], ["c", 1, None]),
    (Options((1, 2)), [1, 2], [True, 1.0, 3]),
    (OddInteger(3), [3, 5, 101], [1, 4, 5.0]),
    (IntegerRange(1), [(1, 1), [2, 5]], [(0, 2), (3, 2), (1,), (1.0, 2), "12"]),
    (Boolean(), [True, False, np.bool_(True)], [1, "yes", None]),
    (Text(), ["x"], [1, None]),
    (Table(), [{}, {"a": 1}], [[("a", 1)], None]),
    (Nothing(), [None], [0, ""]),
    (Vector(), [[1.0, 2], (0,)], [[], [1, "a"], [True], [float("nan")]]),
    (Subset(("x", "y", "z")), [["x"], ["z", "x"], ("x", "y", "z")], [[], ["x", "x"], ["w"], "xy", [1]]),
    (SquareMatrix(), [[[1.0]], [[1, 0], [0, 2]], np.eye(3)], [[[1, 0]], [], "ab", [[True, 0], [0, 1]],
                                                           [[float("inf")]]]),
]


@pytest.mark.parametrize("rule, good, bad", CASES, ids=[type(c[0]).__name__ for c in CASES])
def test_each_constraint_accepts_what_it_says(rule, good, bad):
    assert all(accepts(rule, v) for v in good)
    assert not any(accepts(rule, v) for v in bad)


def test_alternatives_and_messages_name_the_option_and_the_value():
    rule = (Integer(1), Options(("bic",)))
    assert expected_text(rule) == "an integer >= 1 or 'bic'"
    assert check("n_components", "bic", rule) == "bic"
    with pytest.raises(InputError, match=r"^Expected n_components as an integer >= 1 or 'bic', got 0$"):
        check("n_components", 0, rule)
    with pytest.raises(InputError, match="got an array with shape"):
        check("P", np.zeros((2, 3)), SquareMatrix())
    assert Options((1, 2), "1 or 2 (the order)").expected == "1 or 2 (the order)"


def test_validate_checks_every_declared_option():
    validate({"a": 1, "b": "x"}, {"a": Integer(0), "b": Text()})
    with pytest.raises(InputError, match="Expected b as a string, got 2"):
        validate({"a": 1, "b": 2}, {"a": Integer(0), "b": Text()})


def test_integer_options_take_numpy_integers_but_no_floats_or_bools():
    from seds_casadi.model.gmm import check_order

    rule = Options((1, 2))
    assert accepts(rule, np.int64(2)) and accepts(rule, 1)
    assert not accepts(rule, 2.0) and not accepts(rule, True) and not accepts(rule, np.int64(3))
    assert check_order(np.int64(2)) == 2 and type(check_order(np.int64(2))) is int
