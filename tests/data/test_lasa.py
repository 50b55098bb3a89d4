"""The LASA loader and protocol P1."""

import numpy as np

from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.data.preprocess import preprocess


def test_lasa_has_30_shapes_of_7_demos():
    names = lasa_names()
    assert len(names) == 30
    assert sum(n.startswith("Multi_Models_") for n in names) == 4
    demos = load_lasa("Angle")
    assert len(demos.demos) == 7
    assert all(d.positions.shape == (1000, 2) for d in demos.demos)
    np.testing.assert_array_equal(demos.target, [0.0, 0.0])


def test_lasa_import_prints_nothing(capsys):
    load_lasa("Sine")
    assert capsys.readouterr().out == ""


def test_p1_point_counts_on_all_shapes():
    counts = {name: protocol_p1(load_lasa(name)).n_samples for name in lasa_names()}
    values = np.array(list(counts.values()))
    single = np.array([v for k, v in counts.items() if not k.startswith("Multi_Models_")])
    # "About 690-700" (docs/design.md, protocol P1), measured on the bundled data: 7 x 100 is the
    # ceiling; BendedLine keeps 689; Multi_Models_1 and _3 keep 679 and 687 (slow starts).
    assert values.max() <= 700
    assert single.min() >= 689
    assert values.min() >= 679
    assert 690 <= values.mean() <= 700


def test_p1_subsamples_then_trims():
    raw = load_lasa("Angle")
    p1 = protocol_p1(raw)
    d0 = p1.demos[0]
    assert np.linalg.norm(d0.velocities, axis=1)[[0, -1]].min() >= 1.0
    # every kept sample is one of the raw every-10th samples
    sub = raw.demos[0].positions[::10]
    assert any(np.array_equal(d0.positions, sub[i:i + len(d0.positions)])
               for i in range(len(sub) - len(d0.positions) + 1))


def test_protocol_p1_is_unchanged_by_the_velocity_step():
    raw = load_lasa("Angle")
    p1 = protocol_p1(raw)
    same = preprocess(raw, subsample=10, trim_speed=1.0)
    for a, b in zip(p1.demos, same.demos, strict=True):
        np.testing.assert_array_equal(a.velocities, b.velocities)  # LASA's own velocities
        np.testing.assert_array_equal(a.positions, b.positions)
    assert p1.n_samples == 696  # Angle under P1, as in docs/benchmarks.md
