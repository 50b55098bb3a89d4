"""The model file: ``seds-casadi/model@1`` and ``@2`` JSON (docs/model_format.md).

Reading never executes code and refuses anything that is not JSON numbers where numbers go;
each refusal is one :class:`~seds_casadi.core.exceptions.ModelFileError` naming the file and
the field.  :class:`~seds_casadi.model.gmm.GMM` builds itself from :func:`model_fields`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core.exceptions import InputError, ModelFileError
from ..core.fileio import read_utf8
from .lyapunov import check_metric, is_identity

MODEL_FORMAT = "seds-casadi/model@1"
MODEL_FORMAT_METRIC = "seds-casadi/model@2"
"""@1 plus a top-level ``"lyapunov": {"P": [d][d]}``; models with ``P = I`` are still @1."""
MODEL_FORMATS = (MODEL_FORMAT, MODEL_FORMAT_METRIC)
REQUIRED_FIELDS = ("dim", "attractor", "priors", "means", "covariances")
ARRAY_FIELDS = REQUIRED_FIELDS[1:]


def model_dict(model) -> dict:
    """The model file dictionary of a :class:`~seds_casadi.model.gmm.GMM`."""
    identity = is_identity(model.metric)
    out = {
        "format": MODEL_FORMAT if identity else MODEL_FORMAT_METRIC,
        "dim": model.n_dims,
        **({"order": model.order} if model.order != 1 else {}),
        "attractor": model.attractor.tolist(),
        "priors": model.priors.tolist(),
        "means": model.means.tolist(),
        "covariances": model.covariances.tolist(),
    }
    if not identity:
        out["lyapunov"] = {"P": model.metric.tolist()}
    out["meta"] = model.meta
    return out


def read_json(path) -> object:
    """The parsed JSON of a model file (NaN and inf refused), or :class:`ModelFileError`."""
    path = Path(path)
    text = read_utf8(path, "model file", ModelFileError)
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except RecursionError:
        raise ModelFileError(f"{path}: not valid JSON for a model (nested too deeply)") from None
    except (json.JSONDecodeError, ValueError) as exc:
        raise ModelFileError(f"{path}: not valid JSON ({exc})") from None


def model_fields(data, source: str) -> dict:
    """The :class:`~seds_casadi.model.gmm.GMM` keyword arguments of a model file dictionary.

    Checks the format, the field names, ``dim``, ``meta``, ``order``, ``lyapunov`` and that
    every array field holds JSON numbers; the arrays' shapes and values are checked by the
    GMM itself.
    """
    fmt = _check_fields(data, source)
    dim = data["dim"]
    if isinstance(dim, bool) or not isinstance(dim, int) or dim < 1:
        raise ModelFileError(f"{source}: field 'dim': expected an integer >= 1, got {dim!r}")
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise ModelFileError(f"{source}: field 'meta': expected an object, got {type(meta).__name__}")
    arrays = {name: _number_array(data[name], name, source) for name in ARRAY_FIELDS}
    if isinstance(data.get("lyapunov"), dict) and "P" in data["lyapunov"]:
        _number_array(data["lyapunov"]["P"], "lyapunov.P", source)
    if arrays["attractor"].shape != (dim,):
        raise ModelFileError(f"{source}: field 'attractor': expected shape ({dim},) from 'dim',"
                             f" got {arrays['attractor'].shape}")
    metric = _metric_field(data["lyapunov"], dim, source) if fmt == MODEL_FORMAT_METRIC \
        and "lyapunov" in data else None
    return dict(arrays, meta=meta, metric=metric, order=_order_field(data.get("order", 1), dim, source))


def _check_fields(data, source: str) -> str:
    """The format of ``data``, after checking that its field names are those of the format."""
    if not isinstance(data, dict):
        raise ModelFileError(f"{source}: expected a JSON object, got {type(data).__name__}")
    fmt = data.get("format")
    if fmt not in MODEL_FORMATS:
        raise ModelFileError(f"{source}: field 'format': expected one of "
                             f"{', '.join(map(repr, MODEL_FORMATS))}, got {fmt!r}")
    missing = [k for k in REQUIRED_FIELDS if k not in data]
    if missing:
        raise ModelFileError(f"{source}: missing field(s) {', '.join(map(repr, missing))}")
    optional = {"format", "meta", "order"} | ({"lyapunov"} if fmt == MODEL_FORMAT_METRIC else set())
    unknown = sorted(set(data) - set(REQUIRED_FIELDS) - optional)
    if unknown:
        raise ModelFileError(f"{source}: unknown field(s) {', '.join(map(repr, unknown))}")
    return fmt


def _order_field(value, dim: int, source: str) -> int:
    """The optional ``"order"`` entry (1 or 2; 2 needs an even ``dim``), validated."""
    if isinstance(value, bool) or value not in (1, 2) or not isinstance(value, int):
        raise ModelFileError(f"{source}: field 'order': expected 1 or 2 (the motion order), got "
                             f"{json.dumps(value)[:40]}")
    if value == 2 and dim % 2:
        raise ModelFileError(f"{source}: field 'order': expected an even 'dim' (state [x; v]) for "
                             f"order 2, got dim {dim}")
    return value


def _metric_field(value, dim: int, source: str) -> np.ndarray:
    """The ``"lyapunov": {"P": [d][d]}`` entry of a model file, validated."""
    if not isinstance(value, dict) or set(value) != {"P"}:
        raise ModelFileError(f"{source}: field 'lyapunov': expected an object {{\"P\": [[...]]}}, "
                             f"got {json.dumps(value)[:80]}")
    try:
        return check_metric(np.array(value["P"], dtype=float), dim, "lyapunov.P")
    except (TypeError, ValueError) as exc:
        text = str(exc) if isinstance(exc, InputError) else "expected a (nested) list of numbers"
        raise ModelFileError(f"{source}: field 'lyapunov.P': {text}") from None


def _number_array(value, name: str, source: str) -> np.ndarray:
    """A field that must be a number or nested lists of JSON numbers (never strings or bools)."""
    stack, depth_limit = [(value, 0)], 3  # the deepest field, covariances, is [K][2d][2d]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, list) and depth < depth_limit:
            stack.extend((x, depth + 1) for x in item)
        elif isinstance(item, bool) or not isinstance(item, (int, float)):
            raise ModelFileError(f"{source}: field {name!r}: expected a (nested) list of JSON numbers, "
                                 f"got {json.dumps(item)[:40]}")
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ModelFileError(f"{source}: field {name!r}: expected a (nested) list of numbers of one "
                             "shape (ragged lists)") from None


def _reject_constant(name: str):
    raise ValueError(f"non-finite number {name} is not allowed")
