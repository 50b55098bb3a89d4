"""The scaling of one data set for its NLP: positions and velocities by one scalar each."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.gmm import GMM


@dataclass(frozen=True)
class Scaling:
    """Positions ``(x - center) / pos``, velocities ``xd / vel``: one scalar each.

    One scalar per quantity keeps the eigenvalues of ``A + A^T`` proportional
    (``A_scaled = (pos / vel) A``), so a certificate in scaled units is one in user units.
    The Lyapunov metric is unchanged: ``V_s = e^T P e / pos^2``, and ``P`` is stored
    normalised (``trace P = d``), so ``P`` in user units is ``P`` in scaled units.
    """

    center: np.ndarray
    pos: float
    vel: float

    @classmethod
    def from_data(cls, X: np.ndarray, Xd: np.ndarray, attractor: np.ndarray) -> Scaling:
        """RMS per-axis distance to the attractor and RMS per-axis speed."""
        d = X.shape[1]
        pos = float(np.sqrt(np.mean(np.sum((X - attractor) ** 2, axis=1)) / d))
        vel = float(np.sqrt(np.mean(np.sum(Xd**2, axis=1)) / d))
        return cls(np.asarray(attractor, float).copy(), pos if pos > 0 else 1.0,
                   vel if vel > 0 else 1.0)

    @property
    def rate(self) -> float:
        """Factor taking a rate (1/time) from user to scaled units: ``pos / vel``."""
        return self.pos / self.vel

    def data(self, X: np.ndarray, Xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return (X - self.center) / self.pos, Xd / self.vel

    def _diag(self, d: int, inverse: bool) -> np.ndarray:
        s = np.concatenate([np.full(d, self.pos), np.full(d, self.vel)])
        return 1.0 / s if inverse else s

    def model_to_scaled(self, model: GMM) -> GMM:
        d = model.n_dims
        s = self._diag(d, inverse=True)
        means = model.means.copy()
        means[:, :d] -= self.center
        return GMM(model.priors, means * s, model.covariances * np.outer(s, s)[None],
                   (model.attractor - self.center) / self.pos, dict(model.meta), model.metric)

    def model_to_user(self, model: GMM) -> GMM:
        d = model.n_dims
        s = self._diag(d, inverse=False)
        means = model.means * s
        means[:, :d] += self.center
        cov = model.covariances * np.outer(s, s)[None]
        cov = 0.5 * (cov + np.transpose(cov, (0, 2, 1)))
        user = GMM(model.priors, means, cov, model.attractor * self.pos + self.center,
                   dict(model.meta), model.metric)
        # Re-impose (a) with A_k as the stored covariances define it: rescaling and the
        # recomputation A = Sigma_xd,x Sigma_x^-1 round off by ~cond(Sigma_x) eps otherwise.
        A, _ = user.linear_systems()
        means[:, d:] = np.einsum("kij,kj->ki", A, means[:, :d] - user.attractor)
        return GMM(user.priors, means, user.covariances, user.attractor, user.meta, user.metric)
