import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.demos import Demo, Demos
from seds_casadi.data.lasa import load_lasa
from seds_casadi.data.preprocess import preprocess

BAD_DEMOS = [
    (lambda: Demo([[0.0, np.nan], [1.0, 1.0]], [[0.0, 0.0]] * 2, [0.0, 1.0]), "finite"),
    (lambda: Demo([[0.0, np.inf], [1.0, 1.0]], [[0.0, 0.0]] * 2, [0.0, 1.0]), "finite"),
    (lambda: Demo([0.0, 1.0], [0.0, 1.0], [0.0, 1.0]), r"positions with shape \(n_steps, n_dims\)"),
    (lambda: Demo([[0.0], [1.0]], [[0.0], [1.0], [2.0]], [0.0, 1.0]), "velocities with shape"),
    (lambda: Demo([[0.0], [1.0]], [[0.0], [1.0]], [0.0, 1.0, 2.0]), "times with shape"),
    (lambda: Demo([[0.0]], [[0.0]], [0.0]), "at least 2 samples"),
    (lambda: Demo([[0.0], [1.0]], [[0.0], [1.0]], [1.0, 0.0]), "increasing"),
    (lambda: Demos.from_positions([np.zeros((5, 2)), np.zeros((5, 3))]), "dimensions"),
    (lambda: Demos.from_positions([np.zeros((5, 2))], target=[0.0]), "target with shape"),
    (lambda: Demos((), [0.0]), "at least one demo"),
    (lambda: load_lasa("Angel"), "did you mean 'Angle'"),
    (lambda: preprocess(load_lasa("Angle"), subsample=0), "subsample as an integer >= 1, got 0"),
    (lambda: preprocess(load_lasa("Angle"), trim_speed=1e9),
     r"trim_speed = 1e\+09: expected at least 2 samples at least this fast, got 0"),
]


@pytest.mark.parametrize("make, match", BAD_DEMOS)
def test_bad_demos_raise_clear_errors(make, match):
    with pytest.raises(InputError, match=match):
        make()


def test_origin_attractor_warns_when_the_data_do_not_end_there():
    from seds_casadi.core.exceptions import DataWarning
    from seds_casadi.data.demos import origin_attractor

    X = np.column_stack([np.linspace(1.0, 3.0, 20), np.ones(20)])
    with pytest.warns(DataWarning, match="no attractor given, so the origin is used"):
        assert origin_attractor(X).tolist() == [0.0, 0.0]
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        origin_attractor(X - X[-1])  # ends at the origin: no warning


def test_rescaled_demos_change_units_and_refuse_bad_factors():
    from seds_casadi.data.synthetic import synthetic_linear

    demos = synthetic_linear(-np.eye(2), [1.0, 2.0], [[3.0, 1.0]], n_steps=20)
    out = demos.rescaled(1e3, 1 / 3600)
    np.testing.assert_allclose(out.demos[0].positions, 1e3 * demos.demos[0].positions)
    np.testing.assert_allclose(out.demos[0].velocities, 3.6e6 * demos.demos[0].velocities)
    np.testing.assert_allclose(out.demos[0].times, demos.demos[0].times / 3600)
    np.testing.assert_allclose(out.target, [1e3, 2e3])
    with pytest.raises(InputError, match="time as a positive factor"):
        demos.rescaled(1.0, 0.0)
