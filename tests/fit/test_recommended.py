"""The recommended configuration: what the options left None become, for the data at hand
(fit.config.fill_recommended), without a solver."""

import pytest

from seds_casadi.fit.config import (
    BIC_K_RANGE,
    RECOMMENDED,
    RECOMMENDED_ONE_DEMO,
    RECOMMENDED_ORDER_2,
    RECOMMENDED_POOLED,
    VALIDATION_K_RANGE,
    fill_recommended,
)
from seds_casadi.fit.estimator import SEDS


def _key(cfg):
    return (cfg.n_components, cfg.k_range, cfg.select, cfg.objective, cfg.lyapunov)


@pytest.mark.parametrize("kwargs, n_demos, expected", [
    # nothing given: K = 6, P by validation, the likelihood fit refined by rollouts
    ({}, 7, (6, None, "validation", "rollout", "auto")),
    # one demo leaves none out; pooled arrays cannot be rolled out either
    ({}, 1, (6, None, "bic", "rollout", "learned")),
    ({}, 0, (6, None, "bic", "likelihood", "learned")),
    # a fixed K still has P to choose
    ({"n_components": 6}, 4, (6, None, "validation", "rollout", "auto")),
    # nothing left to choose by validation
    ({"n_components": 6, "lyapunov": "identity"}, 4, (6, None, "bic", "rollout", "identity")),
    # the user's range and "bic" keep the paper's BIC, with the learned metric
    ({"k_range": (2, 5)}, 4, (None, (2, 5), "bic", "rollout", "learned")),
    ({"n_components": "bic"}, 4, (None, BIC_K_RANGE, "bic", "rollout", "learned")),
    ({"n_components": "auto"}, 4, (None, VALIDATION_K_RANGE, "validation", "rollout", "auto")),
    ({"n_components": "auto"}, 0, (None, BIC_K_RANGE, "bic", "likelihood", "learned")),
    # what is given is kept
    ({"objective": "mse", "select": "bic", "n_components": "auto"}, 4,
     (None, BIC_K_RANGE, "bic", "mse", "learned")),
    ({"order": 2}, 4, (6, None, "bic", "mse", "identity")),
])
def test_estimator_fills_what_is_left_none(kwargs, n_demos, expected):
    assert _key(SEDS(**kwargs)._check_params(n_demos=n_demos)) == expected


def test_recommendations_differ_only_where_the_data_forbid():
    assert RECOMMENDED["objective"] == RECOMMENDED_ONE_DEMO["objective"] == "rollout"
    assert RECOMMENDED_POOLED["objective"] == "likelihood"
    assert RECOMMENDED_ORDER_2["objective"] == "mse"
    filled = fill_recommended(1, None)
    assert filled["n_components"] == RECOMMENDED["n_components"] == 6
    assert (filled["select"], filled["lyapunov"]) == ("validation", "auto")
