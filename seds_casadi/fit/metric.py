"""The learned Lyapunov metric: ``P`` from the data before a fit, and how ``P`` enters a fit.

- :func:`metric_from_data` chooses the ``P`` that lets a certified model follow the most
  demonstration samples: a certified model has ``e^T P f(xi) < 0`` everywhere, so samples
  with ``e^T P xidot > 0`` (``e = xi - xi*``) cannot be followed.  It minimises a smooth
  surrogate of their fraction, keeping ``trace P = d`` and ``cond P <= METRIC_COND_BOUND``.
- :func:`plan_metric` turns the user's ``lyapunov`` into a :class:`MetricPlan`: the NLP's role
  of ``P`` and the start metrics of each EM seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.params import check
from ..data.demos import check_samples
from ..model.linalg import lower_from_vec, np_zeros, ntri, tril_index
from ..model.lyapunov import check_metric, condition_number, fraction_away, metric_floor, normalize_metric
from .config import CONSTRAINTS

SURROGATE_SHARPNESS = 10.0
"""``beta`` of the surrogate ``softplus(beta c) / beta`` of the step ``[c > 0]``, where ``c`` is
the cosine of ``e`` and ``xidot`` in the ``P`` inner product: sharp enough that a sample at
``c = 0.3`` costs 20 times one at ``c = -0.3``, smooth enough for a quasi-Newton method."""
N_RANDOM_STARTS = 8
MIN_RELATIVE_NORM = 1e-6  # samples with |e| or |xidot| below this * their RMS carry no direction


def _metric_of(v: np.ndarray, d: int) -> np.ndarray:
    """``P = tau I + (d - d tau) L L^T / |L|_F^2``: normalised with ``cond P <= bound``."""
    L = lower_from_vec(v, d, np_zeros)
    G = L @ L.T
    tau = metric_floor(d)
    return tau * np.eye(d) + (d - d * tau) * G / max(np.trace(G), 1e-300)


def _vec_of(P: np.ndarray) -> np.ndarray:
    d = P.shape[0]
    tau = metric_floor(d)
    w, V = np.linalg.eigh(normalize_metric(P) - tau * np.eye(d))
    L = np.linalg.cholesky((V * np.maximum(w, 1e-9)) @ V.T)
    return np.array([L[i, j] for i, j in tril_index(d)])


def surrogate(P: np.ndarray, E: np.ndarray, F: np.ndarray, sharpness: float = SURROGATE_SHARPNESS) -> float:
    """Mean ``softplus(beta c_t) / beta`` with ``c_t = e^T P xd / (|e|_P |xd|_P)``.

    Parameters
    ----------
    P : ndarray, shape (d, d)
    E, F : ndarray, shape (n, d)
        Unit directions of ``e`` and of ``xidot``.
    sharpness : float
        ``beta``.
    """
    EP, FP = E @ P, F @ P
    c = np.einsum("ni,ni->n", EP, F) / np.sqrt(np.einsum("ni,ni->n", EP, E)
                                                * np.einsum("ni,ni->n", FP, F))
    return float(np.mean(np.logaddexp(0.0, sharpness * c)) / sharpness)


def metric_from_data(X, Xd, attractor, *, seed: int = 0) -> np.ndarray:
    """The metric ``P`` (normalised, ``trace P = d``) with the fewest samples moving away.

    Minimises :func:`surrogate` from ``P = I`` and ``N_RANDOM_STARTS`` random metrics
    (L-BFGS over a Cholesky factor), then keeps, among the results and ``I``, the one with the
    lowest fraction of samples with ``e^T P xidot > 0`` (ties: the lower surrogate).

    Parameters
    ----------
    X, Xd : array_like, shape (n_samples, n_dims)
    attractor : array_like, shape (n_dims,)
    seed : int
        Seed of the random starts.

    Returns
    -------
    P : ndarray, shape (n_dims, n_dims)
    """
    from scipy.optimize import minimize

    X, Xd, attractor = check_samples(X, Xd, attractor)
    d = X.shape[1]
    E = X - attractor
    ne, nf = np.linalg.norm(E, axis=1), np.linalg.norm(Xd, axis=1)
    keep = (ne > MIN_RELATIVE_NORM * np.sqrt(np.mean(ne**2))) & \
        (nf > MIN_RELATIVE_NORM * np.sqrt(np.mean(nf**2)))
    eye = np.eye(d)
    if d == 1 or keep.sum() < 2:
        return eye
    E, F = E[keep] / ne[keep, None], Xd[keep] / nf[keep, None]
    rng = np.random.default_rng(seed)
    starts = [_vec_of(eye)] + [rng.standard_normal(ntri(d)) for _ in range(N_RANDOM_STARTS)]
    candidates = [eye]
    for v0 in starts:
        res = minimize(lambda v: surrogate(_metric_of(v, d), E, F), v0, method="L-BFGS-B")
        candidates.append(_metric_of(res.x, d))
    scored = [(fraction_away(E, F, P), surrogate(P, E, F), i) for i, P in enumerate(candidates)]
    return candidates[min(scored)[2]]


@dataclass(frozen=True)
class MetricPlan:
    """How the Lyapunov metric ``P`` enters a fit.

    Attributes
    ----------
    choice : {"identity", "learned", "given"}
        The user's ``lyapunov``.
    p_role : {"identity", "fixed", "joint"}
        How ``P`` enters the NLP (:data:`~seds_casadi.nlp.layout.P_ROLES`).
    starts : tuple of (str, ndarray)
        Per EM seed, the start metrics: ``("identity", I)``, ``("data", P)`` or ``("given", P)``.
    data_metric : ndarray or None
        The data's metric when learned.
    """

    choice: str
    p_role: str
    starts: tuple
    data_metric: np.ndarray | None = None

    def to_dict(self, X=None, Xd=None, attractor=None) -> dict:
        """For solve.json: the choice, the NLP's role of ``P``, the starts and, when learned, how
        many samples move away from the target with ``P = I`` and with the data's ``P``.

        Parameters
        ----------
        X, Xd : ndarray, shape (n_samples, n_dims), optional
            With them, the fractions of samples moving away.
        attractor : ndarray, shape (n_dims,), optional
        """
        out = {"choice": self.choice, "p_role": self.p_role, "starts": [s[0] for s in self.starts],
               "data_metric": None if self.data_metric is None else self.data_metric.tolist()}
        if self.data_metric is not None and X is not None:
            E = np.asarray(X) - attractor
            out["data_metric_condition"] = condition_number(self.data_metric)
            out["fraction_away_identity"] = fraction_away(E, np.asarray(Xd), np.eye(E.shape[1]))
            out["fraction_away_data_metric"] = fraction_away(E, np.asarray(Xd), self.data_metric)
        return out


def identity_plan(d: int) -> MetricPlan:
    """The paper's ``P = I``: no ``P`` in the NLP, one start per seed."""
    return MetricPlan("identity", "identity", (("identity", np.eye(d)),))


def plan_metric(lyapunov, lyapunov_solve: str, X, Xd, attractor, seed: int = 0) -> MetricPlan:
    """The :class:`MetricPlan` for ``lyapunov`` = ``"identity"``, ``"learned"`` or a matrix.

    A learned ``P`` starts each seed twice, from the data's metric (:func:`metric_from_data`)
    and from ``P = I``; ``lyapunov_solve`` says whether it is then learned jointly with the
    model or held at its start.  Options are those of :class:`~seds_casadi.fit.config.FitConfig`.

    Parameters
    ----------
    lyapunov : {"identity", "learned"} or array_like
    lyapunov_solve : {"joint", "two-stage"}
    X, Xd : ndarray, shape (n_samples, n_dims)
    attractor : ndarray, shape (n_dims,)
    seed : int
        Seed of :func:`metric_from_data`.
    """
    check("lyapunov", lyapunov, CONSTRAINTS["lyapunov"])
    check("lyapunov_solve", lyapunov_solve, CONSTRAINTS["lyapunov_solve"])
    d = np.asarray(X).shape[1]
    if isinstance(lyapunov, str) and lyapunov in ("identity", "auto"):  # "auto" unvalidated: I
        return identity_plan(d)
    if isinstance(lyapunov, str):
        P = metric_from_data(X, Xd, attractor, seed=seed)
        role = "joint" if lyapunov_solve == "joint" else "fixed"
        return MetricPlan("learned", role, (("data", P), ("identity", np.eye(d))), P)
    P = normalize_metric(check_metric(lyapunov, d, "lyapunov"))
    return MetricPlan("given", "fixed", (("given", P),))
