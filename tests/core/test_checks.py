"""Input checks of arrays and integers."""

import numpy as np
import pytest

from seds_casadi.core.checks import as_array, check_dim, check_positive_int
from seds_casadi.core.exceptions import InputError


def test_as_array_returns_finite_floats_and_names_what_is_wrong():
    assert as_array("X", [[1, 2]], 2, "(n, 2)").dtype == float
    with pytest.raises(InputError, match=r"Expected X with shape \(n, 2\), got \(2,\)"):
        as_array("X", [1, 2], 2, "(n, 2)")
    with pytest.raises(InputError, match="Expected finite values in X, got 1 NaN or inf entries"):
        as_array("X", [[1.0, np.nan]], 2, "(n, 2)")
    with pytest.raises(InputError, match="Expected X as a numeric array"):
        as_array("X", [["a"]], 2, "(n, 2)")


def test_dimension_and_integer_checks():
    check_dim("X", np.zeros((3, 2)), 1, 2, "(n, 2)")
    with pytest.raises(InputError, match=r"got \(3, 4\)"):
        check_dim("X", np.zeros((3, 4)), 1, 2, "(n, 2)")
    assert check_positive_int("K", np.int64(4)) == 4
    for bad in (0, True, 2.0, "3"):
        with pytest.raises(InputError, match="Expected K"):
            check_positive_int("K", bad)
    assert check_positive_int("n", 0, minimum=0) == 0
