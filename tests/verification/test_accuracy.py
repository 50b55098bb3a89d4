"""The per-demo accuracy table of every report."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.synthetic import synthetic_linear
from seds_casadi.verification.accuracy import COLUMNS, accuracy

A = np.array([[-1.0, 0.5], [-0.5, -1.0]])


def test_the_true_field_scores_zero_and_reaches_the_target():
    demos = synthetic_linear(A, np.zeros(2), np.array([[2.0, 1.0], [-1.0, 2.0]]), dt=0.01,
                             n_steps=300)
    table = accuracy(lambda X: X @ A.T, demos)
    assert [r["demo"] for r in table["rows"]] == [0, 1] and table["all"]["demo"] == "all"
    assert set(COLUMNS) <= set(table["all"])
    assert table["all"]["eq23"] < 1e-9 and table["all"]["velocity_rmse"] < 1e-9
    for row in table["rows"]:  # the rollout is Euler, the demo exact: close, not equal
        assert row["dtw"] / row["n_samples"] < 0.01 and row["swept_area"] < 0.05
        assert row["final_distance"] < 0.05


def test_a_diverging_field_gives_no_rollout_scores_and_a_bad_argument_is_refused():
    demos = synthetic_linear(A, np.zeros(2), np.array([[2.0, 1.0]]), dt=0.01, n_steps=100)
    table = accuracy(lambda X: 50.0 * X, demos)
    assert table["rows"][0]["final_distance"] is None or table["rows"][0]["final_distance"] > 1
    with pytest.raises(InputError, match="Expected demos as a Demos object"):
        accuracy(lambda X: X, demos.X)
