"""The NLP's index maps: the decision vector ``theta`` (:class:`Layout`) and the parameter
vector ``p`` (:class:`ParameterVector`), written once for every module that builds or reads them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.exceptions import InputError
from ..model.encodings import ENCODINGS
from ..model.linalg import ntri

OBJECTIVES = ("likelihood", "mse", "direction")
P_ROLES = ("identity", "fixed", "joint")
"""How ``P`` enters an NLP (``p_role``): ``"identity"`` (the paper's, no ``P`` in the graph),
``"fixed"`` (an NLP parameter: given, or computed from the data first) or ``"joint"``
(decision variables, learned with the model)."""


@dataclass(frozen=True)
class Layout:
    """Index map of the decision vector ``theta``.

    ``theta = [w (K - 1), then per component: mu_x (d), L_x (d(d+1)/2), A-part (d^2),
    L_r (d(d+1)/2, likelihood only), then L_P (d(d+1)/2, ``p_role`` "joint" only)]``.

    Parameters
    ----------
    n_components, n_dims : int
    objective : str
    encoding : str
        ``"minors"`` or ``"cholesky"``.
    p_role : str
        How ``P`` enters (:data:`P_ROLES`).
    """

    n_components: int
    n_dims: int
    objective: str
    encoding: str
    p_role: str = "identity"

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise InputError(f"Expected objective in {OBJECTIVES}, got {self.objective!r}")
        if self.encoding not in ENCODINGS:
            raise InputError(f"Expected encoding in {ENCODINGS}, got {self.encoding!r}")
        if self.p_role not in P_ROLES:
            raise InputError(f"Expected p_role in {P_ROLES}, got {self.p_role!r}")

    @property
    def has_residual(self) -> bool:
        """Whether ``Sigma_r`` (hence ``Sigma_xd``) is a decision variable."""
        return self.objective == "likelihood"

    @property
    def per_component(self) -> int:
        d = self.n_dims
        return d + ntri(d) + d * d + (ntri(d) if self.has_residual else 0)

    @property
    def n_metric(self) -> int:
        """Entries of ``L_P`` in ``theta`` (0 unless ``P`` is learned jointly)."""
        return ntri(self.n_dims) if self.p_role == "joint" else 0

    @property
    def size(self) -> int:
        """Length of ``theta``."""
        return self.n_components - 1 + self.n_components * self.per_component + self.n_metric

    @property
    def metric_slice(self) -> slice:
        return slice(self.size - self.n_metric, self.size)

    def component_slices(self, k: int) -> dict[str, slice]:
        """Slices of component ``k``'s blocks in ``theta``."""
        d = self.n_dims
        start = self.n_components - 1 + k * self.per_component
        out = {}
        for name, length in (("mu", d), ("lx", ntri(d)), ("a", d * d),
                             ("lr", ntri(d) if self.has_residual else 0)):
            out[name] = slice(start, start + length)
            start += length
        return out


@dataclass(frozen=True)
class ParameterVector:
    """The NLP parameter vector
    ``p = [vec X_s (d x T), vec Xd_s, vec F_1 (n_1 x T), ..., xi*_s, vec P (d^2), margin_s]``.

    The data, attractor, a fixed metric ``P`` and the scaled margin are parameters, so one
    built solver serves every data set of one size, every initial guess and every fixed ``P``.
    The blocks ``F_i`` hold the objective's per-sample features of the data
    (:func:`seds_casadi.nlp.natural.data_features`; ``feature_rows`` their rows), formed once
    per data set rather than at every evaluation of the objective and its derivatives.

    Parameters
    ----------
    n_dims, n_samples : int
    feature_rows : tuple of int
        Rows of each feature block (:func:`seds_casadi.nlp.natural.data_feature_rows`).
    """

    n_dims: int
    n_samples: int
    feature_rows: tuple = ()

    @property
    def size(self) -> int:
        d = self.n_dims
        return self._tail + d + d * d + 1

    @property
    def _tail(self) -> int:
        """Where ``xi*_s`` starts."""
        return (2 * self.n_dims + sum(self.feature_rows)) * self.n_samples

    def split(self, p):
        """``(X (d, T), Xd (d, T), xs (d), P (d, d), margin)`` views of a symbolic ``p``."""
        import casadi as ca

        d, T = self.n_dims, self.n_samples
        n, t = d * T, self._tail
        return (ca.reshape(p[:n], d, T), ca.reshape(p[n:2 * n], d, T), p[t:t + d],
                ca.reshape(p[t + d:t + d + d * d], d, d), p[-1])

    def features(self, p) -> tuple:
        """The blocks ``F_i`` (feature_rows[i], T), views of a symbolic ``p``."""
        import casadi as ca

        T, start, out = self.n_samples, 2 * self.n_dims * self.n_samples, []
        for rows in self.feature_rows:
            out.append(ca.reshape(p[start:start + rows * T], rows, T))
            start += rows * T
        return tuple(out)

    def metric_part(self, p):
        """``vec P`` and the margin: what the per-component terms depend on."""
        t, d = self._tail, self.n_dims
        return p[t + d:t + d + d * d], p[-1]

    def assemble(self, Xs: np.ndarray, Xds: np.ndarray, xs: np.ndarray, P: np.ndarray,
                 margin_s: float, features: tuple = ()) -> np.ndarray:
        """Numeric ``p`` from scaled data, attractor, ``P``, scaled margin and features.

        Parameters
        ----------
        Xs, Xds : ndarray, shape (T, d)
            Scaled positions and velocities.
        xs : ndarray, shape (d,)
            Scaled attractor.
        P : ndarray, shape (d, d)
        margin_s : float
            Scaled margin.
        features : tuple of ndarray
            The feature blocks, shapes ``(feature_rows[i], T)``
            (:func:`seds_casadi.nlp.natural.data_features`).
        """
        P = np.asarray(P, float)
        shapes = tuple(np.shape(F) for F in features)
        if shapes != tuple((rows, self.n_samples) for rows in self.feature_rows):
            raise InputError(f"Expected feature blocks of rows {self.feature_rows} by "
                             f"{self.n_samples} samples, got shapes {shapes}")
        blocks = [np.asarray(F, float).ravel(order="F") for F in features]
        return np.concatenate([Xs.ravel(), Xds.ravel(), *blocks, xs, P.ravel(order="F"),
                               [margin_s]])
