"""Hypothesis fuzzing of model files and problem files: no input gives a traceback.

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
