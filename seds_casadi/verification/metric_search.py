"""A Lyapunov metric ``P`` for a given model: :func:`search_metric` looks for a ``P`` that certifies
given ``A_k`` (condition (b) of :mod:`seds_casadi.model.lyapunov`), maximising the worst
per-component rate over ``P``, and :func:`verify_with_search` verifies a model with it
(``seds-casadi verify --lyapunov search``).

It keeps ``trace P = d`` and ``cond P <= METRIC_COND_BOUND``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from ..model.encodings import metric_from_vec, metric_to_vec, metric_trace, minors_constraints
from ..model.linalg import np_zeros, ntri
from ..model.lyapunov import METRIC_COND_BOUND, condition_number, metric_floor, normalize_metric, rate_bounds
from .certificate import certificate, data_box, extent_radius
from .verify import verify


@dataclass
class MetricSearch:
    """Outcome of :func:`search_metric`.

    Attributes
    ----------
    P : ndarray, shape (d, d)
        The best metric found (normalised; the identity if no start did better).
    worst_rate : float
        ``max_k lambda_max(P A_k + A_k^T P, P)`` at ``P``; certifying needs ``<= -margin``.
    found : bool
        ``worst_rate <= -margin``: ``P`` meets condition (b) by this module's own check
        (the full verification must still confirm it).
    condition_number : float
    identity_rate : float
        The same worst rate at ``P = I``.
    """

    P: np.ndarray
    worst_rate: float
    found: bool
    condition_number: float
    identity_rate: float


def _lyapunov_start(A: np.ndarray) -> np.ndarray | None:
    """Sum of the solutions of ``A_k^T X + X A_k = -I`` over Hurwitz ``A_k``: a natural start."""
    from scipy.linalg import solve_continuous_lyapunov

    d = A.shape[1]
    total = np.zeros((d, d))
    for Ak in A:
        if np.linalg.eigvals(Ak).real.max() >= 0:
            continue
        X = solve_continuous_lyapunov(Ak.T, -np.eye(d))
        X = 0.5 * (X + X.T)
        if np.linalg.eigvalsh(X)[0] > 0:
            total += normalize_metric(X)
    return normalize_metric(total) if np.trace(total) > 0 else None


def search_metric(A, margin: float = 0.0) -> MetricSearch:
    """Search for ``P`` maximising the worst per-component rate ``-max_k lambda_k(P)``.

    A small NLP (CasADi, Ipopt) in ``(L, t)``: maximise ``t`` subject to the leading minors of
    ``-(P A_k + A_k^T P) - t P`` being ``>= 0`` for every ``k``, with ``P = tau I + L L^T`` and
    ``trace P = d``.  Started from ``I``, from the Lyapunov-equation metric and from each
    component's own Lyapunov metric; the best start is kept.  A local search: "not found"
    proves nothing about existence.

    Parameters
    ----------
    A : array_like, shape (n_components, d, d)
    margin : float
        The rate required for ``found``.

    Returns
    -------
    MetricSearch
    """
    import casadi as ca

    A = as_array("A", A, 3, "(n_components, d, d)")
    K, d = A.shape[0], A.shape[1]
    if A.shape[2] != d:
        raise InputError(f"Expected A with shape (n_components, d, d), got {A.shape}")
    identity_rate = float(rate_bounds(A, np.eye(d))[0].max())
    v = ca.SX.sym("v", ntri(d))
    t = ca.SX.sym("t")
    P = metric_from_vec(v, d, ca.SX.zeros)
    scale = max(float(np.abs(A).max()), 1e-300)  # rates in units of |A| for Ipopt's tolerances
    cons = []
    for k in range(K):
        cons += minors_constraints(ca.DM(A[k] / scale), P, t, d)
    trace_target = d * (1 - metric_floor(d))
    g = ca.vertcat(*cons, metric_trace(v))
    lbg = np.concatenate([np.zeros(len(cons)), [trace_target]])
    ubg = np.concatenate([np.full(len(cons), np.inf), [trace_target]])
    solver = ca.nlpsol("metric_search", "ipopt", {"x": ca.vertcat(v, t), "f": -t, "g": g},
                       {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes",
                                                       "max_iter": 300, "tol": 1e-10}})
    starts = [np.eye(d)]
    lyap = _lyapunov_start(A)
    if lyap is not None:
        starts.append(lyap)
    starts += [P0 for P0 in (_lyapunov_start(A[k:k + 1]) for k in range(K)) if P0 is not None]
    best_P, best_rate = np.eye(d), identity_rate
    for P0 in starts:
        P0 = normalize_metric(P0)
        if condition_number(P0) > METRIC_COND_BOUND:
            continue
        t0 = -float(rate_bounds(A / scale, P0)[0].max()) - 1e-6
        res = solver(x0=np.concatenate([metric_to_vec(P0), [t0]]), lbg=lbg, ubg=ubg)
        vv = np.asarray(res["x"]).ravel()[:-1]
        Pn = metric_from_vec(vv, d, np_zeros)
        try:
            Pn = normalize_metric(0.5 * (Pn + Pn.T))
            np.linalg.cholesky(Pn)
        except np.linalg.LinAlgError:
            continue
        for cand in (Pn, P0):  # the start itself may already be the better one
            rate = float(rate_bounds(A, cand)[0].max())
            if rate < best_rate:
                best_P, best_rate = cand, rate
    return MetricSearch(best_P, best_rate, bool(best_rate <= -margin and best_rate < 0),
                        condition_number(best_P), identity_rate)


def verify_with_search(model, demos=None, margin: float = 0.0, **verify_options):
    """Verify ``model``; if it meets (a) but its own ``P`` fails (b), search for a ``P`` first.

    A model that fails condition (a) cannot be certified by any quadratic ``V`` centred at
    ``xi*`` (``Vdot`` at ``xi*`` is then not zero for every ``h``), so no search is made.  A
    ``P`` found counts only through the full verification run with it.

    Parameters
    ----------
    demos : Demos, optional
    margin : float
        Required rate (1/time).
    **verify_options
        Passed to :func:`~seds_casadi.verification.verify.verify`.

    Returns
    -------
    report : VerificationReport
        Of the model with the ``P`` found, or of the model as given.
    search : dict
        ``outcome`` (``"not needed"``, ``"condition (a) fails"``, ``"found"``, ``"not found"``),
        a ``message``, and the search's numbers.
    model : GMM
        The model the report is about.
    """
    lo, hi = data_box(model, demos, model.attractor)
    checks, _ = certificate(model, model.attractor, float(margin), extent_radius(lo, hi, model.attractor))
    a_ok = all(c.passed for c in checks if c.name.startswith("theorem1_a"))
    b_ok = all(c.passed for c in checks if c.name.startswith("theorem1_b"))
    if not a_ok:
        msg = ("condition (a) fails (b_k != -A_k xi*): no quadratic Lyapunov function centred at "
               "xi* can certify this model, so no metric was searched")
        return verify(model, demos, margin=margin, **verify_options), \
            {"outcome": "condition (a) fails", "message": msg}, model
    if b_ok:
        return verify(model, demos, margin=margin, **verify_options), \
            {"outcome": "not needed", "message": "the model's own metric meets condition (b)"}, model
    A, _ = model.linear_systems()
    found = search_metric(A, margin)
    info = {"worst_rate": found.worst_rate, "identity_rate": found.identity_rate,
            "condition_number": found.condition_number,
            "P": found.P.tolist()}
    if not found.found:
        msg = (f"no certifying metric found by a local search (best worst rate {found.worst_rate:.4g}, "
               f"needed <= {-margin:g}); this does not prove that none exists")
        return verify(model, demos, margin=margin, **verify_options), \
            dict(info, outcome="not found", message=msg), model
    candidate = dataclasses.replace(model, metric=found.P)
    report = verify(candidate, demos, margin=margin, **verify_options)
    msg = (f"found P (cond {found.condition_number:.3g}, worst rate {found.worst_rate:.4g}); the full "
           "verification with it " + ("certifies the model" if report.certified else "does NOT certify it"))
    return report, dict(info, outcome="found", message=msg, certified_with_P=report.certified), candidate
