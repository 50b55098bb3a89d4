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


def test_unknown_initial_guess_is_refused_before_any_work():
    from seds_casadi.fit.selection import fit_seds

    X = np.random.default_rng(0).standard_normal((40, 2))
    with pytest.raises(InputError, match="initial_guess as one of 'regression', 'algorithm1', got 'em'"):
        fit_seds(X, -X, np.zeros(2), FitConfig(k_range=(1, 3), initial_guess="em"))
