"""Preprocessing: velocities, subsampling, trimming, shifting, in their fixed order."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.demos import Demo, Demos
from seds_casadi.data.lasa import load_lasa
from seds_casadi.data.preprocess import preprocess
from tests.tolerances import TOL_EXACT


def test_finite_difference_velocities():
    t = np.linspace(0, 1, 101)
    pos = np.column_stack([t**2, np.sin(t)])
    d = Demo.from_positions(pos, t)
    np.testing.assert_allclose(d.velocities[1:-1, 0], 2 * t[1:-1], atol=TOL_EXACT)
    np.testing.assert_allclose(d.velocities[1:-1, 1], np.cos(t[1:-1]), atol=1e-4)
    ds = Demo.from_positions(pos, t, smooth_window=11)
    np.testing.assert_allclose(ds.velocities[:, 1], np.cos(t), atol=1e-4)


def test_preprocess_shift_and_zero_velocity():
    d = Demos.from_positions([np.column_stack([np.linspace(1, 0.1, 20), np.zeros(20)])],
                             target=[0.0, 0.0])
    out = preprocess(d, shift_to_target=True, zero_final_velocity=True)
    np.testing.assert_allclose(out.demos[0].positions[-1], [0.0, 0.0], atol=TOL_EXACT)
    np.testing.assert_array_equal(out.demos[0].velocities[-1], [0.0, 0.0])


def _noisy_line(rate_hz=100.0, seconds=3.0, noise=2e-4, seed=0):
    """A 1 m/s... 0 straight-line reach sampled at ``rate_hz`` with Gaussian position noise (m)."""
    t = np.arange(0.0, seconds, 1.0 / rate_hz)
    s = 1.0 - np.exp(-2.0 * t)  # ends at rest near 1
    clean = np.column_stack([s, 0.5 * s])
    rng = np.random.default_rng(seed)
    return t, clean, clean + noise * rng.standard_normal(clean.shape)


def test_velocity_is_computed_on_full_rate_positions_before_subsampling():
    t, _, noisy = _noisy_line()
    demos = Demos((Demo.from_positions(noisy, t),), noisy[-1])
    fd = preprocess(demos, velocity="finite-difference", subsample=10)
    np.testing.assert_array_equal(fd.demos[0].velocities, np.gradient(noisy, t, axis=0)[::10])
    sg = preprocess(demos, velocity="savgol", window=21, order=3, subsample=10)
    from scipy.signal import savgol_filter

    expected = savgol_filter(noisy, 21, 3, deriv=1, delta=t[1] - t[0], axis=0)[::10]
    np.testing.assert_allclose(sg.demos[0].velocities, expected, rtol=TOL_EXACT, atol=TOL_EXACT)
    np.testing.assert_array_equal(sg.demos[0].positions, noisy[::10])


def test_savgol_keeps_the_slow_end_that_noisy_differences_trim_away():
    # 0.2 mm of noise at 100 Hz: differences give ~0.013 m/s of speed noise (measured), more
    # than trim_speed = 0.01 m/s, so the resting tail is kept as noise.  A 51-sample
    # Savitzky-Golay fit leaves ~5e-4 m/s; the true speed falls by 2e-4 m/s per sample at the
    # threshold, so the trim point moves by at most ~3 sigma / slope = 8 samples.
    t, clean, noisy = _noisy_line()
    true_speed = np.linalg.norm(np.gradient(clean, t, axis=0), axis=1)
    demos = Demos((Demo.from_positions(noisy, t),), clean[-1])
    sg = preprocess(demos, velocity="savgol", window=51, order=3, trim_speed=0.01)
    fd = preprocess(demos, velocity="finite-difference", trim_speed=0.01)
    n_true = int(np.flatnonzero(true_speed >= 0.01)[-1]) + 1
    assert abs(len(sg.demos[0].times) - n_true) <= 8
    assert len(fd.demos[0].times) > n_true + 20
    speed = np.linalg.norm(sg.demos[0].velocities, axis=1)
    exact = np.hypot(1.0, 0.5) * 2.0 * np.exp(-2.0 * sg.demos[0].times)
    assert np.abs(speed - exact)[25:].max() < 6 * 5e-4  # away from the first half window


@pytest.mark.parametrize("kwargs, match", [
    ({"velocity": "spline"}, "velocity as one of 'finite-difference', 'savgol' or None, got 'spline'"),
    ({"trim_speed": "1"}, "trim_speed as a finite number >= 0 or None, got '1'"),
    ({"trim_speed": True}, "trim_speed as a finite number >= 0 or None, got True"),
    ({"velocity": "savgol"}, "window"),
    ({"velocity": "savgol", "window": 4}, "odd window > order = 3, got 4"),
    ({"velocity": "savgol", "window": 5, "order": 5}, "odd window > order = 5"),
    ({"velocity": "finite-difference", "window": 5}, "only with velocity 'savgol'"),
    ({"velocity": "savgol", "window": 2001}, "at most its 1000 samples, got 2001"),
])
def test_bad_velocity_options(kwargs, match):
    with pytest.raises(InputError, match=match):
        preprocess(load_lasa("Angle"), **kwargs)
