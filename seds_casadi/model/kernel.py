"""Fast numpy evaluation of the GMR velocity ``sum_k h_k(x) (A_k x + b_k)``.

The components are stacked so that matrix products give, for all of them at once, the
whitened residuals ``z_k = Linv_k (x - mu_k)`` and the affine parts ``F_k = A_k x + b_k``;
then ``f = sum_k w_k F_k / sum_k w_k`` with ``w_k = exp(l_k - max l)`` and
``l_k = log_c_k - |z_k|^2 / 2`` (the log-space weights of
:meth:`seds_casadi.model.gmm.GMM.responsibilities`).  Batches run in blocks that stay in cache.
A single point takes a path of about ten small numpy calls: one product gives ``z`` and
``[F_k; 1]`` together, and the trailing 1 makes the weighted sum return ``sum_k w_k`` too.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

BLOCK_ELEMENTS = 1 << 17  # rows per block x K d: ~1 MB per temporary, cache-sized


class StackedTerms(NamedTuple):
    """The GMR constants stacked over the components (``K`` of them, ``d`` dimensions)."""

    M: np.ndarray  # (d, K d + K (d + 1)): x @ M - offset = [z_1 .. z_K, F_1, 1 .. F_K, 1]
    offset: np.ndarray  # (K d + K (d + 1),): [Linv_k mu_k ..., -b_k, -1 ...]
    S: np.ndarray  # (K d, K): -1/2 times the block sums, z * z -> -|z_k|^2 / 2
    W: np.ndarray  # (d, K d): W[j, k d + i] = Linv_k[i, j]
    c: np.ndarray  # (K d,): Linv_k mu_k, stacked
    G: np.ndarray  # (d, K d): G[j, k d + i] = A_k[i, j]
    b: np.ndarray  # (K d,)
    log_c: np.ndarray  # (K,)
    n_components: int
    n_dims: int


def stack_terms(A, b, Linv, mu, log_c) -> StackedTerms:
    """Stack ``A (K,d,d), b (K,d), Linv (K,d,d), mu (K,d), log_c (K,)`` for :func:`velocity`."""
    K, d = b.shape
    def stacked(M):  # (K, d, d) -> (d, K d) with column k d + i holding row i of M_k
        return np.ascontiguousarray(np.transpose(M, (2, 0, 1)).reshape(d, K * d))

    W, G = stacked(Linv), stacked(A)
    c = np.einsum("kij,kj->ki", Linv, mu).ravel()
    G1 = np.concatenate([G.reshape(d, K, d), np.zeros((d, K, 1))], axis=2).reshape(d, K * (d + 1))
    offset = np.concatenate([c, np.concatenate([-b, -np.ones((K, 1))], axis=1).ravel()])
    S = -0.5 * np.kron(np.eye(K), np.ones((d, 1)))
    return StackedTerms(np.ascontiguousarray(np.hstack([W, G1])), offset, S, W, c, G,
                        b.ravel().copy(), np.asarray(log_c, float).copy(), K, d)


def velocity_one(x: np.ndarray, t: StackedTerms) -> np.ndarray:
    """The velocity at one point ``x`` (d,), returned with shape (d,)."""
    K, d = t.n_components, t.n_dims
    y = x @ t.M
    y -= t.offset
    z = y[:K * d]
    z *= z
    lw = z @ t.S
    lw += t.log_c
    lw -= max(lw.tolist())
    np.exp(lw, out=lw)
    r = lw @ y[K * d:].reshape(K, d + 1)
    return r[:d] / r[d]


def velocity(X: np.ndarray, t: StackedTerms) -> np.ndarray:
    """The velocity at the rows of ``X`` (n, d), returned with shape (n, d)."""
    n, K, d = X.shape[0], t.n_components, t.n_dims
    if n == 1:
        return velocity_one(X[0], t)[None]
    out = np.empty((n, d))
    rows = max(256, BLOCK_ELEMENTS // (K * d))
    for s in range(0, n, rows):
        x = X[s:s + rows]
        m = x.shape[0]
        Z = x @ t.W
        Z -= t.c
        Z *= Z
        lw = Z.reshape(m, K, d).sum(axis=2)
        lw *= -0.5
        lw += t.log_c
        lw -= lw.max(axis=1, keepdims=True)
        np.exp(lw, out=lw)
        lw /= lw.sum(axis=1, keepdims=True)
        F = x @ t.G
        F += t.b
        F = F.reshape(m, K, d)
        F *= lw[:, :, None]
        F.sum(axis=1, out=out[s:s + rows])
    return out
