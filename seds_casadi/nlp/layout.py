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
    """The NLP parameter vector ``p = [vec X_s (d x T), vec Xd_s, xi*_s, vec P (d^2), margin_s]``.

    The data, attractor, a fixed metric ``P`` and the scaled margin are parameters, so one
    built solver serves every data set of one size, every initial guess and every fixed ``P``.
    """

    n_dims: int
    n_samples: int

    @property
    def size(self) -> int:
        d, T = self.n_dims, self.n_samples
        return 2 * d * T + d + d * d + 1

    def split(self, p):
        """``(X (d, T), Xd (d, T), xs (d), P (d, d), margin)`` views of a symbolic ``p``."""
        import casadi as ca

        d, T = self.n_dims, self.n_samples
        n = d * T
        return (ca.reshape(p[:n], d, T), ca.reshape(p[n:2 * n], d, T), p[2 * n:2 * n + d],
                ca.reshape(p[2 * n + d:2 * n + d + d * d], d, d), p[-1])

    def metric_part(self, p):
        """``vec P`` and the margin: what the per-component terms depend on."""
        d, T = self.n_dims, self.n_samples
        return p[2 * d * T + d:2 * d * T + d + d * d], p[-1]

    def assemble(self, Xs: np.ndarray, Xds: np.ndarray, xs: np.ndarray, P: np.ndarray,
                 margin_s: float) -> np.ndarray:
        """Numeric ``p`` from scaled data ``(T, d)``, attractor, ``P`` and scaled margin."""
        P = np.asarray(P, float)
        return np.concatenate([Xs.ravel(), Xds.ravel(), xs, P.ravel(order="F"), [margin_s]])

