import inspect

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.fit.estimator import SEDS
from seds_casadi.fit.initial import fit_em, stabilize
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.verification.measures import eq23

# Curl-field demos (data.curl_field): curved but globally stable, d = 2, 3 demos x 150 samples.
DEMOS = synthetic_nonlinear([[3.0, 0.5], [-1.0, 3.0], [2.0, -2.5]], n_steps=150, dt=0.02)


@pytest.fixture(scope="module")
def fitted():
    # the configuration pooled arrays get by default (fit.config.RECOMMENDED_POOLED)
    return SEDS(n_components=3, objective="likelihood", lyapunov="learned").fit(DEMOS)


def test_estimator_returns_certified_accurate_model(fitted):
    assert fitted.verification_.certified
    assert fitted.model_.meta["verification"] == fitted.verification_.statement
    assert fitted.n_components_ == 3
    e = eq23(DEMOS.Xd, fitted.predict(DEMOS.X))
    # A 3-component SEDS model of this smooth field: measured e = 0.087; Algorithm 1's guess
    # scores 0.57, so the bound checks that the solve learned the curvature.
    assert e < 0.15
    guess = stabilize(fit_em(DEMOS.X, DEMOS.Xd, 3, random_state=0), DEMOS.target, DEFAULT_MARGIN)
    assert e < eq23(DEMOS.Xd, guess.velocity(DEMOS.X))


def test_fit_with_arrays_matches_fit_with_demos(fitted):
    # pooled arrays cannot be rolled out or left out by demo: the default falls back to fitted's
    other = SEDS(n_components=3).fit(DEMOS.X, DEMOS.Xd, attractor=DEMOS.target)
    assert other.solve_result_.info.get("rollout_start") is None
    np.testing.assert_allclose(other.model_.means, fitted.model_.means, rtol=1e-6, atol=1e-8)


def test_mse_objective_fits_too():
    est = SEDS(n_components=2, objective="mse").fit(DEMOS)
    assert est.verification_.certified
    assert eq23(DEMOS.Xd, est.predict(DEMOS.X)) < 0.1  # measured 0.028
    assert est.solve_result_.info["density_weight"] == 1e-3 and est.solve_result_.status == "optimal"
    plain = SEDS(n_components=2, objective="mse", density_weight=0.0).fit(DEMOS)
    assert plain.solve_result_.info["density_weight"] == 0.0  # eq. 21 alone on request


def test_init_only_stores_and_params_round_trip():
    est = SEDS(n_components="bic", objective="mse", n_starts=2)
    assert est.get_params()["n_components"] == "bic"
    assert not hasattr(est, "model_")
    est.set_params(n_starts=3)
    assert est.n_starts == 3
    with pytest.raises(InputError, match="Unknown parameter 'n_start'"):
        est.set_params(n_start=3)


def test_unknown_keyword_arguments_are_rejected():
    # python-control's kwargs meta-test: no public entry point swallows **kwargs
    from seds_casadi.fit import estimator, multistart, selection

    for fn in (SEDS.__init__, SEDS.fit, selection.fit_seds, multistart.multistart):
        kinds = {p.kind for p in inspect.signature(fn).parameters.values()}
        assert inspect.Parameter.VAR_KEYWORD not in kinds, fn
    with pytest.raises(TypeError):
        estimator.SEDS(n_component=3)


@pytest.mark.parametrize("kwargs, args, match", [
    ({"objective": "em"}, (DEMOS,),
     "objective as one of 'likelihood', 'mse', 'direction', 'rollout', got 'em'"),
    ({"n_components": 0}, (DEMOS,), "n_components as an integer >= 1 or one of 'auto', 'bic'"),
    ({}, (DEMOS.X,), "Expected Xd"),
    ({}, (DEMOS.X, DEMOS.Xd[:-1]), "Xd with shape"),
    ({}, (DEMOS.X, DEMOS.Xd, [0.0]), "attractor with shape"),
    ({"density_weight": 1e-3}, (DEMOS,), "density_weight = 0 for objective 'rollout'"),
    ({"objective": "mse", "density_weight": -1.0}, (DEMOS,), "density_weight as a finite number >= 0"),
])
def test_bad_fit_inputs(kwargs, args, match):
    with pytest.raises(InputError, match=match):
        SEDS(**kwargs).fit(*args)


@pytest.mark.parametrize("kwargs, match", [
    ({"random_state": "abc"}, r"random_state as an integer .*got 'abc'"),
    ({"random_state": -1}, r"random_state as an integer in 0\.\.4294967295, got -1"),
    ({"random_state": 2**32 - 1, "n_starts": 2}, r"random_state \+ n_starts - 1 <= 4294967295 \(2\*\*32 - 1"),
    ({"random_state": 1.5}, "random_state as an integer"),
    ({"margin": "big"}, r"margin as a finite number >= 0 or None, got 'big'"),
    ({"margin": float("nan")}, "margin as a finite number >= 0 or None, got nan"),
    ({"reg_covar": -1}, "reg_covar as a finite number >= 0, got -1"),
    ({"n_components": "bic", "k_range": (1,)}, r"k_range as \[k_min, k_max\] .*got \(1,\)"),
    ({"n_components": "bic", "k_range": (3, 2)}, "1 <= k_min <= k_max"),
    ({"n_components": True}, "n_components as an integer >= 1 or one of 'auto', 'bic'"),
    ({"n_starts": 0}, "n_starts as an integer >= 1, got 0"),
    ({"encoding": "lmi"}, "encoding as one of 'auto', 'minors', 'cholesky', got 'lmi'"),
    ({"initial_guess": "em"}, "initial_guess as one of 'regression', 'algorithm1', got 'em'"),
    ({"solver": "snopt"}, "solver as one of 'ipopt', 'ipopt-lbfgs', 'sqp', got 'snopt'"),
    ({"solver_options": [("max_iter", 3)]}, r"solver_options as a dict or None, got \[\('max_iter', 3\)\]"),
    ({"verbose": "yes"}, "verbose as a boolean \\(true or false\\), got 'yes'"),
])
def test_every_bad_parameter_is_an_input_error(kwargs, match):
    with pytest.raises(InputError, match=match):
        SEDS(**kwargs).fit(DEMOS)


def test_predict_before_fit():
    from sklearn.exceptions import NotFittedError as SklearnNotFitted

    from seds_casadi.core.exceptions import NotFittedError

    with pytest.raises(NotFittedError, match="not fitted") as info:
        SEDS().predict(np.zeros((1, 2)))
    # the same kinds as scikit-learn's, so callers catching either builtin keep working
    assert isinstance(info.value, InputError)
    assert set(SklearnNotFitted.__mro__[1:3]) <= set(type(info.value).__mro__)


def test_fit_without_attractor_warns_when_the_data_do_not_end_at_the_origin():
    from seds_casadi.core.exceptions import DataWarning

    shifted = DEMOS.X + np.array([5.0, 5.0])
    with pytest.warns(DataWarning, match="no attractor given, so the origin is used"):
        SEDS(n_components=1, require_certified=False).fit(shifted[::10], DEMOS.Xd[::10])


def test_verify_is_one_thing_whatever_was_imported_first():
    import subprocess
    import sys

    code = ("import seds_casadi.app.report, seds_casadi.verification.verify, inspect\n"
            "from seds_casadi import verify\n"
            "import seds_casadi\n"
            "assert inspect.isfunction(verify) and seds_casadi.verify is verify, verify\n"
            "assert verify is seds_casadi.verification.verify.verify\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_identity_metric_reproduces_the_solve_before_the_stability_module():
    """K = 6 Angle likelihood: the objective the code gave before P could be learned (with
    the encoding it then used)."""
    from seds_casadi import load_lasa, protocol_p1
    from seds_casadi.fit.initial import fit_em, stabilize
    from seds_casadi.fit.solve import solve

    demos = protocol_p1(load_lasa("Angle"))
    em = fit_em(demos.X, demos.Xd, 6, attractor=demos.target, random_state=0)
    result = solve(demos.X, demos.Xd, demos.target, stabilize(em, demos.target, margin=1e-3),
                   encoding="minors", rate_bound=1e3)  # the rate bound of that time
    # 81 iterations until the structured gradient (grad_f) changed the rounding; same optimum
    assert result.status == "optimal" and result.iterations == 77
    assert abs(result.objective_value - 12.947249657902104) <= 1e-8  # this deterministic solve's optimum


def test_learned_metric_on_lasa_is_certified_and_more_accurate_than_identity():
    from seds_casadi import load_lasa, protocol_p1
    from seds_casadi.verification.measures import eq23

    demos = protocol_p1(load_lasa("Angle"))
    # the published comparison's setup (bench_lyapunov.py): the paper's Algorithm 1 start and
    # minors encoding
    paper = {"initial_guess": "algorithm1", "encoding": "minors"}
    plain = SEDS(n_components=6, lyapunov="identity", **paper).fit(demos)
    learned = SEDS(n_components=6, lyapunov="learned", **paper).fit(demos)
    assert learned.verification_.certified and not learned.model_.metric_is_identity
    assert "learned Lyapunov metric" in learned.verification_.statement
    e_plain = eq23(demos.Xd, plain.predict(demos.X))
    e_learned = eq23(demos.Xd, learned.predict(demos.X))
    assert e_learned < e_plain - 0.02, (e_learned, e_plain)
    starts = {s.metric_start for s in learned.fit_outcome_.starts}
    assert starts == {"data", "identity"}  # the multi-start includes a P = I start


def test_given_metric_is_used_and_bad_ones_refused():
    from seds_casadi.data.synthetic import synthetic_linear

    A = np.array([[-1.0, 10.0], [0.0, -1.0]])
    demos = synthetic_linear(A, np.zeros(2), np.array([[0.5, 1.0], [-1.0, 0.8]]), dt=0.02,
                             n_steps=150, random_state=0)
    P = np.diag([1.0, 100.0])
    est = SEDS(n_components=1, lyapunov=P).fit(demos)
    np.testing.assert_allclose(est.model_.metric, P * 2 / np.trace(P))
    expected = "lyapunov as one of 'identity', 'learned', 'auto' or a square matrix"
    with pytest.raises(InputError, match=expected):
        SEDS(n_components=1, lyapunov="learnt").fit(demos)
    with pytest.raises(InputError, match="positive definite"):
        SEDS(n_components=1, lyapunov=-np.eye(2)).fit(demos)


def test_the_origin_warning_points_at_the_callers_fit_line():
    from seds_casadi.core.exceptions import DataWarning

    X = np.column_stack([np.linspace(1.0, 3.0, 20), np.ones(20)])
    with pytest.warns(DataWarning, match="the origin is used") as caught, \
            pytest.raises(InputError):
        SEDS(n_components=30).fit(X, -X)  # refused after the warning: K above the samples
    assert caught[0].filename == __file__
