"""Gaussian mixture model of ``[xi; xidot]`` and its regression velocity field (GMR).

The model is the paper's eq. 4-9: ``K`` components on the joint space of
position ``xi`` (``d`` values) and velocity ``xidot`` (``d`` values).  The
velocity field is ``f(xi) = sum_k h_k(xi) (A_k xi + b_k)`` with
``A_k = Sigma_xd,x Sigma_x^-1`` and ``b_k = mu_xd - A_k mu_x``.

Everything here is plain numpy, vectorised over samples, and evaluated in log
space so that ``f`` stays finite far from the data.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
from scipy.special import logsumexp

from . import _gmr_kernel
from ._checks import as_array
from ._io import read_utf8, write_json_atomic
from .exceptions import InputError, ModelFileError

MODEL_FORMAT = "seds-casadi/model@1"
MODEL_FORMAT_METRIC = "seds-casadi/model@2"
"""@1 plus a top-level ``"lyapunov": {"P": [d][d]}``; models with ``P = I`` are still @1."""
MODEL_FORMATS = (MODEL_FORMAT, MODEL_FORMAT_METRIC)
SYMMETRY_TOL = 1e-10  # relative; JSON keeps floats exactly, so only real asymmetry trips it
SIMPLEX_TOL = 1e-9


@dataclass(frozen=True)
class GMM:
    """A Gaussian mixture on ``[xi; xidot]`` with an attractor.

    Parameters
    ----------
    priors : ndarray, shape (n_components,)
        Mixing weights, on the simplex.
    means : ndarray, shape (n_components, 2 * n_dims)
        Component means ``[mu_x; mu_xd]``.
    covariances : ndarray, shape (n_components, 2 * n_dims, 2 * n_dims)
        Symmetric positive definite component covariances.
    attractor : ndarray, shape (n_dims,)
        The target ``xi*``.
    meta : dict
        Free-form provenance (objective, solver status, data name, ...).
    lyapunov : ndarray, shape (n_dims, n_dims), optional
        The metric ``P`` of the model's Lyapunov function ``V = (xi - xi*)^T P (xi - xi*)``
        (symmetric positive definite); ``None`` is the paper's ``P = I``.  See
        :mod:`seds_casadi.stability`.
    order : {1, 2}
        The motion order: 1, the state is the position; 2, the state is ``[x; v]`` (``n_dims =
        2 d``, positions its first ``d`` coordinates) and the field is ``[xdot; vdot]``
        (:mod:`seds_casadi.second_order`).  Nothing else depends on it: the model is the same
        first-order GMM on its ``n_dims`` state.
    """

    priors: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    attractor: np.ndarray
    meta: dict = field(default_factory=dict)
    lyapunov: np.ndarray | None = None
    order: int = 1

    def __post_init__(self):
        priors = as_array("priors", self.priors, 1, "(n_components,)")
        n_components = priors.shape[0]
        if n_components < 1:
            raise InputError("Expected at least one component, got priors with shape (0,)")
        attractor = as_array("attractor", self.attractor, 1, "(n_dims,)")
        d = attractor.shape[0]
        if d < 1:
            raise InputError("Expected attractor with shape (n_dims,), n_dims >= 1, got (0,)")
        means = as_array("means", self.means, 2, f"({n_components}, {2 * d})")
        if means.shape != (n_components, 2 * d):
            raise InputError(f"Expected means with shape ({n_components}, {2 * d}), got {means.shape}")
        cov = as_array("covariances", self.covariances, 3, f"({n_components}, {2 * d}, {2 * d})")
        if cov.shape != (n_components, 2 * d, 2 * d):
            raise InputError(
                f"Expected covariances with shape ({n_components}, {2 * d}, {2 * d}), got {cov.shape}"
            )
        if np.any(priors <= 0) or abs(priors.sum() - 1.0) > SIMPLEX_TOL:
            raise InputError(
                f"Expected priors > 0 summing to 1, got {np.array2string(priors, precision=6)}"
                f" (sum {priors.sum():.12g})"
            )
        for k in range(n_components):
            scale = max(np.abs(cov[k]).max(), np.finfo(float).tiny)
            if np.abs(cov[k] - cov[k].T).max() > SYMMETRY_TOL * scale:
                raise InputError(f"Expected symmetric covariances, component {k} is not symmetric")
            try:
                np.linalg.cholesky(cov[k])
            except np.linalg.LinAlgError:
                eig = np.linalg.eigvalsh(cov[k]).min()
                raise InputError(
                    f"Expected positive definite covariances, component {k} has eigenvalue {eig:.3g}"
                ) from None
        metric = None
        if self.lyapunov is not None:
            from .stability import check_metric

            metric = check_metric(self.lyapunov, d, "lyapunov")
            if np.array_equal(metric, np.eye(d)):
                metric = None
        object.__setattr__(self, "lyapunov", metric)
        from .second_order import check_order

        order = check_order(self.order)
        if order == 2 and d % 2:
            raise InputError(f"Expected an even state dimension 2 d for order 2 (state [x; v]), got {d}")
        object.__setattr__(self, "order", order)
        # Freeze validated copies; the dataclass is immutable from here on.
        values = [("priors", priors), ("means", means), ("covariances", cov), ("attractor", attractor)]
        if metric is not None:
            values.append(("lyapunov", metric))
        for name, value in values:
            value = value.copy()
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "meta", dict(self.meta))

    @property
    def metric(self) -> np.ndarray:
        """``P`` of the Lyapunov function, ``(n_dims, n_dims)``: the identity when unset."""
        return np.eye(self.n_dims) if self.lyapunov is None else self.lyapunov

    # ----------------------------------------------------------------- shapes
    @property
    def n_components(self) -> int:
        """Number of mixture components ``K``."""
        return self.priors.shape[0]

    @property
    def n_dims(self) -> int:
        """State dimension ``d``."""
        return self.attractor.shape[0]

    @property
    def position_dims(self) -> int:
        """Position dimension: ``n_dims`` for order 1, ``n_dims / 2`` for order 2."""
        return self.n_dims // self.order

    def n_parameters(self, form: str = "likelihood") -> int:
        """Free parameters after eliminating ``mu_xd`` by condition (a).

        ``"likelihood"``: ``K (1 + 2 d (d + 1))``; ``"mse"``: ``K (1 + 3/2 d (d + 1))``
        (``Sigma_xd`` unused).  These are the counts of docs/design.md (parameter counts).
        """
        return parameter_count(self.n_components, self.n_dims, form)

    # ---------------------------------------------------------- linear parts
    def linear_systems(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-component linear systems ``A_k`` and offsets ``b_k``.

        Returns
        -------
        A : ndarray, shape (n_components, n_dims, n_dims)
        b : ndarray, shape (n_components, n_dims)
        """
        d = self.n_dims
        sxx = self.covariances[:, :d, :d]
        sdx = self.covariances[:, d:, :d]
        # A Sigma_x = Sigma_xd,x  <=>  Sigma_x A^T = Sigma_x,xd (Sigma_x symmetric)
        A = np.transpose(np.linalg.solve(sxx, np.transpose(sdx, (0, 2, 1))), (0, 2, 1))
        b = self.means[:, d:] - np.einsum("kij,kj->ki", A, self.means[:, :d])
        return A, b

    # ------------------------------------------------------------------- GMR
    @cached_property
    def _gmr_terms(self) -> tuple[np.ndarray, ...]:
        """``A (K,d,d), b (K,d), L^-1 (K,d,d), mu_x (K,d), log c (K,)`` of eq. 9, computed once."""
        d = self.n_dims
        A, b = self.linear_systems()
        L = np.linalg.cholesky(self.covariances[:, :d, :d])
        log_det = 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)
        log_c = np.log(self.priors) - 0.5 * (d * math.log(2 * math.pi) + log_det)
        return A, b, np.linalg.inv(L), self.means[:, :d].copy(), log_c

    @cached_property
    def _stacked_terms(self) -> _gmr_kernel.StackedTerms:
        """:attr:`_gmr_terms` stacked over the components for the fast velocity kernel."""
        return _gmr_kernel.stack_terms(*self._gmr_terms)

    def _weights(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Responsibilities ``h`` (n, K) in log space and whitened residuals ``z`` (n, K, d)."""
        _, _, Linv, mu, log_c = self._gmr_terms
        z = np.einsum("kij,nkj->nki", Linv, X[:, None, :] - mu[None])
        log_w = log_c[None] - 0.5 * np.einsum("nki,nki->nk", z, z)
        return np.exp(log_w - logsumexp(log_w, axis=1, keepdims=True)), z

    def responsibilities(self, X) -> np.ndarray:
        """Activation weights ``h_k(xi)`` (eq. 9), computed in log space.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_dims)

        Returns
        -------
        H : ndarray, shape (n_samples, n_components)
        """
        return self._weights(self._check_positions(X))[0]

    def velocity(self, X, validate: bool = True) -> np.ndarray:
        """GMR velocity ``f(xi)`` (eq. 9).

        Parameters
        ----------
        X : array_like, shape (n_samples, n_dims)
        validate : bool
            ``False`` skips the input checks (hot loops that already hold a float array).

        Returns
        -------
        Xd : ndarray, shape (n_samples, n_dims)

        Notes
        -----
        Batches are evaluated in cache-sized blocks with the components stacked into two
        matrix products; one row (``n_samples = 1``, the controller-loop query) takes a short
        path of a dozen small numpy calls.  docs/benchmarks.md has the measured rates.

        Examples
        --------
        >>> import numpy as np
        >>> from seds_casadi.model import GMM
        >>> m = GMM(priors=[1.0], means=[[0.0, 0.0]], covariances=[[[1.0, -2.0], [-2.0, 5.0]]],
        ...         attractor=[0.0])
        >>> m.velocity([[1.0], [3.0]]).ravel().tolist()
        [-2.0, -6.0]
        """
        X = self._check_positions(X) if validate else X
        return _gmr_kernel.velocity(X, self._stacked_terms)

    def jacobian(self, X, validate: bool = True) -> np.ndarray:
        """Analytic Jacobian ``df/dxi`` of the GMR velocity.

        ``J = sum_k h_k A_k + sum_k (A_k xi + b_k) h_k (g_k - sum_j h_j g_j)^T`` with
        ``g_k = -Sigma_x^k^-1 (xi - mu_x^k)``.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_dims)
        validate : bool
            ``False`` skips the input checks.

        Returns
        -------
        J : ndarray, shape (n_samples, n_dims, n_dims)
        """
        X = self._check_positions(X) if validate else X
        A, b, Linv = self._gmr_terms[:3]
        H, z = self._weights(X)
        grad = -np.einsum("kji,nkj->nki", Linv, z)  # -Sigma_x^-1 (x - mu) = -L^-T z
        F = np.einsum("kij,nj->nki", A, X) + b[None]
        g_bar = np.einsum("nk,nkj->nj", H, grad)
        dH = H[..., None] * (grad - g_bar[:, None, :])  # (n, K, d)
        return np.einsum("nk,kij->nij", H, A) + np.einsum("nki,nkj->nij", F, dH)

    # -------------------------------------------------------------- density
    def log_likelihood(self, X, Xd) -> np.ndarray:
        """Per-sample joint log-density ``log P(xi, xidot)`` (eq. 5).

        Parameters
        ----------
        X, Xd : array_like, shape (n_samples, n_dims)

        Returns
        -------
        log_p : ndarray, shape (n_samples,)
        """
        X = self._check_positions(X)
        Xd = as_array("Xd", Xd, 2, f"(n_samples, {self.n_dims})")
        if Xd.shape != X.shape:
            raise InputError(f"Expected Xd with shape {X.shape} like X, got {Xd.shape}")
        Z = np.hstack([X, Xd])
        D = Z.shape[1]
        L = np.linalg.cholesky(self.covariances)
        diff = Z[:, None, :] - self.means[None]
        z = np.linalg.solve(L[None], diff[..., None])[..., 0]
        log_det = 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)
        log_w = (np.log(self.priors) - 0.5 * (D * math.log(2 * math.pi) + log_det))[None] \
            - 0.5 * np.sum(z * z, axis=2)
        return logsumexp(log_w, axis=1)

    def _check_positions(self, X) -> np.ndarray:
        X = as_array("X", X, 2, f"(n_samples, {self.n_dims})")
        if X.shape[1] != self.n_dims:
            raise InputError(f"Expected X with shape (n_samples, {self.n_dims}), got {X.shape}")
        return X

    # -------------------------------------------------------------- JSON I/O
    def to_dict(self) -> dict:
        """The model file dictionary (see docs/model_format.md): ``seds-casadi/model@1``, or
        ``@2`` with a ``"lyapunov"`` entry when ``P`` is not the identity."""
        out = {
            "format": MODEL_FORMAT if self.lyapunov is None else MODEL_FORMAT_METRIC,
            "dim": self.n_dims,
            **({"order": self.order} if self.order != 1 else {}),
            "attractor": self.attractor.tolist(),
            "priors": self.priors.tolist(),
            "means": self.means.tolist(),
            "covariances": self.covariances.tolist(),
        }
        if self.lyapunov is not None:
            out["lyapunov"] = {"P": self.lyapunov.tolist()}
        out["meta"] = self.meta
        return out

    @classmethod
    def from_dict(cls, data: dict, source: str = "model") -> GMM:
        """Build a model from a ``seds-casadi/model@1`` or ``@2`` dictionary, validating every field."""
        if not isinstance(data, dict):
            raise ModelFileError(f"{source}: expected a JSON object, got {type(data).__name__}")
        fmt = data.get("format")
        if fmt not in MODEL_FORMATS:
            raise ModelFileError(
                f"{source}: field 'format': expected one of {', '.join(map(repr, MODEL_FORMATS))}, "
                f"got {fmt!r}"
            )
        required = ("dim", "attractor", "priors", "means", "covariances")
        missing = [k for k in required if k not in data]
        if missing:
            raise ModelFileError(f"{source}: missing field(s) {', '.join(map(repr, missing))}")
        optional = {"format", "meta", "order"} | ({"lyapunov"} if fmt == MODEL_FORMAT_METRIC else set())
        unknown = sorted(set(data) - set(required) - optional)
        if unknown:
            raise ModelFileError(f"{source}: unknown field(s) {', '.join(map(repr, unknown))}")
        dim = data["dim"]
        if isinstance(dim, bool) or not isinstance(dim, int) or dim < 1:
            raise ModelFileError(f"{source}: field 'dim': expected an integer >= 1, got {dim!r}")
        meta = data.get("meta", {})
        if not isinstance(meta, dict):
            raise ModelFileError(f"{source}: field 'meta': expected an object, got {type(meta).__name__}")
        arrays = {}
        for name in required[1:]:
            arrays[name] = _number_array(data[name], name, source)
        if isinstance(data.get("lyapunov"), dict) and "P" in data["lyapunov"]:
            _number_array(data["lyapunov"]["P"], "lyapunov.P", source)
        if arrays["attractor"].shape != (dim,):
            raise ModelFileError(
                f"{source}: field 'attractor': expected shape ({dim},) from 'dim',"
                f" got {arrays['attractor'].shape}"
            )
        metric = _metric_field(data.get("lyapunov"), dim, source) if "lyapunov" in data else None
        order = _order_field(data.get("order", 1), dim, source)
        try:
            return cls(meta=meta, lyapunov=metric, order=order, **arrays)
        except InputError as exc:
            field_name = next((n for n in required[1:] if n in str(exc)), "model")
            raise ModelFileError(f"{source}: field {field_name!r}: {exc}") from None

    def save(self, path) -> None:
        """Write the model as JSON, atomically (a crash never leaves half a file)."""
        write_json_atomic(path, self.to_dict())

    @classmethod
    def load(cls, path) -> GMM:
        """Read a ``seds-casadi/model@1`` or ``@2`` JSON file; never executes code."""
        path = Path(path)
        text = read_utf8(path, "model file", ModelFileError)
        try:
            data = json.loads(text, parse_constant=_reject_constant)
        except RecursionError:
            raise ModelFileError(f"{path}: not valid JSON for a model (nested too deeply)") from None
        except (json.JSONDecodeError, ValueError) as exc:
            raise ModelFileError(f"{path}: not valid JSON ({exc})") from None
        return cls.from_dict(data, source=str(path))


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
    from .stability import check_metric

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


def parameter_count(n_components: int, n_dims: int, form: str = "likelihood") -> int:
    """Free parameters of a SEDS model (docs/design.md, parameter counts).

    Examples
    --------
    >>> parameter_count(6, 2, "likelihood"), parameter_count(6, 2, "mse")
    (78, 60)
    """
    K, d = n_components, n_dims
    if form == "likelihood":
        return K * (1 + 2 * d * (d + 1))
    if form in ("mse", "direction"):
        return K * (1 + 3 * d * (d + 1) // 2)
    if form == "em":
        # unconstrained joint GMM: priors (K-1), means 2d, covariances d(2d+1)
        return K * (1 + 2 * d + d * (2 * d + 1)) - 1
    raise InputError(f"Expected form 'likelihood', 'mse', 'direction' or 'em', got {form!r}")
