"""The original SEDS library's model layout (.mat and plain text) and a documented YAML layout.

The library stores a model as ``Priors`` (1 x K), ``Mu`` (2d x K) and ``Sigma``
(2d x 2d x K), each column / page one component ``[xi; xidot]``, in a frame whose origin is
the target.  Importing places that origin at a target of the user's choice (default: the
origin); exporting shifts the model so its attractor is the origin.  docs/deploy.md has
the layouts, the YAML one included.

Models trained by the library with the MSE objective may have a joint covariance that is
not positive definite: MSE never constrains the velocity block.  Such a block is replaced
on import by ``A_k Sigma_x A_k^T + eps I`` (:mod:`seds_casadi.model.joint`), which leaves the
velocity field unchanged; the model's ``meta["import"]`` says which components were changed.
A component whose ``Sigma_x`` is not positive definite has no velocity field and is refused.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..core.exceptions import InputError
from ..core.fileio import check_input_file, jsonable, read_utf8, write_text_atomic
from ..core.types import ArrayLike, PathLike
from ..model.gmm import GMM, SYMMETRY_TOL
from ..model.joint import is_positive_definite, joint_covariance, velocity_epsilon

LIBRARY_VARIABLES = ("Priors", "Mu", "Sigma")
MAT_ATTRACTOR = "seds_casadi_attractor"  # extras this package writes; the library ignores them
MAT_METRIC = "seds_casadi_P"
REPLACED_NOTE = ("velocity block Sigma_xd of the listed components (0-based) was not positive "
                 "definite and was replaced by A_k Sigma_x A_k^T + eps I; f is unchanged (h_k "
                 "depends on Sigma_x only and A_k = Sigma_xd,x Sigma_x^-1)")
IMPORT_SUFFIXES = {".mat": "matlab", ".txt": "text", ".yaml": "yaml", ".yml": "yaml"}


def _real_array(source: str, name: str, value) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind not in "fiu":
        raise InputError(f"{source}: variable {name!r}: expected real numbers, got {arr.dtype} data")
    arr = arr.astype(float)
    if not np.all(np.isfinite(arr)):
        bad = int(arr.size - np.count_nonzero(np.isfinite(arr)))
        raise InputError(f"{source}: variable {name!r}: expected finite numbers, got {bad} NaN or inf")
    return arr


def _target(target, d: int, source: str) -> np.ndarray:
    if target is None:
        return np.zeros(d)
    t = np.asarray(target, dtype=float).ravel()
    if t.shape != (d,) or not np.all(np.isfinite(t)):
        raise InputError(f"{source}: --target: expected {d} finite numbers for a model with "
                         f"d = {d}, got {np.asarray(target).ravel().tolist()}")
    return t


def from_library_arrays(Priors, Mu, Sigma, source: str, target=None, metric=None,
                        extra_meta: dict | None = None) -> GMM:
    """A model from the library's ``Priors (1, K)``, ``Mu (2d, K)``, ``Sigma (2d, 2d, K)``.

    Parameters
    ----------
    Priors, Mu, Sigma : array_like
        The library's arrays, each component a column (``Priors``, ``Mu``) or a page (``Sigma``).
    source : str
        File name for messages and ``meta``.
    target : array_like, shape (d,), optional
        Where the library frame's origin (its target) goes; default the origin.
    metric : array_like, shape (d, d), optional
        Lyapunov metric ``P`` to attach.
    extra_meta : dict, optional
        Added to the model's ``meta["import"]``.
    """
    priors, mu, cov = _library_shapes(Priors, Mu, Sigma, source)
    K, d = priors.shape[0], mu.shape[0] // 2
    origin = _target(target, d, source)
    for k in range(K):
        _check_library_page(cov[k], k, d, source)
    sx = cov[:, :d, :d]
    A = np.transpose(np.linalg.solve(sx, np.transpose(cov[:, d:, :d], (0, 2, 1))), (0, 2, 1))
    replaced = [k for k in range(K) if not is_positive_definite(cov[k])]
    meta = {"source": str(source), "frame_origin": origin.tolist(), **(extra_meta or {})}
    if replaced:
        eps = velocity_epsilon(A, sx, mu[d:].T)
        for k in replaced:
            cov[k] = joint_covariance(sx[k], A[k], eps * np.eye(d))
        meta.update(velocity_block_replaced=replaced, velocity_block_epsilon=eps, note=REPLACED_NOTE)
    means = mu.T.copy()
    means[:, :d] += origin
    try:
        return GMM(priors, means, cov, origin, meta={"import": meta}, metric=metric)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None


def _library_shapes(Priors, Mu, Sigma, source: str) -> tuple:
    """``priors (K,)``, ``mu (2d, K)`` and ``cov (K, 2d, 2d)``, each shape checked against the others."""
    priors = _real_array(source, "Priors", Priors)
    if priors.ndim > 2 or (priors.ndim == 2 and 1 not in priors.shape):
        raise InputError(f"{source}: variable 'Priors': expected shape (1, K), got {priors.shape}")
    priors = priors.ravel()
    K = priors.shape[0]
    mu = _real_array(source, "Mu", Mu)
    if mu.ndim == 1 and K == 1:
        mu = mu[:, None]
    if mu.ndim != 2 or mu.shape[1] != K or mu.shape[0] < 2 or mu.shape[0] % 2:
        raise InputError(f"{source}: variable 'Mu': expected shape (2d, K) with K = {K} from "
                         f"'Priors' and 2d even, got {mu.shape}")
    D = mu.shape[0]
    sigma = _real_array(source, "Sigma", Sigma)
    if sigma.ndim == 2 and K == 1:  # MATLAB drops a trailing singleton dimension
        sigma = sigma[:, :, None]
    if sigma.shape != (D, D, K):
        raise InputError(f"{source}: variable 'Sigma': expected shape ({D}, {D}, {K}) from 'Mu' "
                         f"and 'Priors', got {sigma.shape}")
    return priors, mu, np.transpose(sigma, (2, 0, 1)).copy()


def _check_library_page(cov: np.ndarray, k: int, d: int, source: str) -> None:
    """Page ``k`` symmetric, with a positive definite position block (its velocity block may
    not be: MSE never constrains it)."""
    scale = max(np.abs(cov).max(), np.finfo(float).tiny)
    if np.abs(cov - cov.T).max() > SYMMETRY_TOL * scale:
        raise InputError(f"{source}: variable 'Sigma': expected symmetric pages, Sigma(:,:,{k + 1}) "
                         f"is not (max |S - S^T| = {np.abs(cov - cov.T).max():.3g})")
    if not is_positive_definite(cov[:d, :d]):
        eig = np.linalg.eigvalsh(cov[:d, :d])[0]
        raise InputError(f"{source}: variable 'Sigma': expected a positive definite position "
                         f"block Sigma(1:{d},1:{d},{k + 1}), got smallest eigenvalue {eig:.3g}")


def to_library_arrays(model: GMM) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``Priors (1, K)``, ``Mu (2d, K)`` and ``Sigma (2d, 2d, K)`` in the attractor's frame."""
    d = model.n_dims
    means = model.means.copy()
    means[:, :d] -= model.attractor
    return model.priors[None].copy(), means.T.copy(), np.transpose(model.covariances, (1, 2, 0)).copy()


# ------------------------------------------------------------------------------ .mat
def read_mat(path: PathLike, target: ArrayLike | None = None) -> GMM:
    """Import a .mat file holding ``Priors``, ``Mu`` and ``Sigma`` (other variables ignored).

    Parameters
    ----------
    path : path
    target : array_like, shape (d,), optional
        Where the library frame's origin goes (default: the file's attractor, else the
        origin).
    """
    import scipy.io
    from scipy.io.matlab import MatReadError

    path = Path(path)
    check_input_file(path, ".mat model")
    try:
        data = scipy.io.loadmat(str(path), squeeze_me=False)
    except NotImplementedError:  # how scipy refuses a v7.3 (HDF5) file: the user's to convert
        raise InputError(f"{path}: a MATLAB v7.3 (HDF5) file; save it with save(..., '-v7')") from None
    except (OSError, ValueError, TypeError, MatReadError) as exc:
        raise InputError(f"{path}: expected a MATLAB .mat file, got unreadable content ({exc})") from None
    names = sorted(k for k in data if not k.startswith("__"))
    missing = [v for v in LIBRARY_VARIABLES if v not in data]
    if missing:
        raise InputError(f"{path}: expected variables 'Priors', 'Mu', 'Sigma' (a SEDS model), "
                         f"missing {', '.join(map(repr, missing))}; the file holds "
                         f"{', '.join(map(repr, names)) or 'no variables'}")
    if target is None and MAT_ATTRACTOR in data:
        target = _real_array(str(path), MAT_ATTRACTOR, data[MAT_ATTRACTOR]).ravel()
    metric = _real_array(str(path), MAT_METRIC, data[MAT_METRIC]) if MAT_METRIC in data else None
    ignored = [n for n in names if n not in (*LIBRARY_VARIABLES, MAT_ATTRACTOR, MAT_METRIC)]
    return from_library_arrays(data["Priors"], data["Mu"], data["Sigma"], str(path), target, metric,
                               {"ignored_variables": ignored} if ignored else None)


def write_mat(model: GMM, path: PathLike) -> Path:
    """Write ``Priors``, ``Mu``, ``Sigma`` (attractor frame) plus the attractor and ``P``."""
    import scipy.io

    priors, mu, sigma = to_library_arrays(model)
    data = {"Priors": priors, "Mu": mu, "Sigma": sigma, MAT_ATTRACTOR: model.attractor[:, None]}
    if not model.metric_is_identity:
        data[MAT_METRIC] = model.metric
    buf = io.BytesIO()
    scipy.io.savemat(buf, data, oned_as="column")
    return write_text_atomic(path, buf.getvalue())


# ----------------------------------------------------------------------- plain text
def read_text(path: PathLike, target: ArrayLike | None = None) -> GMM:
    """Import the library's plain-text export: ``2d``, ``K``, then Priors, Mu, Sigma.

    Parameters
    ----------
    path : path
    target : array_like, shape (d,), optional
        Where the library frame's origin goes (default: the origin).
    """
    path = Path(path)
    tokens = read_utf8(path, "text model").split()
    try:
        D, K = int(tokens[0]), int(tokens[1])
    except (IndexError, ValueError):
        raise InputError(f"{path}: expected two integers (2d, K) first, got "
                         f"{' '.join(tokens[:2])!r}") from None
    if D < 2 or D % 2 or K < 1:
        raise InputError(f"{path}: expected 2d even >= 2 and K >= 1 first, got {D} and {K}")
    expected = 2 + K + D * K + D * D * K
    if len(tokens) != expected:
        raise InputError(f"{path}: expected {expected} numbers for 2d = {D}, K = {K} "
                         f"(2 + K + 2d K + (2d)^2 K), got {len(tokens)}")
    try:
        values = np.array([float(t) for t in tokens[2:]])
    except ValueError as exc:
        raise InputError(f"{path}: expected numbers after the header, got {exc}") from None
    priors, rest = values[:K], values[K:]
    mu = rest[:D * K].reshape(D, K)
    sigma = np.transpose(rest[D * K:].reshape(K, D, D), (1, 2, 0))
    return from_library_arrays(priors, mu, sigma, str(path), target)


def write_text(model: GMM, path: PathLike) -> Path:
    """Write the plain-text layout of :func:`read_text` (17 significant digits)."""
    priors, mu, sigma = to_library_arrays(model)

    def row(values):
        return " ".join(format(float(v), ".17g") for v in values)

    lines = [str(mu.shape[0]), str(priors.shape[1]), "", row(priors[0]), ""]
    lines += [row(r) for r in mu]
    for k in range(sigma.shape[2]):
        lines += [""] + [row(r) for r in sigma[:, :, k]]
    return write_text_atomic(path, "\n".join(lines) + "\n")


# ---------------------------------------------------------------------------- YAML
YAML_FORMAT = "seds-casadi/ds-yaml@1"
YAML_REQUIRED = ("K", "d", "attractor", "priors", "means", "covariances")
YAML_OPTIONAL = ("format", "lyapunov", "meta")


def _yaml_numbers(source: str, name: str, value, shape: tuple) -> np.ndarray:
    def check(v, where):
        if isinstance(v, list):
            for i, item in enumerate(v):
                check(item, f"{where}[{i}]")
        elif isinstance(v, bool) or not isinstance(v, (int, float)):
            hint = " (YAML reads 1e-3 as text: write 1.0e-3)" if isinstance(v, str) else ""
            raise InputError(f"{source}: field {where}: expected a number, got {v!r}{hint}")

    check(value, name)
    arr = np.array(value, dtype=float) if isinstance(value, list) else None
    if arr is None or arr.shape != shape:
        got = arr.shape if arr is not None else type(value).__name__
        raise InputError(f"{source}: field {name!r}: expected shape {shape} from K and d, got {got}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{source}: field {name!r}: expected finite numbers, got NaN or inf")
    return arr


def read_yaml(path: PathLike) -> GMM:
    """Import the YAML layout of docs/deploy.md (``yaml.safe_load`` only)."""
    path = Path(path)
    data = _yaml_mapping(path)
    K, d = data["K"], data["d"]
    for name, value in (("K", K), ("d", d)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InputError(f"{path}: field {name!r}: expected an integer >= 1, got {value!r}")
    src = str(path)
    arrays = {"attractor": _yaml_numbers(src, "attractor", data["attractor"], (d,)),
              "priors": _yaml_numbers(src, "priors", data["priors"], (K,)),
              "means": _yaml_numbers(src, "means", data["means"], (K, 2 * d)),
              "covariances": _yaml_numbers(src, "covariances", data["covariances"], (K, 2 * d, 2 * d))}
    metric = None
    if "lyapunov" in data:
        lyap = data["lyapunov"]
        if not isinstance(lyap, dict) or set(lyap) != {"P"}:
            raise InputError(f"{path}: field 'lyapunov': expected a mapping with only 'P', got {lyap!r:.80}")
        metric = _yaml_numbers(src, "lyapunov.P", lyap["P"], (d, d))
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise InputError(f"{path}: field 'meta': expected a mapping, got {type(meta).__name__}")
    try:
        return GMM(meta=meta, metric=metric, **arrays)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


YAML_MAX_NODES = 500_000
"""The most YAML nodes (scalars, lists, mappings) a model file may hold: a K = 50, d = 30 model
has about 200,000 numbers."""


def load_yaml_strict(text: str, path) -> object:
    """``yaml.safe_load`` without aliases (``*name``) and with at most :data:`YAML_MAX_NODES`
    nodes: a model file needs neither, and aliases of aliases expand a 1 KB file to 10^9 numbers."""
    import yaml

    class Loader(yaml.SafeLoader):
        nodes = 0

        def compose_node(self, parent, index):
            event = self.peek_event()
            if isinstance(event, yaml.AliasEvent):
                raise InputError(f"{path}: line {event.start_mark.line + 1}: expected plain YAML "
                                 f"values, got the alias *{event.anchor} (aliases are not "
                                 "accepted in a model file)")
            Loader.nodes += 1
            if Loader.nodes > YAML_MAX_NODES:
                raise InputError(f"{path}: line {event.start_mark.line + 1}: expected at most "
                                 f"{YAML_MAX_NODES} YAML values in a model file, got more")
            return super().compose_node(parent, index)

    loader = Loader(text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def _yaml_mapping(path: Path) -> dict:
    """The parsed YAML model, its field names and format checked."""
    import yaml

    text = read_utf8(path, "YAML model")
    try:
        data = load_yaml_strict(text, path)
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: expected YAML, got a syntax error ({' '.join(str(exc).split())})") \
            from None
    except RecursionError:
        raise InputError(f"{path}: expected a YAML model, got values nested too deeply") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a YAML mapping, got {type(data).__name__}")
    missing = [k for k in YAML_REQUIRED if k not in data]
    if missing:
        raise InputError(f"{path}: missing field(s) {', '.join(map(repr, missing))}")
    unknown = sorted(map(str, set(data) - set(YAML_REQUIRED) - set(YAML_OPTIONAL)))
    if unknown:
        raise InputError(f"{path}: unknown field(s) {', '.join(map(repr, unknown))}")
    if data.get("format", YAML_FORMAT) != YAML_FORMAT:
        raise InputError(f"{path}: field 'format': expected {YAML_FORMAT!r}, got {data['format']!r}")
    return data


def write_yaml(model: GMM, path: PathLike) -> Path:
    """Write the YAML layout (floats as shortest round-tripping decimals)."""
    import yaml

    data = {"format": YAML_FORMAT, "K": model.n_components, "d": model.n_dims,
            "attractor": model.attractor.tolist(), "priors": model.priors.tolist(),
            "means": model.means.tolist(), "covariances": model.covariances.tolist()}
    if not model.metric_is_identity:
        data["lyapunov"] = {"P": model.metric.tolist()}
    data["meta"] = jsonable(model.meta)
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
    return write_text_atomic(path, "# SEDS model, layout seds-casadi/ds-yaml@1 (docs/deploy.md)\n" + text)


# ------------------------------------------------------------------------- dispatch
def import_model(path: PathLike, target: ArrayLike | None = None) -> GMM:
    """Read ``.mat`` / ``.txt`` (the library's layouts) or ``.yaml`` / ``.yml`` by suffix.

    Parameters
    ----------
    path : path
    target : array_like, shape (d,), optional
        For the library's layouts: where their frame's origin goes.
    """
    path = Path(path)
    kind = IMPORT_SUFFIXES.get(path.suffix.lower())
    if kind is None:
        raise InputError(f"{path}: expected a .mat, .txt, .yaml or .yml file, got suffix "
                         f"{path.suffix or '(none)'!r}")
    check_input_file(path, {"yaml": "YAML model", "matlab": ".mat model"}.get(kind, "text model"))
    if kind == "yaml":
        if target is not None:
            raise InputError(f"{path}: --target: expected no --target for a YAML model, which "
                             "carries its own attractor (it applies to the library's .mat, .txt)")
        return read_yaml(path)
    return read_mat(path, target) if kind == "matlab" else read_text(path, target)
