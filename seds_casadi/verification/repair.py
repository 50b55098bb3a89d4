"""Repair: the nearest model that meets Theorem 1 with a margin.

For each component whose condition (b) fails, ``A_k`` is replaced by its projection
(:func:`seds_casadi.model.lyapunov.project_component`): in whitened coordinates
``B = R^T A R^-T`` (``P = R R^T``; ``P = I`` is the paper's case) the eigenvalues of the
symmetric part are clipped to ``<= -rate / 2`` and the skew part is kept, the smallest change
in the ``P``-weighted Frobenius norm ``|dA|_P = |R^T dA R^-T|_F``.  Then
``mu_xd = A_k (mu_x - xi*)`` so that (a) holds, and the velocity block is reset to
``A_k Sigma_x A_k^T + S_k`` (``S_k`` the component's old Schur complement) so the joint
covariance stays positive definite with the new regression matrix.

The change is bounded: a model whose repair moves some ``A_k`` or offset ``b_k`` by more
than ``max_change`` (relative, see :class:`RepairResult`) is reported as not repairable.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.exceptions import InputError
from ..core.fileio import jsonable
from ..core.params import Real, check
from ..data.demos import Demos
from ..model.gmm import GMM
from ..model.joint import joint_covariance, schur_complement
from ..model.lyapunov import project_component, rate_bounds
from .certificate import is_certified
from .measures import eq23

REPAIR_SLACK_REL = 1e-8
"""Clip to ``rate = margin + slack |S_k|`` (``|S_k|`` the spectral norm of the whitened
``P A_k + A_k^T P``): ten times the verifier's relative tolerance on (b), so a repaired
component passes it with margin 0 despite rounding."""
DEFAULT_MAX_CHANGE = 0.05


@dataclass
class RepairResult:
    """Outcome of :func:`repair`.

    ``components[k]`` holds ``rate_before`` / ``rate_after`` (largest generalised eigenvalue
    of ``(P A_k + A_k^T P, P)``), ``a_change`` (``|dA_k|_P``) and ``a_change_rel``
    (``/ |A_k|_P``), ``offset_change`` (``|db_k|``) and ``offset_change_rel``
    (``/ (|A_k|_2 L)``, ``L`` the largest distance from the attractor to the data; the
    verifier scales (a) by the radius of its sample box, which differs), and
    ``projected``.

    Parameters
    ----------
    model : GMM
        The repaired model.
    margin, max_change : float
    extent_radius : float
    components : list of dict
        Per component (above).
    within_bound, certified : bool
    data : dict
        With demos: eq. 23 before and after, the velocity change.
    """

    model: GMM
    margin: float
    max_change: float
    extent_radius: float
    components: list
    within_bound: bool
    certified: bool
    data: dict = field(default_factory=dict)

    @property
    def largest_change(self) -> float:
        """Largest ``a_change_rel`` or ``offset_change_rel`` over the components."""
        return self.model.meta["repair"]["largest_change"]

    def summary(self) -> str:
        n = sum(c["projected"] for c in self.components)
        which = "I" if self.model.metric_is_identity else "learned"
        lines = [f"Repair (margin {self.margin:g}, P = {which}):"
                 f" {n}/{len(self.components)} components projected; largest relative change "
                 f"{self.largest_change:.3g} (bound {self.max_change:g})"]
        if self.data:
            lines.append(f"eq. 23 on the data: {self.data['eq23_before']:.4g} before, "
                         f"{self.data['eq23_after']:.4g} after; max |df| / RMS |f| = "
                         f"{self.data['velocity_change_rel']:.3g}")
        verdict = "certified" if self.certified else "not certified"
        lines.append(f"Result: {'within' if self.within_bound else 'NOT within'} the bound; "
                     f"Theorem 1 certificate: {verdict}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return jsonable({"format": "seds-casadi/repair@1", "margin": self.margin,
                         "max_change": self.max_change, "slack_rel": REPAIR_SLACK_REL,
                         "lyapunov": "identity" if self.model.metric_is_identity else "learned",
                         "extent_radius": self.extent_radius, "largest_change": self.largest_change,
                         "within_bound": self.within_bound, "certified": self.certified,
                         "components": self.components, "data": self.data})


def _whitening(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(R^T, R^-T)`` with ``P = R R^T``."""
    R = np.linalg.cholesky(P)
    return R.T, np.linalg.inv(R.T)


def _p_norm(M: np.ndarray, Rt, Rit) -> float:
    return float(np.linalg.norm(Rt @ M @ Rit))


def _extent(model: GMM, demos: Demos | None) -> float:
    """Largest distance from the attractor to the data (or to ``mu_x +- 3 sigma``)."""
    d, xs = model.n_dims, model.attractor
    if demos is not None:
        return max(float(np.max(np.linalg.norm(demos.X - xs, axis=1))), np.finfo(float).tiny)
    spread = 3 * np.sqrt(np.linalg.eigvalsh(model.covariances[:, :d, :d])[:, -1])
    return float(np.max(np.linalg.norm(model.means[:, :d] - xs, axis=1) + spread))


def repair(model: GMM, margin: float = 0.0, max_change: float = DEFAULT_MAX_CHANGE,
           demos: Demos | None = None) -> RepairResult:
    """The nearest model meeting Theorem 1 with ``margin`` (see the module docstring).

    Parameters
    ----------
    model : GMM
    margin : float
        Required ``-lambda_max`` of ``(P A_k + A_k^T P, P)``, 1/time in the model's units.
    max_change : float
        Largest accepted relative change of any ``A_k`` (``P``-norm) or ``b_k``.
    demos : Demos, optional
        With them the result reports eq. 23 before and after, and the velocity change.

    Returns
    -------
    RepairResult
    """
    if not isinstance(model, GMM):
        raise InputError(f"Expected a GMM, got {type(model).__name__}")
    check("margin", margin, Real(0))
    check("max_change", max_change, Real(0))
    if demos is not None and demos.n_dims != model.n_dims:
        raise InputError(f"Expected demos with {model.n_dims} dimensions like the model, got {demos.n_dims}")
    d, xs, P = model.n_dims, model.attractor, model.metric
    A, b = model.linear_systems()
    lam, norm = rate_bounds(A, P)
    whitening = _whitening(P)
    length = _extent(model, demos)
    means, covs, table = model.means.copy(), model.covariances.copy(), []
    for k in range(model.n_components):
        target = margin + REPAIR_SLACK_REL * norm[k]
        projected = bool(lam[k] > -target)
        A_new = project_component(A[k], P, target) if projected else A[k]
        if projected:
            covs[k] = joint_covariance(covs[k][:d, :d], A_new, schur_complement(covs[k], d))
        means[k, d:] = A_new @ (means[k, :d] - xs)
        table.append(_component_row(k, projected, float(lam[k]), A[k], A_new, b[k], xs, whitening,
                                    length))
    within = all(max(r["a_change_rel"], r["offset_change_rel"]) <= max_change for r in table)
    largest = max(max(r["a_change_rel"], r["offset_change_rel"]) for r in table)
    meta = {key: value for key, value in model.meta.items() if key != "verification"}
    meta["repair"] = {"margin": float(margin), "largest_change": largest, "max_change": float(max_change),
                      "projected": [r["k"] for r in table if r["projected"]]}
    repaired = GMM(model.priors, means, covs, xs, meta=meta, metric=P, order=model.order)
    for row, rate in zip(table, rate_bounds(repaired.linear_systems()[0], P)[0], strict=True):
        row["rate_after"] = float(rate)
    data = {} if demos is None else _change_on_data(model, repaired, demos)
    return RepairResult(repaired, float(margin), float(max_change), length, table, within,
                        is_certified(repaired, margin, demos), data)


def _component_row(k: int, projected: bool, rate: float, A, A_new, b, xs, whitening, length) -> dict:
    """How much component ``k`` moved: ``|dA|_P`` and ``|db|``, absolute and relative."""
    a_change = _p_norm(A_new - A, *whitening)
    offset_change = float(np.linalg.norm(-A_new @ xs - b))
    a_scale, b_scale = _p_norm(A, *whitening), float(np.linalg.norm(A, 2)) * length
    return {"k": k, "projected": projected, "rate_before": rate,
            "a_change": a_change, "a_change_rel": a_change / max(a_scale, 1e-300),
            "offset_change": offset_change, "offset_change_rel": offset_change / max(b_scale, 1e-300)}


def _change_on_data(model: GMM, repaired: GMM, demos: Demos) -> dict:
    """eq. 23 before and after the repair, and the largest velocity change relative to RMS |f|."""
    before, after = model.velocity(demos.X), repaired.velocity(demos.X)
    rms = float(np.sqrt(np.mean(np.sum(before**2, axis=1))))
    return {"eq23_before": eq23(demos.Xd, before), "eq23_after": eq23(demos.Xd, after),
            "velocity_change_rel": float(np.max(np.linalg.norm(after - before, axis=1)))
            / max(rms, 1e-300), "n_samples": int(demos.X.shape[0])}
