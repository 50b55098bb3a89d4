"""The plan of a fit and its run: a fixed K, K by BIC, failures of a sweep."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.fit.config import FitConfig


def test_sweep_survives_a_failing_start_and_says_so(monkeypatch):
    from seds_casadi.core.exceptions import InputError as _InputError
    from seds_casadi.fit import multistart, selection

    demos = synthetic_nonlinear(np.array([[2.0, 1.0], [-1.5, 2.0]]), dt=0.02, n_steps=60,
                                noise=0.01, random_state=0)
    real = multistart.feasible_start

    def failing(em, *args, **kwargs):
        if em.n_components == 2:
            raise _InputError("Initial guess has a stability minor 1.77e-17 below delta/2")
        return real(em, *args, **kwargs)

    monkeypatch.setattr(multistart, "feasible_start", failing)
    out = selection.fit_seds(demos.X, demos.Xd, demos.target, FitConfig(k_range=(1, 3)))
    assert set(out.failed_k) == {2} and "stability minor" in out.failed_k[2]
    assert set(out.bic) == {1, 3}
    assert "BIC chose among 2 of 3 K values" in out.bic_note
    record = out.to_dict()
    assert record["failed_k"]["2"] and record["bic_note"] == out.bic_note
    assert all(s.status != "failed" for s in out.starts)  # the starts of the K that were solved
    with pytest.raises(multistart.StartsFailed, match="every start at K=2 failed"):
        selection.fit_seds(demos.X, demos.Xd, demos.target, FitConfig(n_components=2))


def test_too_many_components_refused_before_any_build():
    import time

    from seds_casadi.fit.selection import fit_seds

    rng = np.random.default_rng(0)
    X = rng.standard_normal((451, 2))
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="n_components <= n_samples \\(451\\), got 1000"):
        fit_seds(X, -X, np.zeros(2), FitConfig(n_components=1000))
    assert time.perf_counter() - t0 < 1.0


def test_three_dimensional_default_encoding_ends_optimal():
    """d = 3 with the default ("auto" -> Cholesky) ends "optimal"; the minors encoding reached
    the iteration limit on this kind of problem (docs/benchmarks.md, convergence matrix)."""
    from seds_casadi.fit.selection import fit_seds

    starts = np.array([[2.0, 1.0, 0.5], [-1.5, 2.0, -1.0], [0.5, -2.0, 1.5]])
    demos = synthetic_nonlinear(starts, dt=0.02, n_steps=60, noise=0.02, random_state=1)
    out = fit_seds(demos.X, demos.Xd, demos.target, FitConfig(n_components=3))
    assert out.result.info["encoding"] == "cholesky"
    assert out.result.status == "optimal" and out.certified


# ---------------------------------------------------------------- the plan, without a solver
def test_plan_fixed_k_and_its_underdetermined_note():
    from seds_casadi.fit.selection import plan_fit

    plan = plan_fit(FitConfig(n_components=3), 100, 2)
    assert plan.kind == "fixed" and plan.ks == (3,) and plan.notes == ()
    thin = plan_fit(FitConfig(n_components=5), 6, 2)
    assert thin.ks == (5,) and "underdetermined" in thin.notes[0]
    with pytest.raises(InputError, match=r"n_components <= n_samples \(4\), got 5"):
        plan_fit(FitConfig(n_components=5), 4, 2)


def test_plan_a_sweep_keeps_the_k_that_fit_the_samples_and_picks_its_criterion():
    from seds_casadi.fit.selection import plan_fit

    lik = plan_fit(FitConfig(k_range=(2, 6)), 4, 2)
    assert lik.kind == "seds-bic" and lik.ks == (2, 3, 4)
    assert plan_fit(FitConfig(k_range=(2, 6), objective="mse"), 50, 2).kind == "em-bic"
    with pytest.raises(InputError, match="No K in 5..6 fits 4 samples"):
        plan_fit(FitConfig(k_range=(5, 6)), 4, 2)


def test_plan_needs_exactly_one_way_to_choose_k_unless_warm():
    from seds_casadi.fit.selection import plan_fit
    from seds_casadi.model.zoo import random_certified

    with pytest.raises(InputError, match="exactly one of n_components and k_range, got neither"):
        plan_fit(FitConfig(), 50, 2)
    with pytest.raises(InputError, match="got both"):
        plan_fit(FitConfig(n_components=2, k_range=(1, 3)), 50, 2)
    warm = plan_fit(FitConfig(), 50, 2, init_model=random_certified(3, 2, seed=0))
    assert warm.kind == "warm" and warm.ks == (3,)
    with pytest.raises(InputError, match="init_model as a GMM with n_dims=3"):
        plan_fit(FitConfig(), 50, 3, init_model=random_certified(3, 2, seed=0))
    with pytest.raises(InputError, match="init_model as a GMM"):
        plan_fit(FitConfig(), 50, 2, init_model="previous.json")
    with pytest.raises(InputError, match="K = 3 at most the 2 samples"):
        plan_fit(FitConfig(), 2, 2, init_model=random_certified(3, 2, seed=0))
