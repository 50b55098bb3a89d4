"""Starts and sweeps in worker processes give the serial results."""

import numpy as np
import pytest

from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.fit.config import FitConfig


def test_parallel_sweep_and_starts_equal_serial():
    from seds_casadi.fit.selection import fit_seds

    demos = synthetic_nonlinear(np.array([[2.0, 1.0], [-1.5, 2.0]]), dt=0.02, n_steps=50,
                                noise=0.01, random_state=1)
    args = (demos.X, demos.Xd, demos.target)
    serial = fit_seds(*args, FitConfig(k_range=(1, 3)))
    parallel = fit_seds(*args, FitConfig(k_range=(1, 3), n_jobs=2))
    assert serial.n_components == parallel.n_components
    for k in serial.bic:
        assert abs(serial.bic[k] - parallel.bic[k]) <= 1e-10 * max(1.0, abs(serial.bic[k]))
    np.testing.assert_allclose(parallel.result.model.means, serial.result.model.means,
                               rtol=1e-10, atol=1e-12)
    s2 = fit_seds(*args, FitConfig(n_components=2, n_starts=2))
    p2 = fit_seds(*args, FitConfig(n_components=2, n_starts=2, n_jobs=2))
    assert [s.objective_value for s in s2.starts] == pytest.approx(
        [s.objective_value for s in p2.starts], rel=1e-10)
