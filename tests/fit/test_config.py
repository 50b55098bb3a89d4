"""FitConfig: every option of a fit, declared once and validated when made."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.fit.config import CONSTRAINTS, SEED_MAX, FitConfig


def test_defaults_are_valid_and_every_field_is_declared():
    config = FitConfig(n_components=3)
    assert set(CONSTRAINTS) == set(config.to_dict())
    assert config.margin is None  # resolved against the data: DEFAULT_MARGIN times its rate
    assert isinstance(FitConfig(n_components=3, margin=1).margin, float)
    assert FitConfig(k_range=[1, 4]).k_range == (1, 4)


@pytest.mark.parametrize("options, match", [
    ({"objective": "em"}, "objective as one of 'likelihood', 'mse', 'direction', 'rollout', got 'em'"),
    ({"n_components": 0}, "n_components as an integer >= 1 or None, got 0"),
    ({"k_range": (3, 1)}, r"k_range as \[k_min, k_max\]"),
    ({"margin": -1}, "margin as a finite number >= 0"),
    ({"lyapunov": "learnt"}, "lyapunov as one of 'identity', 'learned', 'auto' or a square matrix"),
    ({"solver_options": [("tol", 1)]}, "solver_options as a dict or None"),
    ({"order": 3}, r"order as 1 \(first-order motion\) or 2"),
    ({"seed": SEED_MAX, "n_starts": 2}, r"seed \+ n_starts - 1 <= 4294967295"),
    ({"density_weight": 0.1}, "density_weight = 0 for objective 'likelihood'"),
    ({"initial_guess": "em"}, "initial_guess as one of 'regression', 'algorithm1', got 'em'"),
])
def test_each_refusal_names_the_option(options, match):
    with pytest.raises(InputError, match=match):
        FitConfig(**options)


def test_replace_validates_again_and_a_matrix_metric_is_json_ready():
    config = FitConfig(n_components=2, lyapunov=np.diag([2.0, 1.0]))
    assert config.to_dict()["lyapunov"] == [[2.0, 0.0], [0.0, 1.0]]
    assert config.replace(objective="mse").objective == "mse"
    with pytest.raises(InputError):
        config.replace(n_starts=0)
