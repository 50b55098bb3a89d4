"""The one BIC (eq. 22)."""

import numpy as np
import pytest

from seds_casadi.data.lasa import load_lasa, protocol_p1
from seds_casadi.fit.criteria import bic
from seds_casadi.fit.initial import select_k_bic
from seds_casadi.model.gmm import parameter_count


def test_bic_matches_eq22_and_picks_a_k():
    demos = protocol_p1(load_lasa("Sine"))
    best, curve, fits = select_k_bic(demos.X, demos.Xd, range(1, 5))
    T = demos.n_samples
    g = fits[2]
    J = -np.mean(g.log_likelihood(demos.X, demos.Xd))
    assert curve[2] == pytest.approx(T * J + 0.5 * parameter_count(2, 2, "em") * np.log(T))
    assert curve[2] == pytest.approx(bic(g, demos.X, demos.Xd))
    assert best == min(curve, key=curve.get)
    assert curve[best] < curve[1]  # Sine is far from a single linear system
