"""Accuracy measures: the paper's eq. 23, velocity RMSE, direction error, DTW, swept area, the
distance to a fixed or moving target (final distance, tracking error, settling time), and the
reproduction scores of second-order rollouts (DTW per point, self-crossings)."""

from __future__ import annotations

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from ..data.demos import Demos

EQ23_R = 0.6
EQ23_Q = 0.4
EQ23_EPS = 1e-20


def _pair(Xd_true, Xd_pred) -> tuple[np.ndarray, np.ndarray]:
    a = as_array("Xd_true", Xd_true, 2, "(n_samples, n_dims)")
    b = as_array("Xd_pred", Xd_pred, 2, "(n_samples, n_dims)")
    if a.shape != b.shape:
        raise InputError(f"Expected Xd_pred with shape {a.shape} like Xd_true, got {b.shape}")
    if a.shape[0] == 0:
        raise InputError("Expected at least one sample, got 0")
    return a, b


def eq23_pointwise(Xd_true, Xd_pred, r: float = EQ23_R, q: float = EQ23_Q,
                   eps: float = EQ23_EPS) -> np.ndarray:
    """Per-point error of eq. 23, with a square root per point (docs/design.md, accuracy).

    ``sqrt(r (1 - xd.xh / (|xd||xh| + eps))^2 + q |xd - xh|^2 / (|xd|^2 + eps))``

    Parameters
    ----------
    Xd_true, Xd_pred : array_like, shape (n_samples, n_dims)
    r, q : float
        The weights of the direction and the magnitude term.
    eps : float
        Guards the divisions.

    Returns
    -------
    e : ndarray, shape (n_samples,)
    """
    a, b = _pair(Xd_true, Xd_pred)
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    cos_term = 1.0 - np.sum(a * b, axis=1) / (na * nb + eps)
    mag_term = np.sum((a - b) ** 2, axis=1) / (na**2 + eps)
    return np.sqrt(r * cos_term**2 + q * mag_term)


def eq23(Xd_true, Xd_pred, r: float = EQ23_R, q: float = EQ23_Q, eps: float = EQ23_EPS) -> float:
    """Mean of :func:`eq23_pointwise` over the samples.

    Parameters
    ----------
    Xd_true, Xd_pred : array_like, shape (n_samples, n_dims)
    r, q : float
        The weights of the direction and the magnitude term.
    eps : float
        Guards the divisions.

    Examples
    --------
    >>> round(eq23([[1.0, 0.0]], [[0.0, 1.0]]), 10)  # sqrt(0.6 * 1 + 0.4 * 2)
    1.1832159566
    """
    return float(np.mean(eq23_pointwise(Xd_true, Xd_pred, r, q, eps)))


def velocity_rmse(Xd_true, Xd_pred) -> float:
    """Root mean squared velocity error ``sqrt(mean |xd - xh|^2)``."""
    a, b = _pair(Xd_true, Xd_pred)
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def direction_error(Xd_true, Xd_pred, eps: float = EQ23_EPS) -> float:
    """Mean ``|1 - cos|`` between demonstrated and predicted velocities.

    Parameters
    ----------
    Xd_true, Xd_pred : array_like, shape (n_samples, n_dims)
    eps : float
        Guards the division.
    """
    a, b = _pair(Xd_true, Xd_pred)
    cos = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) + eps)
    return float(np.mean(np.abs(1.0 - cos)))


def final_distance(trajectory, target) -> float:
    """Distance from a rollout's last point to the target's last position.

    Parameters
    ----------
    trajectory : array_like, shape (n_steps, n_dims)
    target : array_like, shape (n_dims,), or (n_steps, n_dims)
        A fixed target, or a moving target's path at the rollout's times
        (``RolloutResult.targets[i]``).
    """
    traj = as_array("trajectory", trajectory, 2, "(n_steps, n_dims)")
    return float(np.linalg.norm(traj[-1] - _target_path(target, traj)[-1]))


def _target_path(target, traj: np.ndarray) -> np.ndarray:
    """``target`` as one row per rollout step, shape (n_steps, n_dims)."""
    d = traj.shape[1]
    arr = np.asarray(target, float)
    if arr.ndim == 1:
        arr = as_array("target", arr, 1, f"({d},)")
        if arr.shape != (d,):
            raise InputError(f"Expected target with shape ({d},), got {arr.shape}")
        return np.broadcast_to(arr, traj.shape)
    arr = as_array("target", arr, 2, f"({traj.shape[0]}, {d})")
    if arr.shape != traj.shape:
        raise InputError(f"Expected a target path with shape {traj.shape} like the trajectory, "
                         f"got {arr.shape}")
    return arr


def tracking_error(trajectory, target) -> np.ndarray:
    """``|xi(t) - xi*(t)|`` at every step, shape (n_steps,), for a fixed or moving target.

    Parameters
    ----------
    trajectory : array_like, shape (n_steps, n_dims)
    target : array_like, shape (n_dims,) or (n_steps, n_dims)
    """
    traj = as_array("trajectory", trajectory, 2, "(n_steps, n_dims)")
    return np.linalg.norm(traj - _target_path(target, traj), axis=1)


def settling_time(times, trajectory, target, tol: float, after: float = 0.0) -> float:
    """First time ``>= after`` from which the rollout stays within ``tol`` of the target.

    ``after`` is when the target stopped moving (``RolloutResult.settle_time``): a rollout
    that passes a moving target on the way has not reached it.  ``inf`` if it never settles.

    Parameters
    ----------
    times : array_like, shape (n_steps,)
    trajectory : array_like, shape (n_steps, n_dims)
    target : array_like, shape (n_dims,) or (n_steps, n_dims)
    tol : float
    after : float
    """
    t = as_array("times", times, 1, "(n_steps,)")
    err = tracking_error(trajectory, target)
    if t.shape[0] != err.shape[0]:
        raise InputError(f"Expected times with shape ({err.shape[0]},) like the trajectory, got "
                         f"{t.shape}")
    outside = np.flatnonzero((err > tol) | (t < after))
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < t.size else float("inf")


def _curves(rollout, demo) -> tuple[np.ndarray, np.ndarray]:
    a = as_array("rollout", rollout, 2, "(n_steps, n_dims)")
    b = as_array("demo", demo, 2, "(n_steps, n_dims)")
    if a.shape[1] != b.shape[1]:
        raise InputError(f"Expected demo with {a.shape[1]} columns like the rollout, got {b.shape}")
    return a, b


def dtw_distance(rollout, demo) -> float:
    """Classic dynamic time warping distance (Euclidean point cost, not normalised).

    The recurrence ``D[i, j] = c[i, j] + min(D[i-1, j], D[i, j-1], D[i-1, j-1])`` swept along
    anti-diagonals, whose cells do not depend on each other: the same value as
    ``similaritymeasures.dtw`` (a Python double loop) at ~1/500 of its time for 500 x 3000
    points, which the held-out benchmark needs.

    Parameters
    ----------
    rollout : array_like, shape (n_steps, n_dims)
    demo : array_like, shape (m_steps, n_dims)
    """
    from scipy.spatial.distance import cdist

    a, b = _curves(rollout, demo)
    c = cdist(a, b)
    n, m = c.shape
    before2 = np.full(n + 1, np.inf)  # diagonal k - 2, row i at index i + 1
    before1 = np.full(n + 1, np.inf)
    before1[1] = c[0, 0]
    for k in range(1, n + m - 1):
        i = np.arange(max(0, k - m + 1), min(n - 1, k) + 1)
        best = np.minimum(np.minimum(before1[i], before1[i + 1]), before2[i])
        current = np.full(n + 1, np.inf)
        current[i + 1] = c[i, k - i] + best
        before2, before1 = before1, current
    return float(before1[n])


def swept_error_area(rollout, demo) -> float:
    """Area between a planar rollout and a demo (``similaritymeasures.area_between_two_curves``).

    Only defined for ``n_dims == 2``.
    """
    import similaritymeasures

    a, b = _curves(rollout, demo)
    if a.shape[1] != 2:
        raise InputError(f"Expected planar curves (n_steps, 2) for the swept area, got {a.shape}")
    return float(similaritymeasures.area_between_two_curves(a, b))


# ------------------------------------------------------------------------ loop test
def self_crossings(path) -> int:
    """Number of self-intersections of a planar polyline (non-adjacent segments that cross).

    Parameters
    ----------
    path : array_like, shape (n_points, 2)
    """
    P = as_array("path", path, 2, "(n_points, 2)")
    if P.shape[1] != 2:
        raise InputError(f"Expected a planar path (n_points, 2), got {P.shape}")
    a, b = P[:-1], P[1:]
    keep = np.linalg.norm(b - a, axis=1) > 0
    a, b = a[keep], b[keep]
    n = a.shape[0]
    if n < 3:
        return 0

    def orient(p, q, r):
        return np.sign((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                       - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))

    A1, B1, A2, B2 = a[:, None], b[:, None], a[None], b[None]
    cross = ((orient(A1, B1, A2) * orient(A1, B1, B2) < 0)
             & (orient(A2, B2, A1) * orient(A2, B2, B1) < 0))
    i, j = np.triu_indices(n, k=2)
    return int(np.count_nonzero(cross[i, j]))


def at_demo_times(path: np.ndarray, times: np.ndarray, demo_times: np.ndarray) -> np.ndarray:
    """A rollout read at a demo's times (from its first), held at its end once it stopped.

    Parameters
    ----------
    path : ndarray, shape (n_steps, d)
    times : ndarray, shape (n_steps,)
        The rollout's times, from 0.
    demo_times : ndarray, shape (n_samples,)

    Returns
    -------
    ndarray, shape (n_samples, d)
    """
    t = demo_times - demo_times[0]
    return np.column_stack([np.interp(t, times, path[:, j]) for j in range(path.shape[1])])


def reproduction_scores(paths, times, demos: Demos) -> dict:
    """How well position rollouts reproduce position demos, one rollout per demo.

    Parameters
    ----------
    paths : list of ndarray, each (n_steps_i, d)
        Rollout positions (:func:`~seds_casadi.data.states.positions` of a second-order rollout).
    times : list of ndarray, each (n_steps_i,)
    demos : Demos
        The position demos (``d`` dimensions), rollout ``i`` started at demo ``i``'s start.

    Returns
    -------
    dict
        ``dtw_per_point``: mean over the demos of the DTW distance
        (:func:`seds_casadi.verification.measures.dtw_distance`) between the rollout read at the demo's times
        and the demo, divided by the demo's number of points (data units); ``dtw_max``;
        ``loops``: rollouts whose path crosses itself (:func:`self_crossings`, planar only);
        ``final_distance``: the largest distance of a rollout's end to the target.
    """
    dtw, loops, final = [], 0, 0.0
    for path, t, demo in zip(paths, times, demos.demos, strict=True):
        dtw.append(dtw_distance(at_demo_times(path, t, demo.times), demo.positions) / len(demo.times))
        loops += path.shape[1] == 2 and self_crossings(path) > 0
        final = max(final, final_distance(path, demos.target[:path.shape[1]]))
    return {"dtw_per_point": float(np.mean(dtw)), "dtw_max": float(np.max(dtw)),
            "loops": int(loops), "final_distance": final}
