"""TOML problem files: parse, validate against a schema, load the data they name.

The format is documented in docs/problem_format.md.  Every key is checked: an
unknown key is an error naming the file, the section and the closest known key.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._io import read_utf8
from .data import VELOCITY_METHODS
from .exceptions import InputError, ProblemFileError
from .init import INITIAL_GUESSES
from .stability import ENCODING_CHOICES

OBJECTIVE_KINDS = ("em", "likelihood", "mse", "direction")
SOLVERS = ("ipopt", "ipopt-lbfgs", "sqp")
LYAPUNOV_CHOICES = ("identity", "learned")
LYAPUNOV_SOLVES = ("joint", "two-stage")


@dataclass(frozen=True)
class Key:
    """One allowed key: accepted Python types, default, and a check returning an error or None."""

    types: tuple
    default: Any = None
    check: Any = None
    expected: str = ""


def _positive_int(v):
    return None if v >= 1 else "an integer >= 1"


def _nonneg(v):
    return None if math.isfinite(v) and v >= 0 else "a finite number >= 0"


SEED_MAX = 2**32 - 1  # numpy's and scikit-learn's random_state range


def _seed(v):
    return None if 0 <= v <= SEED_MAX else f"an integer in 0..{SEED_MAX} (2**32 - 1)"


def _window(v):
    return None if v >= 3 and v % 2 == 1 else "an odd integer >= 3"


def _k_range(v):
    ok = (len(v) == 2 and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
          and 1 <= v[0] <= v[1])
    return None if ok else "[k_min, k_max] with 1 <= k_min <= k_max"


def _one_of(options):
    def check(v):
        return None if v in options else "one of " + ", ".join(repr(o) for o in options)
    return check


def _lyapunov(v):
    if isinstance(v, str):
        return _one_of(LYAPUNOV_CHOICES)(v)
    ok = v and all(isinstance(row, list) and len(row) == len(v) and _float_list(row) is None
                   for row in v)
    return None if ok else "'identity', 'learned' or a square matrix [[...], ...] of numbers"


def _float_list(v):
    return None if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v) \
        else "a list of numbers"


NUMBER = (int, float)
SCHEMA: dict[str, dict[str, Key]] = {
    "data": {
        "source": Key((str,), None, _one_of(("lasa", "npz", "csv"))),
        "shape": Key((str,)),
        "path": Key((str,)),
        "target": Key((list,), None, _float_list),
        "name": Key((str,)),
        "order": Key((int,), 1, _one_of((1, 2))),
    },
    "data.preprocess": {
        "velocity": Key((str,), None, _one_of(VELOCITY_METHODS)),
        "window": Key((int,), None, _window),
        "order": Key((int,), None, _positive_int),
        "subsample": Key((int,), 1, _positive_int),
        "trim_speed": Key(NUMBER, None, _nonneg),
        "shift_to_target": Key((bool,), False),
        "zero_final_velocity": Key((bool,), False),
    },
    "model": {
        "n_components": Key((int,), None, _positive_int),
        "k_range": Key((list,), None, _k_range),
        "seed": Key((int,), 0, _seed),
        "reg_covar": Key(NUMBER, 1e-6, _nonneg),
        "n_starts": Key((int,), 1, _positive_int),
        "init": Key((str,)),
        "initial_guess": Key((str,), "regression", _one_of(INITIAL_GUESSES)),
    },
    "objective": {
        "kind": Key((str,), "em", _one_of(OBJECTIVE_KINDS)),
        "density_weight": Key(NUMBER, None, _nonneg),
    },
    "constraints": {
        "margin": Key(NUMBER, None, _nonneg),
        "encoding": Key((str,), "auto", _one_of(ENCODING_CHOICES)),
        "lyapunov": Key((str, list), "identity", _lyapunov),
        "lyapunov_solve": Key((str,), "joint", _one_of(LYAPUNOV_SOLVES)),
    },
    "solver": {
        "name": Key((str,), "ipopt", _one_of(SOLVERS)),
        "strict": Key((bool,), False),
        "n_jobs": Key((int,), 1, _positive_int),
    },
    # pass-through option tables: any key, scalar values (checked in _check_passthrough)
    "solver.ipopt": {},
    "solver.sqp": {},
}
PASSTHROUGH = ("solver.ipopt", "solver.sqp")


@dataclass
class ProblemSpec:
    """A validated problem file: one dict per section with defaults filled in."""

    path: Path
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)
    raw_sections: tuple = ()  # the sections the file itself wrote

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.sections[section]

    @property
    def name(self) -> str:
        data = self.sections["data"]
        return data.get("name") or data.get("shape") or Path(data.get("path") or self.path).stem


def _type_name(types: tuple) -> str:
    names = {int: "an integer", float: "a number", str: "a string", bool: "true or false",
             list: "a list", dict: "a table"}
    return " or ".join(dict.fromkeys(names[t] for t in types))


def _flatten(table: dict, prefix: str, out: dict, path: Path) -> None:
    """Split nested TOML tables into 'section.sub' entries known to the schema."""
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict) and (name in SCHEMA or not prefix):
            out.setdefault(name, {})
            _flatten(value, name, out, path)
        elif not prefix:
            raise ProblemFileError(f"{path}: top-level key {key!r} must be a [section]")
        else:
            out[prefix][key] = value


def _suggest(word: str, options) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def parse_problem(path) -> ProblemSpec:
    """Read and validate a TOML problem file.

    Raises
    ------
    ProblemFileError
        Naming file, section, key, what was expected and what was received.
    """
    path = Path(path)
    text = read_utf8(path, "problem file", ProblemFileError)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ProblemFileError(f"{path}: not valid TOML (nested too deeply)") from None
    sections: dict[str, dict] = {}
    _flatten(raw, "", sections, path)
    for name in sections:
        if name not in SCHEMA:
            raise ProblemFileError(
                f"{path}: unknown section [{name}]{_suggest(name, SCHEMA)}; "
                f"expected one of {', '.join('[' + s + ']' for s in SCHEMA)}"
            )
    spec = ProblemSpec(path, raw_sections=tuple(sections))
    for sec_name, keys in SCHEMA.items():
        given = sections.get(sec_name, {})
        values = {}
        if sec_name in PASSTHROUGH:
            spec.sections[sec_name] = _check_passthrough(path, sec_name, given)
            continue
        for key, value in given.items():
            if key not in keys:
                raise ProblemFileError(
                    f"{path}: [{sec_name}] unknown key {key!r}{_suggest(key, keys)}; "
                    f"expected one of {', '.join(keys)}"
                )
            rule = keys[key]
            ok_type = isinstance(value, rule.types) and not (
                isinstance(value, bool) and bool not in rule.types)
            if float in rule.types and isinstance(value, int) and not isinstance(value, bool):
                value, ok_type = float(value), True
            problem = None if ok_type else _type_name(rule.types)
            if problem is None and rule.check is not None:
                problem = rule.check(value)
            if problem is not None:
                raise ProblemFileError(
                    f"{path}: [{sec_name}] {key}: expected {problem}, got {value!r}"
                )
            values[key] = value
        for key, rule in keys.items():
            values.setdefault(key, rule.default)
        spec.sections[sec_name] = values
    _check_consistency(spec)
    return spec


def _check_passthrough(path: Path, section: str, given: dict) -> dict:
    for key, value in given.items():
        if not isinstance(value, (str, int, float, bool)):
            raise ProblemFileError(
                f"{path}: [{section}] {key}: expected a string, number or true/false, got {value!r}"
            )
    return dict(given)


def _check_consistency(spec: ProblemSpec) -> None:
    path, data, model = spec.path, spec["data"], spec["model"]
    if data["source"] is None:
        raise ProblemFileError(f"{path}: [data] source: expected 'lasa', 'npz' or 'csv', got nothing")
    if data["source"] == "lasa" and not data["shape"]:
        raise ProblemFileError(f"{path}: [data] shape: expected a LASA shape name for source 'lasa'")
    if data["source"] in ("npz", "csv") and not data["path"]:
        raise ProblemFileError(
            f"{path}: [data] path: expected a file path for source {data['source']!r}"
        )
    solver = spec["solver"]["name"]
    for section in PASSTHROUGH:
        if spec[section] and not solver.startswith(section.split(".")[1]):
            raise ProblemFileError(
                f"{path}: [{section}] is given but [solver] name is {solver!r}"
            )
    if spec["objective"]["kind"] == "em" and any(
            k in spec.raw_sections for k in ("constraints", "solver", *PASSTHROUGH)):
        raise ProblemFileError(
            f"{path}: [objective] kind 'em' (unconstrained GMR) takes no [constraints] or [solver]"
        )
    weight = spec["objective"]["density_weight"]
    if weight is not None and spec["objective"]["kind"] != "mse":
        raise ProblemFileError(
            f"{path}: [objective] density_weight: expected only with kind = 'mse' (the density "
            f"term of SEDS-MSE), got kind = {spec['objective']['kind']!r}"
        )
    if model["seed"] + model["n_starts"] - 1 > SEED_MAX:
        raise ProblemFileError(
            f"{path}: [model] seed: expected seed + n_starts - 1 <= {SEED_MAX} (start s uses seed + s), "
            f"got seed {model['seed']} with n_starts {model['n_starts']}"
        )
    pre = spec["data.preprocess"]
    if pre["velocity"] == "savgol" and pre["window"] is None:
        raise ProblemFileError(
            f"{path}: [data.preprocess] window: expected an odd integer >= 3 for velocity = 'savgol', "
            "got nothing"
        )
    if pre["velocity"] != "savgol" and (pre["window"] is not None or pre["order"] is not None):
        raise ProblemFileError(
            f"{path}: [data.preprocess] window and order: expected only with velocity = 'savgol', got "
            f"velocity = {pre['velocity']!r}"
        )
    if model["init"] is not None:
        _check_init(spec)
    elif (model["n_components"] is None) == (model["k_range"] is None):
        raise ProblemFileError(
            f"{path}: [model]: expected exactly one of n_components or k_range, got "
            f"{'both' if model['n_components'] is not None else 'neither'}"
        )


def _check_init(spec: ProblemSpec) -> None:
    """``[model] init``: a warm start, for SEDS kinds, at the model's own K."""
    path, model = spec.path, spec["model"]
    if spec["objective"]["kind"] == "em":
        raise ProblemFileError(f"{path}: [model] init: expected a SEDS kind (likelihood, mse, "
                               "direction) to start from a model, got kind 'em'")
    if model["k_range"] is not None or model["n_starts"] != 1:
        raise ProblemFileError(f"{path}: [model] init: K is the initial model's and there is one "
                               "start, so expected no k_range and n_starts = 1, got "
                               f"k_range {model['k_range']} and n_starts {model['n_starts']}")


def load_init_model(spec: ProblemSpec):
    """The ``[model] init`` model (path relative to the problem file), or ``None``.

    Raises
    ------
    ProblemFileError
        The file is not a valid model file, or ``n_components`` is given and is not its K.
    """
    from .model import GMM

    name = spec["model"]["init"]
    if name is None:
        return None
    try:
        model = GMM.load((spec.path.parent / name).resolve())
    except InputError as exc:
        raise ProblemFileError(f"{spec.path}: [model] init: {exc}") from None
    k = spec["model"]["n_components"]
    if k is not None and k != model.n_components:
        raise ProblemFileError(f"{spec.path}: [model] n_components: expected the initial model's "
                               f"K = {model.n_components} (or nothing), got {k}")
    return model


def load_problem_data(spec: ProblemSpec):
    """Load and preprocess the demonstrations a problem file names.

    Returns
    -------
    Demos
    """
    from . import data as data_mod

    d = spec["data"]
    try:
        if d["source"] == "lasa":
            demos = data_mod.load_lasa(d["shape"])
        else:
            file = (spec.path.parent / d["path"]).resolve()
            loader = data_mod.load_npz if d["source"] == "npz" else data_mod.load_csv
            demos = loader(file, target=d["target"])
        if d["target"] is not None and d["source"] == "lasa":
            demos = data_mod.Demos(demos.demos, d["target"], demos.name, dict(demos.meta))
        demos = data_mod.preprocess(demos, **spec["data.preprocess"], motion_order=d["order"])
    except InputError as exc:
        raise ProblemFileError(f"{spec.path}: [data]: {exc}") from None
    m = spec["model"]
    key, k = ("n_components", m["n_components"]) if m["k_range"] is None else ("k_range", m["k_range"][1])
    if k is not None and k > demos.n_samples:
        raise ProblemFileError(f"{spec.path}: [model] {key}: expected K at most the {demos.n_samples} "
                               f"samples of the data, got {k}")
    return demos
