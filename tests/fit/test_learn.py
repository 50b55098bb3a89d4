"""One entry for both motion orders."""

from seds_casadi.fit import learn
from seds_casadi.fit.config import FitConfig


def test_the_order_chooses_the_learner(monkeypatch):
    import numpy as np

    calls = []
    monkeypatch.setattr(learn, "fit_seds", lambda *args, **kw: calls.append(("first", kw)) or "1")
    monkeypatch.setattr(learn, "fit_states", lambda *args, **kw: calls.append(("second", kw)) or "2")
    X = np.random.default_rng(0).normal(size=(20, 2))  # learn refuses degenerate data first
    assert learn.learn(X, -X, None, FitConfig(n_components=1)) == "1"
    assert learn.learn(X, -X, None, FitConfig(n_components=1, order=2), init_model="m") == "2"
    assert [c[0] for c in calls] == ["first", "second"] and calls[1][1]["init_model"] == "m"


def test_rollout_objective_refines_the_likelihood_fit_and_needs_demos():
    import numpy as np
    import pytest

    from seds_casadi import SEDS
    from seds_casadi.core.exceptions import InputError
    from seds_casadi.data.synthetic import synthetic_nonlinear

    demos = synthetic_nonlinear([[2.0, 1.0], [-1.5, 1.5], [1.0, -2.0]], n_steps=120)
    est = SEDS(n_components=2, objective="rollout", lyapunov="identity").fit(demos)
    assert est.verification_.certified
    assert est.solve_result_.info["rollout_start"]["objective"] == "likelihood"
    assert est.n_components_ == 2
    with pytest.raises(InputError, match="objective 'rollout'"):
        SEDS(n_components=2, objective="rollout").fit(demos.X, demos.Xd, np.zeros(2))


def test_degenerate_data_is_bad_input_before_any_start():
    import numpy as np
    import pytest

    from seds_casadi.core.exceptions import InputError

    X = np.column_stack([np.linspace(1, 0, 20), np.linspace(1, 0, 20) ** 2])
    with pytest.raises(InputError, match="velocities: expected velocities that are not all zero"):
        learn.learn(X, np.zeros_like(X), np.zeros(2), FitConfig(n_components=2))
