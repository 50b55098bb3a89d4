import textwrap

import pytest

from seds_casadi.core.exceptions import ProblemFileError
from seds_casadi.io.problem_file import load_problem_data, parse_problem

GOOD = """
[data]
source = "lasa"
shape = "Sine"
[data.preprocess]
subsample = 10
trim_speed = 1.0
[model]
n_components = 3
[objective]
kind = "em"
"""


def write(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_good_problem_parses_with_defaults(tmp_path):
    spec = parse_problem(write(tmp_path, GOOD))
    assert spec["model"]["n_components"] == 3
    assert spec["model"]["seed"] == 0
    assert spec["data.preprocess"]["shift_to_target"] is False
    assert spec.name == "Sine"
    demos = load_problem_data(spec)
    assert 690 <= demos.n_samples <= 700


def test_bundled_problem_files_parse():
    from pathlib import Path

    files = sorted(Path(__file__).resolve().parents[2].joinpath("problems").glob("*.toml"))
    assert files
    for path in files:
        parse_problem(path)


BAD = [
    (GOOD.replace("[model]", "[modle]"), r"unknown section \[modle\] \(did you mean 'model'\?\)"),
    (GOOD.replace("n_components", "n_component"), r"\[model\] unknown key 'n_component' "
                                                   r"\(did you mean 'n_components'\?\)"),
    (GOOD.replace("subsample = 10", "subsampel = 10"), r"\[data.preprocess\].*'subsample'"),
    (GOOD.replace("n_components = 3", "n_components = 0"), r"n_components: expected an integer >= 1"),
    (GOOD.replace("n_components = 3", 'n_components = "3"'),
     r"n_components: expected an integer >= 1, got '3'"),
    (GOOD.replace("n_components = 3", "n_components = 3\nk_range = [1, 4]"),
     "one of n_components or k_range, got both"),
    (GOOD.replace("n_components = 3", "k_range = [4, 1]"),
     r"k_range: expected \[k_min, k_max\] with 1 <= k_min <= k_max, got \[4, 1\]"),
    (GOOD.replace('kind = "em"', 'kind = "magic"'), r"\[objective\] kind: expected one of"),
    (GOOD.replace('source = "lasa"', 'source = "hdf5"'), r"\[data\] source"),
    (GOOD.replace('shape = "Sine"', 'shape = "Sin"'),
     r"\[data\]: Expected a LASA shape, got 'Sin' \(did you mean 'Sine'\?\)"),
    (GOOD.replace('shape = "Sine"', 'path = "missing.npz"').replace('"lasa"', '"npz"'),
     "cannot read npz"),
    (GOOD.replace("trim_speed = 1.0", "trim_speed = -1.0"), "trim_speed: expected a finite number >= 0"),
    (GOOD.replace("trim_speed = 1.0", "trim_speed = true"), "trim_speed: expected"),
    ("[data\nsource=1", "not valid TOML"),
    (GOOD + '[constraints]\nlyapunov = "learnt"\n',
     "lyapunov: expected one of 'identity', 'learned', 'auto' or a square matrix of finite numbers, "
     "got 'learnt'"),
    (GOOD + "[constraints]\nlyapunov = [[1.0, 0.0]]\n", "lyapunov: expected .*square matrix"),
    (GOOD + '[constraints]\nlyapunov_solve = "both"\n', "lyapunov_solve: expected one of"),
    ("title = 1\n" + GOOD, "top-level key 'title'"),
    (GOOD.replace('kind = "em"', 'kind = "likelihood"\ndensity_weight = 0.01'),
     r"\[objective\] density_weight: expected only with kind = 'mse'"),
    (GOOD.replace('kind = "em"', 'kind = "mse"\ndensity_weight = -1'),
     r"density_weight: expected a finite number >= 0"),
]


@pytest.mark.parametrize("text, match", BAD)
def test_bad_problem_files(tmp_path, text, match):
    path = write(tmp_path, text)
    with pytest.raises(ProblemFileError, match=match) as info:
        load_problem_data(parse_problem(path))
    assert str(path) in str(info.value)


def test_relative_data_path_resolves_against_the_problem_file(tmp_path):
    import numpy as np

    sub = tmp_path / "sub"
    sub.mkdir()
    t = np.linspace(0, 1, 30)
    np.savez(sub / "demo.npz", pos_0=np.column_stack([1 - t, (1 - t) ** 2]))
    text = GOOD.replace('source = "lasa"\nshape = "Sine"', 'source = "npz"\npath = "demo.npz"')
    text = text.replace("subsample = 10\ntrim_speed = 1.0", "")
    demos = load_problem_data(parse_problem(write(sub, text)))
    assert demos.n_samples == 30


def test_documented_example_parses(tmp_path):
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "problem_format.md").read_text()
    example = re.search(r"```toml\n(.*?)```", doc, re.S).group(1)
    spec = parse_problem(write(tmp_path, example))
    assert spec["objective"]["kind"] == "likelihood" and spec["solver.ipopt"] == {"max_iter": 1000}
    # the commented-out savgol lines are valid too
    spec = parse_problem(write(tmp_path, example.replace("# velocity", "velocity")
                               .replace("# window", "window").replace("# order", "order")))
    assert spec["data.preprocess"]["velocity"] == "savgol" and spec["data.preprocess"]["window"] == 21


def test_savgol_velocity_from_a_problem_file(tmp_path):
    import numpy as np

    from seds_casadi.data.demos import Demos
    from seds_casadi.data.lasa import load_lasa
    from seds_casadi.data.preprocess import preprocess

    text = GOOD.replace("subsample = 10", 'velocity = "savgol"\nwindow = 21\norder = 2\nsubsample = 10')
    demos = load_problem_data(parse_problem(write(tmp_path, text)))
    raw = load_lasa("Sine")
    expected = preprocess(Demos(raw.demos, raw.target, raw.name), velocity="savgol", window=21,
                          order=2, subsample=10, trim_speed=1.0)
    np.testing.assert_array_equal(demos.Xd, expected.Xd)
    assert not np.array_equal(demos.Xd, preprocess(raw, subsample=10, trim_speed=1.0).Xd)


@pytest.mark.parametrize("text, match", [
    ("a" + ".b" * 8 + " = 1\n", r"line 1: expected a key of at most 8 dotted parts"),
    ('"q"."r".s.t.u.v.w.x.y = 1\n', r"line 1: expected a key of at most 8 dotted parts"),
    ("[a.b.c.d.e.f.g.h.i]\n", r"line 1: expected a key of at most 8 dotted parts"),
    ("x = {a.b.c.d.e.f.g.h.i = 1}\n", r"line 1: expected a key of at most 8 dotted parts"),
    ("[s]\n" + "k" * 201 + " = 1\n", r"line 2: expected a key of at most 200 characters, got 201"),
])
def test_keys_are_bounded_before_parsing(tmp_path, text, match):
    from seds_casadi.io.toml_limits import check_key_sizes

    with pytest.raises(ProblemFileError, match=match):
        check_key_sizes(text, "p.toml", ProblemFileError)


def test_ordinary_text_is_not_taken_for_a_deep_key():
    from seds_casadi.io.toml_limits import check_key_sizes

    ok = ('a.b.c.d.e.f.g.h = 1\npath = "../../data/demos.v2.npz"\nmargin = 1.5e-3\n'
          '# see docs/problem_format.md, e.g. [data.preprocess]\nnote = """\n' + "k" * 300 + " = 1\n"
          '"""\n')
    check_key_sizes(ok, "p.toml")
    for path in __import__("pathlib").Path(__file__).resolve().parents[2].glob("problems/**/*.toml"):
        check_key_sizes(path.read_text(), path)
