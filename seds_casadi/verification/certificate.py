"""The Theorem 1 certificate (eq. 13) of a GMM, for its own metric ``P``: conditions (a) to (e)
per component, checked on the model's numbers alone with the tolerances of
:mod:`seds_casadi.verification.tolerances`, and the data box the tolerances are scaled by."""

from __future__ import annotations

import numpy as np

from ..core.exceptions import InputError
from ..data.demos import Demos
from ..model.gmm import GMM
from ..model.lyapunov import METRIC_PD_TOL, rate_bounds
from .tolerances import COV_PD_TOL_REL, NEGDEF_TOL_REL, OFFSET_TOL_REL, SIMPLEX_TOL
from .verdict import Check


# ---------------------------------------------------------------- certificate
def _linear_part_table(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvalues, natural frequencies ``|s|`` and damping ``-Re s / |s|`` of ``xidot = A xi``.

    Parameters
    ----------
    A : ndarray, shape (d, d)

    Returns
    -------
    poles : ndarray, shape (d,), complex
    wn, zeta : ndarray, shape (d,)
    """
    poles = np.linalg.eigvals(A).astype(complex)
    wn = np.abs(poles)
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero eigenvalue: nan, as control.damp
        zeta = -poles.real / wn
    return poles, wn, zeta


def _definiteness(S: np.ndarray, d: int) -> tuple[float, float]:
    """Condition (c) as ``(value, threshold)``: the smaller ``lambda_min / lambda_max`` of
    ``Sigma_x`` and of the Schur complement ``Sigma_xd - Sigma_xd,x Sigma_x^-1 Sigma_x,xd``.

    ``Sigma`` is positive definite iff both blocks are; checking them separately keeps the
    test about definiteness, not about the conditioning that a large ``A_k`` brings.
    """
    sx = S[:d, :d]
    ex = np.linalg.eigvalsh(sx)
    if ex[0] <= 0:
        return float(ex[0] / ex[-1]), COV_PD_TOL_REL
    schur = S[d:, d:] - S[d:, :d] @ np.linalg.solve(sx, S[:d, d:])
    es = np.linalg.eigvalsh(0.5 * (schur + schur.T))
    return float(min(ex[0] / ex[-1], es[0] / max(es[-1], np.finfo(float).tiny))), COV_PD_TOL_REL


def certificate(gmm: GMM, attractor: np.ndarray, margin: float, length: float):
    """Theorem 1 conditions per component, for the model's metric ``P``; returns (checks, table).

    Condition (b) is ``lambda_k <= -margin`` for the largest generalised eigenvalue ``lambda_k``
    of ``(P A_k + A_k^T P, P)``, i.e. ``Vdot <= -margin V`` per component
    (``lambda_max(A_k + A_k^T)`` for ``P = I``).
    """
    A, b = gmm.linear_systems()
    P = gmm.metric
    checks, table = [], []
    d = gmm.n_dims
    psum = float(np.sum(gmm.priors))
    simplex_ok = bool(np.all(gmm.priors > 0) and np.all(gmm.priors <= 1)
                      and abs(psum - 1.0) <= SIMPLEX_TOL)
    checks.append(Check("priors_simplex", abs(psum - 1.0), SIMPLEX_TOL, simplex_ok,
                        f"min prior {gmm.priors.min():.3g}, |sum - 1| <= {SIMPLEX_TOL:g}",
                        "certificate"))
    if not gmm.metric_is_identity:
        eig_p = np.linalg.eigvalsh(P)
        ratio = float(eig_p[0] / eig_p[-1])
        checks.append(Check("lyapunov_metric_pd", ratio, METRIC_PD_TOL, ratio > METRIC_PD_TOL,
                            "lambda_min(P) / lambda_max(P) of the Lyapunov metric", "certificate"))
    lams, norms = rate_bounds(A, P)
    what = "lambda_max(A_k + A_k^T)" if gmm.metric_is_identity else "lambda_max(P A_k + A_k^T P, P)"
    for k in range(gmm.n_components):
        Ak = A[k]
        lam, s_norm = float(lams[k]), float(norms[k])
        res = float(np.linalg.norm(b[k] + Ak @ attractor))
        a_thr = OFFSET_TOL_REL * max(float(np.linalg.norm(Ak, 2)), 1e-300) * length
        b_thr = -max(margin, NEGDEF_TOL_REL * s_norm) if s_norm > 0 else -margin
        cov_eig = np.linalg.eigvalsh(gmm.covariances[k])
        c_value, c_thr = _definiteness(gmm.covariances[k], d)
        poles, wn, zeta = _linear_part_table(Ak)
        hurwitz = bool(np.all(poles.real < 0))
        checks += [
            Check(f"theorem1_a[{k}]", res, a_thr, res <= a_thr,
                  "|b_k + A_k xi*| (condition a)", "certificate"),
            Check(f"theorem1_b[{k}]", lam, b_thr, (lam <= b_thr) if s_norm > 0 else False,
                  f"{what} <= -max(margin={margin:g}, rel. tol.) (condition b)", "certificate"),
            Check(f"theorem1_c[{k}]", c_value, c_thr, c_value > c_thr,
                  "min over Sigma_x and its Schur complement of lambda_min / lambda_max "
                  "(condition c)", "certificate"),
        ]
        table.append({
            "k": k, "prior": float(gmm.priors[k]), "offset_residual": res, "offset_threshold": a_thr,
            "sym_eig_max": lam, "sym_eig_threshold": b_thr, "margin_achieved": -lam,
            "cov_eig_min": float(cov_eig[0]), "cov_condition": float(cov_eig[-1] / cov_eig[0])
            if cov_eig[0] > 0 else None, "eig_A": [[float(p.real), float(p.imag)] for p in poles],
            "natural_frequency": wn.tolist(), "damping": zeta.tolist(), "hurwitz": hurwitz,
        })
    return checks, table


def data_box(model_or_field, demos, attractor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The data extent (always containing the attractor): from the demos, else from the GMM's
    ``mu_x +- 3 sqrt(diag Sigma_x)``; never degenerate."""
    d = attractor.shape[0]
    if demos is not None:
        pts = np.vstack([demos.X, attractor[None]])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
    elif isinstance(model_or_field, GMM):
        mx = model_or_field.means[:, :d]
        sd = np.sqrt(np.diagonal(model_or_field.covariances[:, :d, :d], axis1=1, axis2=2))
        lo = np.minimum((mx - 3 * sd).min(axis=0), attractor)
        hi = np.maximum((mx + 3 * sd).max(axis=0), attractor)
    else:
        raise InputError("Expected demos for a plain vector field (they set the sample box), got None")
    span = np.maximum(hi - lo, 1e-6 * max(float(np.max(hi - lo)), 1.0))
    return lo, lo + span


def extent_radius(lo: np.ndarray, hi: np.ndarray, attractor: np.ndarray) -> float:
    """Distance from the attractor to the farthest corner of the box ``[lo, hi]``."""
    return float(np.linalg.norm(np.max(np.abs(np.array([lo, hi]) - attractor), axis=0)))


def is_certified(gmm: GMM, margin: float = 0.0, demos: Demos | None = None) -> bool:
    """Theorem 1 certificate alone (no sampled checks): what
    :func:`~seds_casadi.verification.verify.verify` reports as ``certified``, at a fraction of
    its cost (used to rank multi-start results).

    Parameters
    ----------
    gmm : GMM
    margin : float
        Required rate (1/time).
    demos : Demos, optional
        Set the data box the tolerances are scaled by.
    """
    if not isinstance(gmm, GMM):
        raise InputError(f"Expected a GMM, got {type(gmm).__name__}")
    lo, hi = data_box(gmm, demos, gmm.attractor)
    checks, _ = certificate(gmm, gmm.attractor, float(margin), extent_radius(lo, hi, gmm.attractor))
    return all(c.passed for c in checks)
