"""The same motion in other units gives the same model, up to the change of units."""

import warnings

import pytest

from seds_casadi import SEDS
from seds_casadi.data.lasa import load_lasa, protocol_p1
from seds_casadi.fit.config import FitConfig
from seds_casadi.nlp.settings import DEFAULT_MARGIN, data_rate
from seds_casadi.verification.measures import eq23

UNITS = {"m/s": (1e-3, 1.0), "um/h": (1e3, 1 / 3600), "km/ms": (1e-6, 1e3)}
"""From mm and s: the length and time factors."""


def _fit(demos, **params):
    # P = I: a jointly learned P is a nonconvex solve whose path round-off can change (Angle,
    # K = 3: 131 iterations in mm/s, 233 in m/s, eq. 23 0.331 and 0.325); the defaults that
    # carry units are what is checked here
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = SEDS(require_certified=False, lyapunov="identity", **params).fit(demos)
    return est, eq23(demos.Xd, est.predict(demos.X))


def test_default_margin_is_relative_to_the_data_rate():
    demos = protocol_p1(load_lasa("Angle"))
    for length, time in UNITS.values():
        scaled = demos.rescaled(length, time)
        config = FitConfig(n_components=2).with_margin_for(scaled.X, scaled.Xd, scaled.target)
        rate = data_rate(demos.X, demos.Xd, demos.target)
        assert config.margin == pytest.approx(DEFAULT_MARGIN * rate / time, rel=1e-9)
    given = FitConfig(n_components=2, margin=0.5)
    assert given.with_margin_for(demos.X, demos.Xd, demos.target).margin == 0.5


def test_one_shape_in_four_unit_systems_gives_the_same_fit():
    demos = protocol_p1(load_lasa("Angle"))
    _, reference = _fit(demos, n_components=3)
    for length, time in UNITS.values():
        est, e = _fit(demos.rescaled(length, time), n_components=3)
        assert est.verification_.certified
        assert e == pytest.approx(reference, abs=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("shape", ["Angle", "Sine", "CShape"])
def test_k_chosen_and_accuracy_are_the_same_in_four_unit_systems(shape):
    demos = protocol_p1(load_lasa(shape))
    ref, reference = _fit(demos, n_components="bic", k_range=(2, 5))
    for length, time in UNITS.values():
        est, e = _fit(demos.rescaled(length, time), n_components="bic", k_range=(2, 5))
        assert est.n_components_ == ref.n_components_
        assert e == pytest.approx(reference, abs=1e-3)
