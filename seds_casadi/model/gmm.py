"""The Gaussian mixture model of ``[xi; xidot]`` and its regression velocity field (GMR).

The model is the paper's eq. 4-9: ``K`` components on the joint space of position ``xi``
(``d`` values) and velocity ``xidot`` (``d`` values).  The velocity field is
``f(xi) = sum_k h_k(xi) (A_k xi + b_k)`` with ``A_k = Sigma_xd,x Sigma_x^-1`` and
``b_k = mu_xd - A_k mu_x``.

Everything here is plain numpy, vectorised over samples, and evaluated in log space so that
``f`` stays finite far from the data.  The file format is :mod:`seds_casadi.model.file`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.special import logsumexp

from ..core.checks import as_array
from ..core.exceptions import InputError, ModelFileError
from ..core.fileio import write_json_atomic
from ..core.params import Options, check
from ..core.types import ArrayLike, PathLike
from . import file as model_file
from . import kernel
from .lyapunov import check_metric, is_identity

SYMMETRY_TOL = 1e-10  # relative; JSON keeps floats exactly, so only real asymmetry trips it
SIMPLEX_TOL = 1e-9
ORDERS = (1, 2)
ORDER_RULE = Options(ORDERS, "1 (first-order motion) or 2 (second-order: state [x; v])")
"""What a motion order accepts (a bool or a float is no order)."""


def check_order(order, name: str = "order") -> int:
    """``order`` as 1 or 2, or :class:`InputError`.

    Parameters
    ----------
    order : object
    name : str
        The option's name, for the message.
    """
    return int(check(name, order, ORDER_RULE))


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
    metric : ndarray, shape (n_dims, n_dims), optional
        ``P``, the metric of the model's Lyapunov function ``V = (xi - xi*)^T P (xi - xi*)``
        (symmetric positive definite).  ``None`` is the paper's ``P = I``, resolved into the
        identity matrix here: ``metric`` is always a matrix.  See
        :mod:`seds_casadi.model.lyapunov`.
    order : {1, 2}
        The motion order: 1, the state is the position; 2, the state is ``[x; v]`` (``n_dims =
        2 d``, positions its first ``d`` coordinates) and the field is ``[xdot; vdot]``
        (:mod:`seds_casadi.data.states`).  Nothing else depends on it: the model is the same
        first-order GMM on its ``n_dims`` state.
    """

    priors: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    attractor: np.ndarray
    meta: dict = field(default_factory=dict)
    metric: np.ndarray | None = None
    order: int = 1

    def __post_init__(self):
        priors, means, cov, attractor = _checked_arrays(self.priors, self.means, self.covariances,
                                                        self.attractor)
        _check_priors(priors)
        _check_covariances(cov)
        d = attractor.shape[0]
        P = np.eye(d) if self.metric is None else check_metric(self.metric, d, "metric")
        order = check_order(self.order)
        if order == 2 and d % 2:
            raise InputError(f"Expected an even state dimension 2 d for order 2 (state [x; v]), got {d}")
        object.__setattr__(self, "order", order)
        # Freeze validated copies; the dataclass is immutable from here on.
        for name, value in (("priors", priors), ("means", means), ("covariances", cov),
                            ("attractor", attractor), ("metric", P)):
            value = value.copy()
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "meta", dict(self.meta))

    @property
    def metric_is_identity(self) -> bool:
        """Whether ``P = I`` (the paper's Theorem 1; the model file is then ``@1``)."""
        return is_identity(self.metric)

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

        Parameters
        ----------
        form : {"likelihood", "mse", "direction", "em"}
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
    def _stacked_terms(self) -> kernel.StackedTerms:
        """:attr:`_gmr_terms` stacked over the components for the fast velocity kernel."""
        return kernel.stack_terms(*self._gmr_terms)

    def _weights(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Responsibilities ``h`` (n, K) in log space and whitened residuals ``z`` (n, K, d)."""
        _, _, Linv, mu, log_c = self._gmr_terms
        z = np.einsum("kij,nkj->nki", Linv, X[:, None, :] - mu[None])
        log_w = log_c[None] - 0.5 * np.einsum("nki,nki->nk", z, z)
        return np.exp(log_w - logsumexp(log_w, axis=1, keepdims=True)), z

    def responsibilities(self, X: ArrayLike) -> np.ndarray:
        """Activation weights ``h_k(xi)`` (eq. 9), computed in log space.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_dims)

        Returns
        -------
        H : ndarray, shape (n_samples, n_components)
        """
        return self._weights(self._check_positions(X))[0]

    def velocity(self, X: ArrayLike, validate: bool = True) -> np.ndarray:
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
        >>> from seds_casadi.model.gmm import GMM
        >>> m = GMM(priors=[1.0], means=[[0.0, 0.0]], covariances=[[[1.0, -2.0], [-2.0, 5.0]]],
        ...         attractor=[0.0])
        >>> m.velocity([[1.0], [3.0]]).ravel().tolist()
        [-2.0, -6.0]
        """
        X = self._check_positions(X) if validate else X
        return kernel.velocity(X, self._stacked_terms)

    def jacobian(self, X: ArrayLike, validate: bool = True) -> np.ndarray:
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
    def log_likelihood(self, X: ArrayLike, Xd: ArrayLike) -> np.ndarray:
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
        """The model file dictionary (docs/model_format.md): ``seds-casadi/model@1``, or ``@2``
        with a ``"lyapunov"`` entry when ``P`` is not the identity."""
        return model_file.model_dict(self)

    @classmethod
    def from_dict(cls, data: dict, source: str = "model") -> GMM:
        """Build a model from a ``seds-casadi/model@1`` or ``@2`` dictionary, validating every field."""
        fields = model_file.model_fields(data, source)
        try:
            return cls(**fields)
        except InputError as exc:
            name = next((n for n in model_file.ARRAY_FIELDS if n in str(exc)), "model")
            raise ModelFileError(f"{source}: field {name!r}: {exc}") from None

    def save(self, path: PathLike) -> None:
        """Write the model as JSON, atomically (a crash never leaves half a file)."""
        write_json_atomic(path, self.to_dict())

    @classmethod
    def load(cls, path: PathLike) -> GMM:
        """Read a ``seds-casadi/model@1`` or ``@2`` JSON file; never executes code."""
        return cls.from_dict(model_file.read_json(path), source=str(path))


def _checked_arrays(priors, means, covariances, attractor) -> tuple:
    """The four arrays as finite floats of matching shapes, or :class:`InputError`."""
    priors = as_array("priors", priors, 1, "(n_components,)")
    K = priors.shape[0]
    if K < 1:
        raise InputError("Expected at least one component, got priors with shape (0,)")
    attractor = as_array("attractor", attractor, 1, "(n_dims,)")
    d = attractor.shape[0]
    if d < 1:
        raise InputError("Expected attractor with shape (n_dims,), n_dims >= 1, got (0,)")
    means = as_array("means", means, 2, f"({K}, {2 * d})")
    if means.shape != (K, 2 * d):
        raise InputError(f"Expected means with shape ({K}, {2 * d}), got {means.shape}")
    cov = as_array("covariances", covariances, 3, f"({K}, {2 * d}, {2 * d})")
    if cov.shape != (K, 2 * d, 2 * d):
        raise InputError(f"Expected covariances with shape ({K}, {2 * d}, {2 * d}), got {cov.shape}")
    return priors, means, cov, attractor


def _check_priors(priors: np.ndarray) -> None:
    if np.any(priors <= 0) or abs(priors.sum() - 1.0) > SIMPLEX_TOL:
        raise InputError(
            f"Expected priors > 0 summing to 1, got {np.array2string(priors, precision=6)}"
            f" (sum {priors.sum():.12g})"
        )


def _check_covariances(cov: np.ndarray) -> None:
    """Each ``(2d, 2d)`` covariance symmetric (relative to its scale) and positive definite."""
    for k in range(cov.shape[0]):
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


def parameter_count(n_components: int, n_dims: int, form: str = "likelihood") -> int:
    """Free parameters of a SEDS model (docs/design.md, parameter counts).

    Parameters
    ----------
    n_components, n_dims : int
    form : {"likelihood", "mse", "direction", "em"}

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
