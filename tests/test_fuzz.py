"""Hypothesis fuzzing of model files and problem files, output paths, YAML and TOML size and
depth, degenerate demo arrays and the number and name arguments: no input gives a traceback,
a hang or a half-written output.

Exit 1 occurs only for a model file that loads (a valid model the verifier does not
certify); everything else that is not a valid model or problem is exit 3 with one line.
The example counts keep the fast suite fast; the strategies mutate valid files, so most
examples are near misses rather than noise.
"""

import contextlib
import copy
import io
import json
import math
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from seds_casadi.app.cli import main
from seds_casadi.core.exceptions import ProblemFileError
from seds_casadi.io.problem_file import SCHEMA, load_problem_data, parse_problem
from seds_casadi.model.gmm import GMM
from seds_casadi.model.zoo import counterexample

FUZZ = settings(max_examples=25, deadline=None)

SCALARS = (st.none() | st.booleans() | st.integers(-2**70, 2**70)
           | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=6))
JSON = st.recursive(SCALARS, lambda c: st.lists(c, max_size=4)
                    | st.dictionaries(st.text(max_size=6), c, max_size=3), max_leaves=10)
BASE_MODEL = counterexample().to_dict()


@st.composite
def model_documents(draw) -> dict:
    """The counterexample model with 1-3 mutations: a field replaced, dropped or added, or one
    number deep inside an array replaced by any JSON value."""
    doc = copy.deepcopy(BASE_MODEL)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["replace", "drop", "add", "leaf", "number"]))
        if op == "add":
            doc[draw(st.text(max_size=8))] = draw(JSON)
            continue
        if not doc:
            continue
        key = draw(st.sampled_from(sorted(doc)))
        if op == "replace":
            doc[key] = draw(JSON)
        elif op == "drop":
            del doc[key]
        else:
            node = doc
            while isinstance(node, (list, dict)) and node:
                parent, index = node, draw(st.sampled_from(sorted(node) if isinstance(node, dict)
                                                           else range(len(node))))
                node = node[index]
            if isinstance(node, (int, float, str, bool)) and node is not doc:
                # "number" keeps the file JSON-valid and often a valid model (exit 0 or 1)
                parent[index] = draw(st.floats(-10, 10) if op == "number" else JSON)
    return doc


def _run_cli(argv: list) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue()


def _assert_one_error_line(err: str) -> None:
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if not ln.startswith(("[seds-casadi]", "seds-casadi: warning"))]
    assert len(lines) == 1 and lines[0].startswith("seds-casadi: error: "), err


def _verify_file(content: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "model.json", Path(tmp) / "out"
        path.write_bytes(content)
        code, err = _run_cli(["verify", str(path), "--out", str(out)])
        assert code in (0, 1, 3), err
        if code == 3:
            _assert_one_error_line(err)
            assert not out.exists()
        else:  # exit 0 or 1 only for a file that is a valid model
            GMM.load(path)
            assert json.loads((out / "verify.json").read_text())["certified"] is (code == 0)


@FUZZ
@given(doc=model_documents())
def test_fuzzed_model_files_never_crash(doc):
    _verify_file(json.dumps(doc).encode())


@FUZZ
@given(content=st.binary(max_size=200) | st.text(max_size=200).map(str.encode))
def test_arbitrary_bytes_as_a_model_file_are_bad_input(content):
    _verify_file(content)


# ------------------------------------------------------------------ problem files
def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) \
            else repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string, or invalid TOML (also a fine input)
    return str(value)


TOML_SCALARS = (st.booleans() | st.integers(-2**64, 2**64) | st.floats() | st.text(max_size=6))
TOML_VALUES = TOML_SCALARS | st.lists(TOML_SCALARS, max_size=3)
SMALL_INTS = st.integers(-2, 12) | st.sampled_from([2**32 - 1, 2**32, 5000])
NUMBERS = st.floats(-1.0, 1e3) | st.sampled_from([math.inf, 0.0, 1e-3])
PLAUSIBLE = {  # values near the valid ones, per key, so that many examples load
    "source": st.sampled_from(["lasa", "npz", "csv"]), "shape": st.sampled_from(["Sine", "Worm", "Sin"]),
    "path": st.sampled_from(["missing.npz", "d.csv"]), "target": st.lists(NUMBERS, max_size=3),
    "velocity": st.sampled_from(["finite-difference", "savgol", "spline"]),
    "window": SMALL_INTS, "order": SMALL_INTS, "subsample": SMALL_INTS, "trim_speed": NUMBERS,
    "n_components": SMALL_INTS, "k_range": st.lists(SMALL_INTS, max_size=3), "seed": SMALL_INTS,
    "n_starts": SMALL_INTS, "reg_covar": NUMBERS, "margin": NUMBERS,
    "kind": st.sampled_from(["em", "likelihood", "mse", "direction", "magic"]),
    "encoding": st.sampled_from(["minors", "cholesky"]), "name": st.sampled_from(["ipopt", "sqp", "x"]),
}
BASE_PROBLEM = {"data": {"source": "lasa", "shape": "Sine"},
                "data.preprocess": {"subsample": 10, "trim_speed": 1.0},
                "model": {"n_components": 3}, "objective": {"kind": "em"}}


@st.composite
def problem_texts(draw) -> str:
    """A small valid problem with 1-2 keys changed, added or removed (rarely a stray section or
    key), as TOML text."""
    sections = copy.deepcopy(BASE_PROBLEM)
    for _ in range(draw(st.integers(1, 2))):
        section = draw(st.sampled_from([*SCHEMA] * 4 + ["extra"]))
        table = sections.setdefault(section, {})
        key = draw(st.sampled_from([*SCHEMA.get(section, {})] * 4 + ["max_iter", "bogus"]))
        if key in table and draw(st.booleans()):
            del table[key]
        else:
            plausible = PLAUSIBLE.get(key, TOML_VALUES)
            table[key] = draw(st.one_of(plausible, plausible, plausible, TOML_VALUES))
    return "".join(f"[{name}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in table.items())
                   for name, table in sections.items())


@FUZZ
@given(text=problem_texts())
def test_fuzzed_problem_files_load_or_exit_3_with_one_line(text):
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "p.toml", Path(tmp) / "out"
        path.write_text(text)
        try:
            load_problem_data(parse_problem(path))
        except ProblemFileError as exc:
            assert str(path) in str(exc)
            code, err = _run_cli(["solve", str(path), "--out", str(out)])
            assert code == 3
            _assert_one_error_line(err)
            assert sorted(p.name for p in Path(tmp).iterdir()) == ["p.toml"]


@FUZZ
@given(content=st.binary(max_size=200))
def test_arbitrary_bytes_as_a_problem_file_are_bad_input(content):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.toml"
        path.write_bytes(content)
        code, err = _run_cli(["solve", str(path), "--out", str(Path(tmp) / "out")])
        assert code == 3, err
        _assert_one_error_line(err)
        assert sorted(p.name for p in Path(tmp).iterdir()) == ["p.toml"]


# ------------------------------------------------------------------ hostile inputs
SMALL_FUZZ = settings(max_examples=15, deadline=None)
NAME_CHARS = st.sampled_from(list("ab.-_ /") + ["\x00", "\n", "\t", "\x1b", "\u00e9", ".."])
OUT_NAMES = (st.lists(NAME_CHARS, min_size=0, max_size=8).map("".join)
             | st.sampled_from([".", "..", "m.json", "m.yaml", "taken", "mine", "mine/sub", "/proc/x",
                                "/dev/null", "", " "]))


def _check_refusal_or_output(tmp: Path, argv: list, out: Path, before: dict) -> None:
    from tests.app.refusals import style_problems, tree

    code, err = _run_cli(argv)
    assert code in (0, 3), err
    inputs = {k: v for k, v in before.items() if k in ("m.json", "m.yaml", "taken")}
    assert {k: v for k, v in tree(tmp).items() if k in inputs} == inputs  # inputs untouched
    if code == 3:
        _assert_one_error_line(err)
        line = next(ln for ln in err.splitlines() if ln.startswith("seds-casadi: error: "))
        assert style_problems(line) == [], line
        assert tree(tmp) == before
    else:
        assert out.exists()


def _out_folder(tmp: Path) -> dict:
    from tests.app.refusals import tree

    counterexample().save(tmp / "m.json")
    (tmp / "taken").write_text("the user's")
    (tmp / "mine").mkdir()
    (tmp / "mine" / "notes.txt").write_text("keep me")
    return tree(tmp)


@SMALL_FUZZ
@given(name=OUT_NAMES, force=st.booleans())
def test_fuzzed_output_folders_are_written_or_refused_whole(name, force):
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        before = _out_folder(tmp)
        out = tmp / name if not name.startswith("/") else Path(name)
        argv = ["export", str(tmp / "m.json"), "--format", "yaml", "--out", str(out) if name else name]
        _check_refusal_or_output(tmp, argv + (["--force"] if force else []), out, before)


@SMALL_FUZZ
@given(name=OUT_NAMES, force=st.booleans())
def test_fuzzed_output_files_are_written_or_refused_whole(name, force):
    from seds_casadi.io.interchange import write_yaml

    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        write_yaml(counterexample(), tmp / "m.yaml")
        before = _out_folder(tmp)
        out = tmp / name if not name.startswith("/") else Path(name)
        argv = ["import", str(tmp / "m.yaml"), "--out", str(out) if name else name]
        _check_refusal_or_output(tmp, argv + (["--force"] if force else []), out, before)


@st.composite
def yaml_texts(draw) -> str:
    """A valid YAML model with its means replaced by a nest, an alias chain or a long list."""
    from seds_casadi.io.interchange import write_yaml

    with tempfile.TemporaryDirectory() as folder:
        text = write_yaml(counterexample(), Path(folder) / "m.yaml").read_text()
    kind = draw(st.sampled_from(["nest", "aliases", "long", "anchor"]))
    n = draw(st.integers(1, 3000))
    if kind == "nest":
        value = "[" * n + "]" * n
    elif kind == "aliases":
        levels = draw(st.integers(1, 9))
        text = "x0: &x0 [1, 1, 1, 1]\n" + "".join(f"x{i}: &x{i} [*x{i - 1}, *x{i - 1}, *x{i - 1}]\n"
                                                  for i in range(1, levels)) + text
        value = f"*x{levels - 1}"
    elif kind == "long":
        value = "[" + ", ".join(["0.5"] * n) + "]"
    else:
        value = "&a [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]"
    return "\n".join(f"means: {value}" if line.startswith("means:") else line
                     for line in text.splitlines()) + "\n"


@SMALL_FUZZ
@given(text=yaml_texts())
def test_fuzzed_yaml_models_import_or_exit_3_quickly(text):
    import time

    with tempfile.TemporaryDirectory() as folder:
        path, out = Path(folder) / "m.yaml", Path(folder) / "o.json"
        path.write_text(text)
        start = time.perf_counter()
        code, err = _run_cli(["import", str(path), "--out", str(out)])
        assert time.perf_counter() - start < 10.0  # never an expansion to 10^9 values
        assert code in (0, 3), err
        if code == 3:
            _assert_one_error_line(err)
            assert not out.exists()
        assert "*" not in text.split("means:")[1].split("\n")[0] or code == 3  # aliases: refused


@st.composite
def deep_tomls(draw) -> str:
    """The base problem plus one long or deep key, a deep array or a long value."""
    kind = draw(st.sampled_from(["dotted", "long", "array", "inline", "value"]))
    n = draw(st.integers(1, 60_000))
    extra = {"dotted": "[model]\n" + ".".join(["k"] * min(n, 20_000)) + " = 1\n",
             "long": "[model]\n" + "k" * min(n, 5000) + " = 1\n",
             "array": "[model]\nx = " + "[" * min(n, 3000) + "]" * min(n, 3000) + "\n",
             "inline": "[model]\nx = {" + "a." * min(n, 5000) + "b = 1}\n",
             "value": '[model]\nx = "' + "v" * n + '"\n'}[kind]
    base = "".join(f"[{name}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in table.items())
                   for name, table in BASE_PROBLEM.items() if name != "model")
    return base + extra


@SMALL_FUZZ
@given(text=deep_tomls())
def test_fuzzed_deep_and_long_problem_files_are_refused_quickly(text):
    import time

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.toml"
        path.write_text(text)
        start = time.perf_counter()
        try:
            parse_problem(path)
        except ProblemFileError as exc:
            assert str(path) in str(exc) and "\n" not in str(exc)
        else:
            raise AssertionError("an unknown key in [model] must be refused")
        assert time.perf_counter() - start < 5.0


DEMO_SCALES = st.sampled_from([0.0, 1e-300, 1e-12, 1.0, 1e6, 1e150, 1e200, 1e300])


@st.composite
def degenerate_demos(draw):
    """Positions and velocities that are constant, zero, duplicated, huge or tiny, or fine."""
    n = draw(st.integers(2, 40))
    kind = draw(st.sampled_from(["line", "constant", "duplicates", "zero-velocity", "random"]))
    t = np.linspace(0.0, 1.0, n)[:, None]
    X = np.hstack([1.0 - t, (1.0 - t) ** 2])
    Xd = np.gradient(X, t[:, 0], axis=0)
    if kind == "constant":
        X = np.ones_like(X) * draw(st.floats(-5, 5))
        Xd = np.zeros_like(X)
    elif kind == "duplicates":
        X, Xd = np.tile(X[:2], (n, 1)), np.tile(Xd[:2], (n, 1))
    elif kind == "zero-velocity":
        Xd = np.zeros_like(X)
    elif kind == "random":
        X = np.random.default_rng(draw(st.integers(0, 99))).standard_normal(X.shape)
        Xd = -X
    return X * draw(DEMO_SCALES), Xd * draw(DEMO_SCALES), draw(st.integers(1, 6))


@SMALL_FUZZ
@given(data=degenerate_demos())
def test_fuzzed_degenerate_demos_are_refused_before_em_or_fitted(data):
    import warnings as _warnings

    from seds_casadi.core.exceptions import InputError
    from seds_casadi.data.demos import degenerate_problem
    from seds_casadi.fit.initial import fit_em

    X, Xd, k = data
    problem = degenerate_problem(X, Xd, k)
    try:
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore")
            model = fit_em(X, Xd, k)
    except InputError as exc:  # degenerate, or K above the number of samples (checked first)
        assert str(exc) == problem or k > len(X), (str(exc), problem)
        return
    assert problem is None
    assert np.all(np.isfinite(model.means)) and np.all(np.isfinite(model.covariances))


NUMBER_TEXTS = (st.floats(allow_nan=True, allow_infinity=True).map(repr)
                | st.floats(-1e3, 1e3).map(lambda v: f"{v:e}") | st.integers(-10, 10).map(str)
                | st.sampled_from(["-1e1", "-.5E-3", "1e400", "-1e-400", "nan", "-inf", "1,5", "0x10",
                                   "", "-", "--5", "1_000", "١"]))


@SMALL_FUZZ
@given(flag=st.sampled_from(["--margin", "--max-change"]), text=NUMBER_TEXTS)
def test_fuzzed_number_options_parse_as_numbers_or_exit_3(flag, text):
    from seds_casadi.app.cli import build_parser

    argv = ["repair", "m.json", "--out", "o", flag, text]
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:
        assert exc.code == 3
        code, err = _run_cli(argv)
        assert code == 3
        _assert_one_error_line(err)
        return
    value = getattr(args, flag[2:].replace("-", "_"))
    assert value == float(text) and math.isfinite(value) and value >= 0


@settings(max_examples=8, deadline=None)
@given(start=st.lists(NUMBER_TEXTS, min_size=1, max_size=3), name=st.text(max_size=8))
def test_fuzzed_simulate_starts_and_export_names_run_or_exit_3(start, name):
    from tests.app.refusals import style_problems, tree

    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        counterexample().save(tmp / "m.json")
        for argv in (["simulate", str(tmp / "m.json"), "--start", *start, "--time", "1e-2",
                      "--out", str(tmp / "s")],
                     ["export", str(tmp / "m.json"), "--format", "c", "--name", name, "--out",
                      str(tmp / "c")]):
            before = tree(tmp)
            code, err = _run_cli(argv)
            assert code in (0, 3), err
            if code == 3:
                _assert_one_error_line(err)
                line = next(ln for ln in err.splitlines() if ln.startswith("seds-casadi: error: "))
                assert style_problems(line) == [], line
                assert tree(tmp) == before
