"""Decision vector ``theta`` <-> GMM: the maps between a model and the NLP's variables.

Per component ``k`` (all in scaled units, see :class:`~seds_casadi.nlp.scaling.Scaling`) the
model is written as

- priors ``pi = softmax(w)`` with the last logit fixed at 0 (``K - 1`` free logits);
- ``mu_x`` free (``d`` values);
- ``Sigma_x = L_x L_x^T + floor I`` with ``L_x`` lower triangular (``d (d + 1) / 2``);
- ``A_k`` in one of the stability encodings of :mod:`seds_casadi.model.encodings` (``d^2``);
- likelihood only: the conditional (residual) covariance
  ``Sigma_r = L_r L_r^T + floor I``;
- with a jointly learned Lyapunov metric, once: ``P = tau I + L_P L_P^T`` (``d (d + 1) / 2``).

The joint covariance is then ``[[Sigma_x, Sigma_x A^T], [A Sigma_x, A Sigma_x A^T + Sigma_r]]``
(SPD because ``Sigma_x`` and its Schur complement ``Sigma_r`` are) and condition (a) is
eliminated by ``mu_xd = A (mu_x - xi*)``, so ``A_k = Sigma_xd,x Sigma_x^-1`` exactly.
See docs/theory.md for the derivation and docs/design.md for the module map.
"""

from __future__ import annotations

import numpy as np

from ..core.exceptions import InputError
from ..model.encodings import a_matrix, a_to_vec, metric_from_vec, metric_to_vec
from ..model.gmm import GMM
from ..model.linalg import lower_from_vec, np_zeros, tril_index
from .layout import Layout


# ------------------------------------------------------------- numpy (un)packing
def _chol_floor(S: np.ndarray, floor: float, what: str) -> tuple[np.ndarray, bool]:
    """``L`` with ``L L^T = S - floor I``; eigenvalues clipped (and reported) if needed."""
    R = S - floor * np.eye(S.shape[0])
    R = 0.5 * (R + R.T)
    try:
        return np.linalg.cholesky(R), False
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(R)
        w = np.maximum(w, 1e-3 * floor)
        return np.linalg.cholesky((V * w) @ V.T), True


def theta_from_model(model: GMM, layout: Layout, floor: float, margin: float,
                     delta: float) -> tuple[np.ndarray, list[str]]:
    """Decision vector of a model given in scaled units (attractor as stored in it).

    The model's own metric ``P`` (normalised to ``trace P = d``) is the one its ``A_k`` are
    encoded with, unless the layout's ``P`` is the identity.

    Parameters
    ----------
    model : GMM
        In scaled units.
    floor, margin, delta : float
        Covariance floor, stability margin and minor floor, in scaled units.

    Returns
    -------
    theta : ndarray, shape (layout.size,)
    adjusted : list of str
        Blocks that had to be projected (covariance below the floor, ...).
    """
    K, d = layout.n_components, layout.n_dims
    theta = np.zeros(layout.size)
    adjusted = []
    logp = np.log(model.priors)
    theta[:K - 1] = logp[:-1] - logp[-1]
    A_all, _ = model.linear_systems()
    tri = tril_index(d)
    P = None if layout.p_role == "identity" else model.metric  # None: the encodings' P = I
    for k in range(K):
        sl = layout.component_slices(k)
        cov = model.covariances[k]
        sx = cov[:d, :d]
        theta[sl["mu"]] = model.means[k, :d]
        Lx, clipped = _chol_floor(sx, floor, "Sigma_x")
        if clipped:
            adjusted.append(f"Sigma_x[{k}] raised to the covariance floor")
        theta[sl["lx"]] = [Lx[i, j] for i, j in tri]
        A = A_all[k]
        theta[sl["a"]], clipped = a_to_vec(A, layout.encoding, margin, delta, P)
        if clipped:
            adjusted.append(f"A[{k}] symmetric part moved inside the margin")
        if layout.has_residual:
            sr = cov[d:, d:] - A @ sx @ A.T
            Lr, clipped = _chol_floor(sr, floor, "Sigma_r")
            if clipped:
                adjusted.append(f"Sigma_r[{k}] raised to the covariance floor")
            theta[sl["lr"]] = [Lr[i, j] for i, j in tri]
    if layout.p_role == "joint":
        theta[layout.metric_slice] = metric_to_vec(P)
    return theta, adjusted


def metric_from_theta(theta, layout: Layout, fixed_P: np.ndarray) -> np.ndarray:
    """``P`` (numpy, normalised) of a decision vector: the identity, ``fixed_P`` (the NLP
    parameter of a ``"fixed"`` layout) or the decision vector's own block (``"joint"``)."""
    if layout.p_role == "identity":
        return np.eye(layout.n_dims)
    if layout.p_role == "fixed":
        return np.asarray(fixed_P, float)
    P = metric_from_vec(np.asarray(theta, float)[layout.metric_slice], layout.n_dims, np_zeros)
    return P * (layout.n_dims / np.trace(P))


def blocks_from_theta(theta, layout: Layout, floor: float, margin: float, delta: float,
                      fixed_P: np.ndarray):
    """Numpy ``(priors (K,), mu_x (K,d), Sigma_x (K,d,d), A (K,d,d), Sigma_r (K,d,d) | None)``.

    ``fixed_P`` is the NLP parameter ``P`` of a ``"fixed"`` layout (not used otherwise).
    """
    theta = np.asarray(theta, float).ravel()
    if theta.shape != (layout.size,):
        raise InputError(f"Expected theta with shape ({layout.size},), got {theta.shape}")
    K, d = layout.n_components, layout.n_dims
    w = np.concatenate([theta[:K - 1], [0.0]])
    priors = np.exp(w - w.max())
    priors /= priors.sum()
    mu = np.empty((K, d))
    sx = np.empty((K, d, d))
    A = np.empty((K, d, d))
    sr = np.empty((K, d, d)) if layout.has_residual else None
    eye = np.eye(d)
    P = _graph_metric(theta, layout, fixed_P)
    for k in range(K):
        sl = layout.component_slices(k)
        mu[k] = theta[sl["mu"]]
        Lx = lower_from_vec(theta[sl["lx"]], d, np_zeros)
        sx[k] = Lx @ Lx.T + floor * eye
        A[k] = a_matrix(theta[sl["a"]], d, layout.encoding, margin, delta, np_zeros, P)
        if sr is not None:
            Lr = lower_from_vec(theta[sl["lr"]], d, np_zeros)
            sr[k] = Lr @ Lr.T + floor * eye
    return priors, mu, sx, A, sr


def _graph_metric(theta: np.ndarray, layout: Layout, fixed_P: np.ndarray):
    """``P`` as the NLP's graph uses it in the encodings: None (the identity, kept out), the
    fixed parameter, or the unnormalised ``tau I + L L^T`` of a joint layout."""
    if layout.p_role == "joint":
        return metric_from_vec(theta[layout.metric_slice], layout.n_dims, np_zeros)
    return None if layout.p_role == "identity" else np.asarray(fixed_P, float)


def model_from_blocks(priors, mu, sx, A, sr, attractor) -> GMM:
    """Assemble the joint GMM (in the blocks' units) with ``mu_xd = A (mu_x - xi*)``."""
    K, d = mu.shape
    means = np.hstack([mu, np.einsum("kij,kj->ki", A, mu - attractor)])
    cov = np.empty((K, 2 * d, 2 * d))
    for k in range(K):
        sdx = A[k] @ sx[k]
        cov[k, :d, :d] = sx[k]
        cov[k, d:, :d] = sdx
        cov[k, :d, d:] = sdx.T
        sdd = sdx @ A[k].T + sr[k]
        cov[k, d:, d:] = 0.5 * (sdd + sdd.T)
    return GMM(priors, means, cov, attractor)


def residual_covariances(priors, mu, sx, A, X, Xd, attractor, floor: float) -> np.ndarray:
    """``Sigma_r`` for MSE/direction models: responsibility-weighted residual covariance.

    The objective does not use ``Sigma_xd``; this keeps a valid, meaningful density.
    Shapes as in :func:`blocks_from_theta`; returns ``(K, d, d)``.
    """
    K, d = mu.shape
    tmp = GMM(priors, np.hstack([mu, np.zeros((K, d))]),
              np.stack([np.block([[sx[k], np.zeros((d, d))], [np.zeros((d, d)), np.eye(d)]])
                        for k in range(K)]), attractor)
    H = tmp.responsibilities(X)
    out = np.empty((K, d, d))
    for k in range(K):
        R = Xd - (X - attractor) @ A[k].T
        wk = H[:, k]
        tot = wk.sum()
        out[k] = (R.T * wk) @ R / tot if tot > 1e-300 else np.eye(d)
        out[k] = 0.5 * (out[k] + out[k].T) + floor * np.eye(d)
    return out
