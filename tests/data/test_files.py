"""The strict npz and csv demo readers."""

import numpy as np
import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.data.files import load_csv, load_npz
from seds_casadi.data.synthetic import synthetic_linear
from tests.tolerances import TOL_STAT


def test_npz_and_csv_loaders_round_trip(tmp_path):
    demos = synthetic_linear(-np.eye(2), [1.0, 2.0], [[3.0, 0.0], [0.0, 4.0]], n_steps=600)  # ends at target
    arrays = {}
    for i, d in enumerate(demos.demos):
        arrays[f"pos_{i}"], arrays[f"vel_{i}"], arrays[f"t_{i}"] = d.positions, d.velocities, d.times
    np.savez(tmp_path / "d.npz", target=demos.target, **arrays)
    back = load_npz(tmp_path / "d.npz")
    np.testing.assert_array_equal(back.X, demos.X)
    np.testing.assert_array_equal(back.target, demos.target)
    lines = ["demo,t,x1,x2,dx1,dx2"]
    for i, d in enumerate(demos.demos):
        for t, p, vel in zip(d.times, d.positions, d.velocities, strict=True):
            lines.append(",".join(repr(float(v)) for v in [i, t, *p, *vel]))
    (tmp_path / "d.csv").write_text("\n".join(lines) + "\n")
    back = load_csv(tmp_path / "d.csv", target=[1.0, 2.0])
    np.testing.assert_array_equal(back.Xd, demos.Xd)
    # positions only: velocities by finite differences, target = mean of last points
    (tmp_path / "p.csv").write_text("\n".join(
        ",".join(line.split(",")[:4]) for line in lines) + "\n")
    pos_only = load_csv(tmp_path / "p.csv")
    assert np.max(np.abs(pos_only.Xd - demos.Xd)) < TOL_STAT * np.abs(demos.Xd).max()


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="pos_0"):
        np.savez(tmp_path / "e.npz", x=np.zeros(3))
        load_npz(tmp_path / "e.npz")
    (tmp_path / "e.csv").write_text("demo,t,y1\n0,0,1\n")
    with pytest.raises(InputError, match="x1"):
        load_csv(tmp_path / "e.csv")
    (tmp_path / "f.csv").write_text("demo,x1\n0,a\n")
    with pytest.raises(InputError, match=r"line 2, column .x1.: expected a number, got .a."):
        load_csv(tmp_path / "f.csv")


def test_far_apart_end_points_warn_with_the_target_used(tmp_path):
    from seds_casadi.core.exceptions import DataWarning

    t = np.linspace(0.0, 1.0, 30)[:, None]
    np.savez(tmp_path / "d.npz", pos_0=np.hstack([1 - t, 1 - t]), pos_1=np.hstack([2 - t, 1 - t]))
    with pytest.warns(DataWarning, match=r"demo\(s\) 0, 1 end up to 0.22 of the data extent .* target "
                                         r"used is \[0.5 0. \] \(the mean of the demos' end points\); "
                                         r"set it with target = \[...\] in \[data\]"):
        load_npz(tmp_path / "d.npz")
    np.savez(tmp_path / "ok.npz", pos_0=np.hstack([1 - t, 1 - t]), pos_1=np.hstack([2 - 2 * t, 1 - t]))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        assert load_npz(tmp_path / "ok.npz").target.tolist() == [0.0, 0.0]
