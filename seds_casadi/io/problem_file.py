"""TOML problem files: parse, validate against a schema, load the data they name.

The format is documented in docs/problem_format.md.  Every key is checked against the schema:
an unknown key is an error naming the file, the section and the closest known key, and a bad
value is one error naming the file, the section, the key, what was expected and what was
received.  The fit's options are checked by the same constraints as
:class:`~seds_casadi.fit.config.FitConfig` (:data:`seds_casadi.fit.config.CONSTRAINTS`), and
:meth:`ProblemSpec.fit_config` turns the file into one.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.exceptions import InputError, ProblemFileError
from ..core.fileio import check_path_text
from ..core.params import (
    Boolean,
    Integer,
    OddInteger,
    Options,
    Real,
    Subset,
    Text,
    Vector,
    accepts,
    expected_text,
)
from ..core.types import PathLike
from ..data.demos import Demos, degenerate_problem
from ..data.files import load_csv, load_npz
from ..data.lasa import load_lasa
from ..data.preprocess import VELOCITY_METHODS, preprocess
from ..data.rosbag import AXES, load_rosbag
from ..fit.config import (
    CONSTRAINTS,
    FIT_OBJECTIVES,
    SEED_MAX,
    FitConfig,
    fill_recommended,
    recommended,
    seeds_in_range,
)
from ..model.gmm import GMM
from .toml_limits import load_toml

OBJECTIVE_KINDS = ("em", *FIT_OBJECTIVES)
DATA_SOURCES = ("lasa", "npz", "csv", "rosbag")
ROSBAG_KEYS = ("topic", "axes", "split_gap")


@dataclass(frozen=True)
class Key:
    """One allowed key: what it accepts (a constraint or a tuple of alternatives) and its default.

    Parameters
    ----------
    rule : Constraint or tuple
        What the value must meet.
    default : object
        The value when the key is not given.
    """

    rule: Any
    default: Any = None


SCHEMA: dict[str, dict[str, Key]] = {
    "data": {
        "source": Key(Options(DATA_SOURCES)),
        "shape": Key(Text()),
        "path": Key(Text()),
        "target": Key(Vector()),
        "name": Key(Text()),
        "order": Key(CONSTRAINTS["order"], 1),
        "topic": Key(Text()),
        "axes": Key(Subset(AXES)),
        "split_gap": Key(Real(0, strict=True)),
    },
    "data.preprocess": {
        "velocity": Key(Options(VELOCITY_METHODS)),
        "window": Key(OddInteger(3)),
        "order": Key(Integer(1)),
        "subsample": Key(Integer(1), 1),
        "trim_speed": Key(Real(0)),
        "shift_to_target": Key(Boolean(), False),
        "zero_final_velocity": Key(Boolean(), False),
    },
    "model": {
        "n_components": Key(CONSTRAINTS["n_components"][0]),
        "k_range": Key(CONSTRAINTS["k_range"][0]),
        "seed": Key(CONSTRAINTS["seed"], 0),
        "reg_covar": Key(CONSTRAINTS["reg_covar"], FitConfig.reg_covar),
        "n_starts": Key(CONSTRAINTS["n_starts"], 1),
        "init": Key(Text()),
        "initial_guess": Key(CONSTRAINTS["initial_guess"], FitConfig.initial_guess),
        "select": Key(CONSTRAINTS["select"]),
        "velocity_scales": Key(CONSTRAINTS["velocity_scales"], list(FitConfig.velocity_scales)),
    },
    "objective": {
        "kind": Key(Options(OBJECTIVE_KINDS)),
        "density_weight": Key(CONSTRAINTS["density_weight"][0]),
    },
    "constraints": {
        "margin": Key(CONSTRAINTS["margin"][0]),
        "control_period": Key(CONSTRAINTS["control_period"][0]),
        "rate_bound": Key(CONSTRAINTS["rate_bound"], FitConfig.rate_bound),
        "encoding": Key(CONSTRAINTS["encoding"], FitConfig.encoding),
        "lyapunov": Key(CONSTRAINTS["lyapunov"]),
        "lyapunov_solve": Key(CONSTRAINTS["lyapunov_solve"], FitConfig.lyapunov_solve),
    },
    "solver": {
        "name": Key(CONSTRAINTS["solver"], FitConfig.solver),
        "strict": Key(Boolean(), False),
        "n_jobs": Key(CONSTRAINTS["n_jobs"], 1),
    },
    # pass-through option tables: any key, scalar values (checked in _check_passthrough)
    "solver.ipopt": {},
    "solver.sqp": {},
}
PASSTHROUGH = ("solver.ipopt", "solver.sqp")


@dataclass
class ProblemSpec:
    """A validated problem file: one dict per section with defaults filled in.

    Parameters
    ----------
    path : Path
        The file.
    sections : dict
        Section -> key -> value, the defaults filled in.
    raw_sections : tuple of str
        The sections the file itself wrote.
    """

    path: Path
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)
    raw_sections: tuple = ()  # the sections the file itself wrote

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.sections[section]

    @property
    def name(self) -> str:
        data = self.sections["data"]
        return data.get("name") or data.get("shape") or Path(data.get("path") or self.path).stem

    def fit_config(self, n_demos: int | None = None) -> FitConfig:
        """The :class:`~seds_casadi.fit.config.FitConfig` of a SEDS kind (not ``"em"``), what
        the file leaves out filled for the data (:func:`~seds_casadi.fit.config.fill_recommended`).

        Parameters
        ----------
        n_demos : int, optional
            The demos the data hold; None: two or more.
        """
        m, c, sv = self["model"], self["constraints"], self["solver"]
        options = self["solver.sqp"] if sv["name"] == "sqp" else self["solver.ipopt"]
        # a warm start has its K and leaves no demo out: the recommendation without validation
        filled = fill_recommended(self["data"]["order"], 1 if m["init"] else n_demos,
                                  n_components=m["n_components"], k_range=m["k_range"],
                                  select=m["select"], objective=self["objective"]["kind"],
                                  lyapunov=c["lyapunov"])
        if m["init"]:
            filled.update(n_components=None, k_range=None)
        try:
            return FitConfig(
                **filled, n_starts=m["n_starts"], seed=m["seed"], margin=c["margin"],
                encoding=c["encoding"], lyapunov_solve=c["lyapunov_solve"],
                solver=sv["name"], solver_options=dict(options) or None, reg_covar=m["reg_covar"],
                initial_guess=m["initial_guess"], density_weight=self["objective"]["density_weight"],
                n_jobs=sv["n_jobs"], order=self["data"]["order"],
                control_period=c["control_period"], rate_bound=c["rate_bound"],
                velocity_scales=m["velocity_scales"])
        except InputError as exc:
            raise ProblemFileError(f"{self.path}: {exc}") from None


def parse_problem(path: PathLike) -> ProblemSpec:
    """Read and validate a TOML problem file.

    Raises
    ------
    ProblemFileError
        Naming file, section, key, what was expected and what was received.
    """
    path = Path(path)
    sections = _read_sections(path)
    spec = ProblemSpec(path, raw_sections=tuple(sections))
    for name, keys in SCHEMA.items():
        given = sections.get(name, {})
        if name in PASSTHROUGH:
            spec.sections[name] = _check_passthrough(path, name, given)
        else:
            spec.sections[name] = _section_values(path, name, keys, given)
    for check in CONSISTENCY_CHECKS:
        check(spec)
    return spec


def _read_sections(path: Path) -> dict[str, dict]:
    """The file's tables as ``{"section" or "section.sub": {key: value}}``, every name known."""
    raw = load_toml(path, "problem file", ProblemFileError)
    sections: dict[str, dict] = {}
    _flatten(raw, "", sections, path)
    for name in sections:
        if name not in SCHEMA:
            raise ProblemFileError(
                f"{path}: unknown section [{name}]{_suggest(name, SCHEMA)}; "
                f"expected one of {', '.join('[' + s + ']' for s in SCHEMA)}"
            )
    return sections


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


def _section_values(path: Path, section: str, keys: dict, given: dict) -> dict:
    """The section's values, each checked by its key's rule, the defaults filled in."""
    values = {}
    for key, value in given.items():
        if key not in keys:
            raise ProblemFileError(f"{path}: [{section}] unknown key {key!r}{_suggest(key, keys)}; "
                                   f"expected one of {', '.join(keys)}")
        rule = keys[key].rule
        if not accepts(rule, value):
            raise ProblemFileError(f"{path}: [{section}] {key}: expected {expected_text(rule)}, "
                                   f"got {value!r}")
        values[key] = _as_number(value, rule)
    for key, spec in keys.items():
        values.setdefault(key, spec.default)
    return values


def _as_number(value, rule):
    """An integer given where a real number is due becomes a float (``margin = 1``)."""
    rules = rule if isinstance(rule, tuple) else (rule,)
    if isinstance(value, int) and not isinstance(value, bool) and \
            any(isinstance(r, Real) for r in rules) and not any(isinstance(r, Integer) for r in rules):
        return float(value)
    return value


def _check_passthrough(path: Path, section: str, given: dict) -> dict:
    for key, value in given.items():
        if not isinstance(value, (str, int, float, bool)):
            raise ProblemFileError(
                f"{path}: [{section}] {key}: expected a string, number or true/false, got {value!r}"
            )
    return dict(given)


# --------------------------------------------------------------- consistency of the keys
def _check_data_source(spec: ProblemSpec) -> None:
    path, data = spec.path, spec["data"]
    if data["source"] is None:
        raise ProblemFileError(f"{path}: [data] source: expected one of "
                               f"{', '.join(map(repr, DATA_SOURCES))}, got nothing")
    if data["source"] == "lasa" and not data["shape"]:
        raise ProblemFileError(f"{path}: [data] shape: expected a LASA shape name for source 'lasa'")
    for section, key in (("data", "path"), ("model", "init")):
        if spec[section][key]:
            check_path_text(spec[section][key], f"{path}: [{section}] {key}", ProblemFileError)
    if data["source"] != "lasa" and not data["path"]:
        raise ProblemFileError(
            f"{path}: [data] path: expected a file path for source {data['source']!r}"
        )
    if data["source"] == "rosbag" and not data["topic"]:
        raise ProblemFileError(f"{path}: [data] topic: expected the topic of the positions for "
                               "source 'rosbag', got nothing")
    given = [k for k in ROSBAG_KEYS if data[k] is not None]
    if data["source"] != "rosbag" and given:
        raise ProblemFileError(f"{path}: [data] {given[0]}: expected only with source = 'rosbag', "
                               f"got source = {data['source']!r}")


def _check_solver_sections(spec: ProblemSpec) -> None:
    solver = spec["solver"]["name"]
    for section in PASSTHROUGH:
        if spec[section] and not solver.startswith(section.split(".")[1]):
            raise ProblemFileError(f"{spec.path}: [{section}] is given but [solver] name is {solver!r}")
        if spec[section]:  # the solver's own option list, before any data or build
            from ..nlp.solver_options import solver_option_problems

            found = solver_option_problems(solver, spec[section])
            if found is not None:
                raise ProblemFileError(f"{spec.path}: [{section}] {found[0]}: {found[1]}")
    if spec["objective"]["kind"] == "em" and any(
            k in spec.raw_sections for k in ("constraints", "solver", *PASSTHROUGH)):
        raise ProblemFileError(
            f"{spec.path}: [objective] kind 'em' (unconstrained GMR) takes no [constraints] or [solver]"
        )


def _check_objective(spec: ProblemSpec) -> None:
    weight, kind = spec["objective"]["density_weight"], spec["objective"]["kind"]
    if weight is not None and kind != "mse":
        raise ProblemFileError(
            f"{spec.path}: [objective] density_weight: expected only with kind = 'mse' (the density "
            f"term of SEDS-MSE), got kind = {kind!r}"
        )


def _check_seed(spec: ProblemSpec) -> None:
    model = spec["model"]
    if not seeds_in_range(model["seed"], model["n_starts"]):
        raise ProblemFileError(
            f"{spec.path}: [model] seed: expected seed + n_starts - 1 <= {SEED_MAX} (start s uses "
            f"seed + s), got seed {model['seed']} with n_starts {model['n_starts']}"
        )


def _check_savgol(spec: ProblemSpec) -> None:
    pre = spec["data.preprocess"]
    if pre["velocity"] == "savgol" and pre["window"] is None:
        raise ProblemFileError(
            f"{spec.path}: [data.preprocess] window: expected an odd integer >= 3 for velocity = "
            "'savgol', got nothing"
        )
    if pre["velocity"] != "savgol" and (pre["window"] is not None or pre["order"] is not None):
        raise ProblemFileError(
            f"{spec.path}: [data.preprocess] window and order: expected only with velocity = "
            f"'savgol', got velocity = {pre['velocity']!r}"
        )


def _check_components(spec: ProblemSpec) -> None:
    """``[model] init`` (a warm start at the model's own K), or exactly one of n_components and
    k_range."""
    path, model = spec.path, spec["model"]
    if model["init"] is None:
        if model["n_components"] is not None and model["k_range"] is not None:
            raise ProblemFileError(f"{path}: [model]: expected one of n_components or k_range, got both")
        if model["n_components"] is None and model["k_range"] is None and \
                spec["objective"]["kind"] == "em":  # SEDS kinds: fit_config fills K with the data
            model["n_components"] = recommended(spec["data"]["order"], n_demos=0)["n_components"]
        return
    if spec["objective"]["kind"] == "em":
        raise ProblemFileError(f"{path}: [model] init: expected a SEDS kind (likelihood, mse, "
                               "direction) to start from a model, got kind 'em'")
    if model["k_range"] is not None or model["n_starts"] != 1:
        raise ProblemFileError(f"{path}: [model] init: K is the initial model's and there is one "
                               "start, so expected no k_range and n_starts = 1, got "
                               f"k_range {model['k_range']} and n_starts {model['n_starts']}")


def _fill_recommended(spec: ProblemSpec) -> None:
    """``[objective] kind`` the file leaves out: the recommended for its motion order
    (:func:`~seds_casadi.fit.config.recommended`; the same for any number of demos).  ``K``,
    ``select`` and ``lyapunov`` are filled when the data are known (:meth:`ProblemSpec.fit_config`)."""
    spec["objective"]["kind"] = spec["objective"]["kind"] or recommended(spec["data"]["order"])["objective"]


CONSISTENCY_CHECKS = (_fill_recommended, _check_data_source, _check_solver_sections,
                      _check_objective, _check_seed, _check_savgol, _check_components)
"""The checks across keys, in the order they run after every key was checked alone."""


# ----------------------------------------------------------------------- loading
def load_init_model(spec: ProblemSpec) -> GMM | None:
    """The ``[model] init`` model (path relative to the problem file), or ``None``.

    Raises
    ------
    ProblemFileError
        The file is not a valid model file, or ``n_components`` is given and is not its K.
    """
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


def load_problem_data(spec: ProblemSpec) -> Demos:
    """Load and preprocess the demonstrations a problem file names.

    Returns
    -------
    Demos
    """
    d = spec["data"]
    try:
        if d["source"] == "lasa":
            demos = load_lasa(d["shape"])
        elif d["source"] == "rosbag":
            demos = load_rosbag((spec.path.parent / d["path"]).resolve(), d["topic"], d["axes"] or AXES,
                                d["split_gap"], target=d["target"])
        else:
            file = (spec.path.parent / d["path"]).resolve()
            loader = load_npz if d["source"] == "npz" else load_csv
            demos = loader(file, target=d["target"])
        if d["target"] is not None and d["source"] == "lasa":
            demos = Demos(demos.demos, d["target"], demos.name, dict(demos.meta))
        demos = preprocess(demos, **spec["data.preprocess"], motion_order=d["order"])
    except InputError as exc:
        raise ProblemFileError(f"{spec.path}: [data]: {exc}") from None
    m = spec["model"]
    key, k = ("n_components", m["n_components"]) if m["k_range"] is None else ("k_range", m["k_range"][1])
    if k is not None and k > demos.n_samples:
        raise ProblemFileError(f"{spec.path}: [model] {key}: expected K at most the {demos.n_samples} "
                               f"samples of the data, got {k}")
    problem = degenerate_problem(demos.X, demos.Xd, k)
    if problem is not None:
        raise ProblemFileError(f"{spec.path}: [data] {_data_name(spec)}: {problem}")
    _check_metric_shape(spec, demos.n_dims)
    return demos


def _check_metric_shape(spec: ProblemSpec, d: int) -> None:
    """A given ``[constraints] lyapunov`` matrix must be ``d x d`` like the data (states at order 2)."""
    given = spec["constraints"]["lyapunov"]
    if isinstance(given, str) or given is None:
        return
    shape = np.shape(given) if _is_rectangular(given) else "ragged rows"
    if shape != (d, d):
        raise ProblemFileError(f"{spec.path}: [constraints] lyapunov: expected a {d} x {d} matrix "
                               f"like the data's {d} dimensions, got {shape}")


def _is_rectangular(rows) -> bool:
    return all(isinstance(r, list) for r in rows) and len({len(r) for r in rows}) <= 1


def _data_name(spec: ProblemSpec) -> str:
    d = spec["data"]
    return f"shape {d['shape']!r}" if d["source"] == "lasa" else f"path {d['path']!r}"
