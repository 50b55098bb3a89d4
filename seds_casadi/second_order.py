"""Second-order SEDS (paper Section V.C, eq. 24-25): the state ``xi = [x; v]``, the data ``[v; a]``.

A second-order motion ``a = g(x, v)`` is learned as a first-order SEDS on the ``2 d``
dimensional state ``xi = [x; v]`` with target ``[x*; 0]``, the paper's way: the whole field
``xidot = f(xi)`` is free, with no ``xdot = v`` constraint (imposing it makes the top-left
block of ``A_k + A_k^T`` zero, and condition (b) impossible).  The ``x``-rows of ``f`` only
approximate ``v``.  What is run is what is certified: rollouts integrate the learned ``2 d``
field from ``(x0, v0)``, positions are its first ``d`` coordinates, and the verification checks
that field in user units.

This module is the data and model layer around the first-order learner:

- :func:`state_demos` builds the state demos from position demos;
- :class:`BlockScaling` scales the position and the velocity block of the state by one scalar
  each before the fit (a linear change of coordinates) and maps the model back, its Lyapunov
  metric with it (``P_user = S^-1 P S^-1``), so the verification checks the field in user units;
- :func:`rollout_states` and :func:`positions` run a model from ``(x0, v0)`` and read positions;
- :func:`self_crossings` counts the self-intersections of a planar path (is there a loop?).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._checks import as_array
from .data import Demo, Demos
from .exceptions import InputError
from .model import GMM

ORDERS = (1, 2)
SCALINGS = ("blocks", "joint")
"""``"blocks"``: one scalar for ``x`` and one for ``v`` (default); ``"joint"``: the
first-order learner's one scalar for the whole state, as for any first-order state."""


def check_order(order, name: str = "order") -> int:
    """``order`` as 1 or 2, or :class:`InputError` (bools and floats are refused)."""
    if isinstance(order, (bool, np.bool_)) or not isinstance(order, (int, np.integer)) \
            or int(order) not in ORDERS:
        raise InputError(f"Expected {name} 1 (first-order motion) or 2 (second-order: state "
                         f"[x; v]), got {order!r}")
    return int(order)


def accelerations(demo: Demo) -> np.ndarray:
    """Finite differences (``numpy.gradient`` over the times) of a demo's velocities, (n_steps, d)."""
    return np.gradient(demo.velocities, demo.times, axis=0)


def state_demo(demo: Demo, acc: np.ndarray | None = None) -> Demo:
    """The demo with state ``[x; v]`` (n_steps, 2 d) and derivative ``[v; a]`` (n_steps, 2 d).

    ``acc`` (n_steps, d) defaults to :func:`accelerations`.
    """
    shape = str(demo.velocities.shape)
    acc = accelerations(demo) if acc is None else as_array("accelerations", acc, 2, shape)
    if acc.shape != demo.velocities.shape:
        raise InputError(f"Expected accelerations with shape {demo.velocities.shape}, got {acc.shape}")
    return Demo(np.hstack([demo.positions, demo.velocities]), np.hstack([demo.velocities, acc]),
                demo.times)


def is_state_demos(demos: Demos) -> bool:
    """Whether ``demos`` already holds second-order states (``meta["order"] == 2``)."""
    return demos.meta.get("order") == 2


def state_demos(demos: Demos, accs: list | None = None) -> Demos:
    """Second-order state demos: ``[x; v]`` and ``[v; a]`` per demo, target ``[x*; 0]``.

    Parameters
    ----------
    demos : Demos
        Position demos (d dimensions) with their velocities.
    accs : list of ndarray, each (n_steps_i, d), optional
        Accelerations per demo; default finite differences of the velocities.

    Returns
    -------
    Demos
        ``n_dims = 2 d``; ``meta`` gains ``order = 2`` and ``position_dims = d``.
    """
    if is_state_demos(demos):
        raise InputError("Expected position demos, got demos that already hold [x; v] states")
    accs = [None] * len(demos.demos) if accs is None else list(accs)
    out = tuple(state_demo(demo, acc) for demo, acc in zip(demos.demos, accs, strict=True))
    target = np.concatenate([demos.target, np.zeros(demos.n_dims)])
    return Demos(out, target, demos.name, dict(demos.meta, order=2, position_dims=demos.n_dims))


def split_state(X, d: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(x, v)`` of states ``X`` (n, 2 d): the first and the last ``d`` columns."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if X.shape[1] % 2:
        raise InputError(f"Expected second-order states with an even number of columns, got {X.shape}")
    d = X.shape[1] // 2 if d is None else d
    return X[:, :d], X[:, d:]


def positions(trajectory) -> np.ndarray:
    """The positions (first half of the columns) of a state trajectory (n_steps, 2 d)."""
    return split_state(trajectory)[0]


def state_target(attractor, d2: int) -> np.ndarray:
    """The ``2 d`` target from a position target ``(d,)`` or a state target ``(2 d,)``, ``v* = 0``."""
    a = as_array("attractor", attractor, 1, f"({d2 // 2},) or ({d2},)")
    if a.shape == (d2 // 2,):
        return np.concatenate([a, np.zeros(d2 // 2)])
    if a.shape != (d2,) or np.any(a[d2 // 2:] != 0):
        raise InputError(f"Expected the attractor as a position ({d2 // 2},) or a state ({d2},) with "
                         f"zero velocity part, got {np.array2string(a, precision=4)}")
    return a


# ------------------------------------------------------------------------ scaling
@dataclass(frozen=True)
class BlockScaling:
    """``z = S^-1 (xi - xi*)`` with ``S = diag(s_x I_d, s_v I_d)``: one scalar per block.

    The first-order learner scales its whole state by one scalar (docs/theory.md 1), which
    keeps ``x`` and ``v`` in their user ratio; for a loop ``|v| ~ omega |x|`` makes ``A_k``
    far from skew in those units and ``P = I`` then forces heavy damping.  A per-block
    scaling is a linear change of coordinates: a model certified in ``z`` with ``P`` is
    certified in user units with ``P_user = S^-1 P S^-1`` (normalised), at the same margin
    (``V`` is the same function).

    Parameters
    ----------
    center : ndarray, shape (2 d,)
        The target ``[x*; 0]``.
    scale : ndarray, shape (2 d,)
        ``s_x`` repeated ``d`` times, then ``s_v`` repeated ``d`` times.
    """

    center: np.ndarray
    scale: np.ndarray

    @classmethod
    def from_data(cls, X: np.ndarray, attractor: np.ndarray) -> BlockScaling:
        """``s_x`` = RMS per-axis distance of ``x`` to ``x*``, ``s_v`` = RMS per-axis speed."""
        x, v = split_state(X - attractor)
        d = x.shape[1]
        s_x, s_v = (float(np.sqrt(np.mean(np.sum(y**2, axis=1)) / d)) for y in (x, v))
        s = np.concatenate([np.full(d, s_x if s_x > 0 else 1.0), np.full(d, s_v if s_v > 0 else 1.0)])
        return cls(np.asarray(attractor, float).copy(), s)

    @classmethod
    def identity(cls, attractor: np.ndarray) -> BlockScaling:
        """No scaling (the target moved to the origin only): ``"joint"``."""
        a = np.asarray(attractor, float)
        return cls(a.copy(), np.ones_like(a))

    def data(self, X: np.ndarray, Xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scaled states and derivatives, each (n, 2 d)."""
        return (X - self.center) / self.scale, Xd / self.scale

    def target(self) -> np.ndarray:
        """The target in scaled units: the origin."""
        return np.zeros_like(self.center)

    def metric_to_scaled(self, P: np.ndarray) -> np.ndarray:
        """A user-unit metric ``P`` as the scaled one, ``S P S`` (normalised, ``trace = 2 d``)."""
        from .stability import normalize_metric

        return normalize_metric(P * np.outer(self.scale, self.scale))

    def model_to_scaled(self, model: GMM) -> GMM:
        """A user-unit model in the fit's coordinates (the inverse of :meth:`model_to_user`),
        with ``P = S P_user S``; e.g. a warm start's initial model."""
        D = model.n_dims
        s = 1.0 / np.concatenate([self.scale, self.scale])
        means = model.means.copy()
        means[:, :D] -= self.center
        cov = model.covariances * np.outer(s, s)[None]
        cov = 0.5 * (cov + np.transpose(cov, (0, 2, 1)))
        P = None if model.lyapunov is None else self.metric_to_scaled(model.lyapunov)
        return GMM(model.priors, means * s, cov, (model.attractor - self.center) / self.scale,
                   dict(model.meta), P)

    def model_to_user(self, model: GMM) -> GMM:
        """A model fitted on :meth:`data` in user units, with ``P_user = S^-1 P S^-1``."""
        from .stability import normalize_metric

        D = model.n_dims
        s = np.concatenate([self.scale, self.scale])
        means = model.means * s
        means[:, :D] += self.center
        cov = model.covariances * np.outer(s, s)[None]
        cov = 0.5 * (cov + np.transpose(cov, (0, 2, 1)))
        P = normalize_metric(model.metric / np.outer(self.scale, self.scale))
        user = GMM(model.priors, means, cov, model.attractor * self.scale + self.center,
                   dict(model.meta), P)
        # Re-impose (a), b_k = -A_k xi*, with A_k as the stored covariances define it.
        A, _ = user.linear_systems()
        means[:, D:] = np.einsum("kij,kj->ki", A, means[:, :D] - user.attractor)
        return GMM(user.priors, means, user.covariances, user.attractor, user.meta, user.lyapunov)


# ------------------------------------------------------------------------ fitting
def state_inputs(X, Xd=None, attractor=None):
    """The estimator's inputs for order 2 as state arrays.

    ``X`` is position demos (their states are built, accelerations by finite differences
    of the velocities), state demos (from ``preprocess(motion_order=2)``), or pooled states
    ``(n, 2 d)`` with their derivatives ``Xd = [v; a]``.

    Returns
    -------
    X, Xd : ndarray, shape (n_samples, 2 d), or Xd None (the caller reports it)
    attractor : ndarray, shape (2 d,), or None
    demos : Demos or None
        The state demos, when demos were given.
    """
    if isinstance(X, Demos):
        if Xd is not None:
            raise InputError("Expected Xd=None when X is a Demos container")
        demos = X if is_state_demos(X) else state_demos(X)
        target = demos.target if attractor is None else state_target(attractor, demos.n_dims)
        return demos.X, demos.Xd, target, demos
    X = as_array("X", X, 2, "(n_samples, 2 d)")
    if X.shape[1] % 2:
        raise InputError(f"Expected second-order states [x; v] with shape (n_samples, 2 d), got "
                         f"{X.shape} (an odd number of columns)")
    target = None if attractor is None else state_target(attractor, X.shape[1])
    return X, Xd, target, None


def fit_states(X, Xd, attractor, *, scaling: str = "blocks", lyapunov="identity", **fit_options):
    """A second-order SEDS: a first-order SEDS on the states, in :class:`BlockScaling` units.

    Parameters
    ----------
    X, Xd : ndarray, shape (n_samples, 2 d)
        States ``[x; v]`` and derivatives ``[v; a]``.
    attractor : ndarray, shape (2 d,)
    scaling : {"blocks", "joint"}
        ``"joint"`` fits in user units (the learner's own single scalar only).
    lyapunov : {"identity", "learned"} or array_like, shape (2 d, 2 d)
        In the fit's scaled coordinates; a matrix is given in user units.
    **fit_options
        Passed to :func:`seds_casadi.selection.fit_seds` (``n_components``, ``objective``...).

    Returns
    -------
    FitOutcome
        ``result.model`` in user units with ``order = 2`` and its metric mapped back; the
        solver's own figures (``lambda_max``, minors) are in the fit's coordinates.
    """
    import dataclasses

    from .selection import fit_seds

    if scaling not in SCALINGS:
        raise InputError(f"Expected scaling in {SCALINGS}, got {scaling!r}")
    sc = BlockScaling.from_data(X, attractor) if scaling == "blocks" else BlockScaling.identity(attractor)
    if not isinstance(lyapunov, str):
        from .stability import check_metric

        lyapunov = sc.metric_to_scaled(check_metric(lyapunov, X.shape[1], "lyapunov"))
    Xs, Xds = sc.data(X, Xd)
    outcome = fit_seds(Xs, Xds, sc.target(), lyapunov=lyapunov, **fit_options)
    user = dataclasses.replace(sc.model_to_user(outcome.result.model), order=2)
    user = dataclasses.replace(user, meta=dict(user.meta, order=2, state_scaling=scaling,
                                               state_scale=sc.scale.tolist()))
    outcome.result = dataclasses.replace(outcome.result, model=user)
    return outcome


# ------------------------------------------------------------------------ rollouts
def rollout_states(model, x0, v0=None, **rollout_options):
    """Rollouts of the learned ``2 d`` field from ``(x0, v0)``.

    Parameters
    ----------
    model : GMM
        A second-order model (``n_dims = 2 d``).
    x0 : array_like, shape (n_starts, d)
    v0 : array_like, shape (n_starts, d), optional
        Default zero (starting at rest).
    **rollout_options
        Passed to :func:`seds_casadi.simulate.rollout` (``dt``, ``max_time``, ...).

    Returns
    -------
    RolloutResult
        State trajectories (n_steps_i, 2 d); :func:`positions` reads their positions.
    """
    from .simulate import rollout

    if model.n_dims % 2:
        raise InputError(f"Expected a second-order model (even state dimension), got n_dims = "
                         f"{model.n_dims}")
    d = model.n_dims // 2
    x0 = as_array("x0", x0, 2, f"(n_starts, {d})")
    v0 = np.zeros_like(x0) if v0 is None else as_array("v0", v0, 2, f"(n_starts, {d})")
    if x0.shape[1] != d or v0.shape != x0.shape:
        raise InputError(f"Expected x0 and v0 with shape (n_starts, {d}), got {x0.shape}, {v0.shape}")
    return rollout(model, np.hstack([x0, v0]), attractor=model.attractor, **rollout_options)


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


def reproduction_scores(paths, times, demos: Demos) -> dict:
    """How well position rollouts reproduce position demos, one rollout per demo.

    Parameters
    ----------
    paths : list of ndarray, each (n_steps_i, d)
        Rollout positions (:func:`positions` of a second-order rollout).
    times : list of ndarray, each (n_steps_i,)
    demos : Demos
        The position demos (``d`` dimensions), rollout ``i`` started at demo ``i``'s start.

    Returns
    -------
    dict
        ``dtw_per_point``: mean over the demos of the DTW distance
        (:func:`seds_casadi.metrics.dtw_distance`) between the rollout read at the demo's times
        and the demo, divided by the demo's number of points (data units); ``dtw_max``;
        ``loops``: rollouts whose path crosses itself (:func:`self_crossings`, planar only);
        ``final_distance``: the largest distance of a rollout's end to the target.
    """
    from .metrics import dtw_distance

    dtw, loops, final = [], 0, 0.0
    for path, t, demo in zip(paths, times, demos.demos, strict=True):
        rep = np.column_stack([np.interp(demo.times - demo.times[0], t, path[:, j])
                               for j in range(path.shape[1])])
        dtw.append(dtw_distance(rep, demo.positions) / len(demo.times))
        loops += path.shape[1] == 2 and self_crossings(path) > 0
        final = max(final, float(np.linalg.norm(path[-1] - demos.target[:path.shape[1]])))
    return {"dtw_per_point": float(np.mean(dtw)), "dtw_max": float(np.max(dtw)),
            "loops": int(loops), "final_distance": final}
