"""Rollouts of a velocity field from many starts.

``rollout`` integrates ``xidot = f(xi)`` from a batch of starts until each one
is within ``tol`` of the attractor, leaves a large ball (divergence) or runs out
of time.  Two integrators: explicit Euler, vectorised across starts (the
reference), and ``scipy.integrate.solve_ivp`` per start (``BDF`` by default,
implicit, for stiff models).

Hooks for later work: ``attractor`` may be a callable ``t -> (d,)`` (a moving
target; the field is translated with it) and ``perturbation`` a callable
``(t, X) -> (n, d)`` added to the velocity.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._checks import as_array
from .exceptions import InputError
from .model import GMM

DEFAULT_TOL_REL = 1e-3  # convergence radius, relative to the largest start distance
DEFAULT_DIVERGENCE_FACTOR = 1e3  # diverged once |xi - xi*| > factor * largest start distance
DEFAULT_MAX_STEPS = 20_000  # Euler step budget when dt / max_time are automatic
EULER_RATE_STEP = 0.05  # automatic dt: dt * (fastest local rate) <= this
EXTEND_SHRINK = 0.9  # extend(): keep a state only while each chunk brings it this much closer
FD_REL_STEP = 1e-6  # finite-difference step for rate estimates, relative to the scale


class GMRField:
    """A GMM as a plain velocity field for hot loops: ``GMM.velocity`` without input checks.

    Rollouts may step to inf or NaN (divergence); the field must return them rather than
    raise, which is why the checks are skipped.

    Parameters
    ----------
    gmm : GMM
    """

    def __init__(self, gmm: GMM):
        self.gmm = gmm
        self.n_dims = gmm.n_dims
        self.attractor = np.array(gmm.attractor)
        self.A, self.b = gmm.linear_systems()

    def __call__(self, X) -> np.ndarray:
        """Velocity, shape (n_samples, n_dims), for ``X`` of shape (n_samples, n_dims)."""
        return self.gmm.velocity(np.asarray(X, dtype=float), validate=False)

    def jacobian(self, X) -> np.ndarray:
        """Jacobian ``df/dxi``, shape (n_samples, n_dims, n_dims)."""
        return self.gmm.jacobian(np.asarray(X, dtype=float), validate=False)


def as_field(model_or_field) -> Callable[[np.ndarray], np.ndarray]:
    """A callable ``(n, d) -> (n, d)``: a :class:`GMRField` for a GMM, else the callable itself."""
    if isinstance(model_or_field, GMM):
        return GMRField(model_or_field)
    if isinstance(model_or_field, GMRField) or callable(model_or_field):
        return model_or_field
    raise InputError(
        f"Expected a GMM or a callable f(X: (n, d)) -> (n, d), got {type(model_or_field).__name__}"
    )


def numerical_jacobian(field, X: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Central-difference Jacobian of ``field`` at ``X`` (n, d), shape (n, d, d)."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    n, d = X.shape
    h = FD_REL_STEP * max(scale, np.finfo(float).tiny)
    J = np.empty((n, d, d))
    for j in range(d):
        e = np.zeros(d)
        e[j] = h
        J[:, :, j] = (np.asarray(field(X + e)) - np.asarray(field(X - e))) / (2 * h)
    return J


@dataclass
class RolloutResult:
    """Outcome of :func:`rollout`.

    Attributes
    ----------
    trajectories : list of ndarray, each (n_steps_i, n_dims)
    times : list of ndarray, each (n_steps_i,)
    converged, diverged : ndarray of bool, shape (n_starts,)
        Neither flag set means the rollout ran out of time (stalled or slow).
    final_distance : ndarray, shape (n_starts,)
        ``|xi_end - xi*(t_end)|`` (inf if the state became non-finite).
    tol, dt, max_time, divergence_radius : float
        The settings actually used.
    """

    trajectories: list
    times: list
    converged: np.ndarray
    diverged: np.ndarray
    final_distance: np.ndarray
    tol: float
    dt: float
    max_time: float
    divergence_radius: float
    method: str

    @property
    def end_points(self) -> np.ndarray:
        """Last state of every rollout, shape (n_starts, n_dims)."""
        return np.stack([tr[-1] for tr in self.trajectories])

    @property
    def stalled(self) -> np.ndarray:
        """Rollouts that neither converged nor diverged, shape (n_starts,)."""
        return ~(self.converged | self.diverged)


def _target_fn(attractor, d: int):
    if callable(attractor):
        x0 = as_array("attractor(0)", attractor(0.0), 1, f"({d},)")
        return (lambda t: np.asarray(attractor(t), float)), x0
    x = as_array("attractor", attractor, 1, f"({d},)")
    if x.shape != (d,):
        raise InputError(f"Expected attractor with shape ({d},), got {x.shape}")
    return (lambda t: x), x


def auto_settings(field, starts: np.ndarray, attractor: np.ndarray) -> tuple[float, float]:
    """Automatic ``(dt, max_time)`` from the field's speed and local rates at the starts.

    ``dt`` keeps Euler accurate (``dt * rate <= EULER_RATE_STEP``); ``max_time`` allows
    the slow exponential tail near the attractor, both within ``DEFAULT_MAX_STEPS``.
    """
    E = starts - attractor
    scale = max(float(np.max(np.linalg.norm(E, axis=1))), np.finfo(float).tiny)
    probe = np.vstack([starts, attractor[None]])
    with np.errstate(all="ignore"):
        J = numerical_jacobian(field, probe, scale)
        eig = np.linalg.eigvals(J)
        speed = np.linalg.norm(np.asarray(field(starts)), axis=1)
    eig = eig[np.isfinite(eig)]
    fast = float(np.max(np.abs(eig))) if eig.size else 1.0
    # slowest rate at the attractor sets the tail; guard against ~0
    at_target = np.linalg.eigvals(J[-1]) if np.all(np.isfinite(J[-1])) else np.array([-1.0])
    slow = max(float(np.min(np.abs(at_target.real))), 1e-3 * fast, np.finfo(float).tiny)
    typical = float(np.median(speed[np.isfinite(speed)])) if np.any(np.isfinite(speed)) else 0.0
    t_char = scale / typical if typical > 0 else 1.0 / max(fast, 1e-12)
    max_time = max(10.0 * t_char, 3.0 * math.log(1.0 / DEFAULT_TOL_REL) / slow)
    dt = min(EULER_RATE_STEP / max(fast, 1e-12), t_char / 100.0)
    dt = max(dt, max_time / DEFAULT_MAX_STEPS)
    return dt, max_time


def rollout(field, starts, *, attractor, dt: float | None = None, max_time: float | None = None,
            tol: float | None = None, method: str = "euler", ivp_method: str = "BDF",
            divergence_factor: float = DEFAULT_DIVERGENCE_FACTOR, perturbation=None,
            record_every: int = 1) -> RolloutResult:
    """Integrate ``xidot = f(xi)`` from every start until converged, diverged or out of time.

    Parameters
    ----------
    field : GMM or callable
        ``f(X: (n, d)) -> (n, d)``; a GMM is evaluated through :class:`GMRField`.
    starts : array_like, shape (n_starts, n_dims)
    attractor : array_like, shape (n_dims,), or callable ``t -> (n_dims,)``
        The target; if callable, the field is translated with it (moving target).
    dt, max_time : float, optional
        Euler step and time limit; automatic (:func:`auto_settings`) when ``None``.
        ``solve_ivp`` chooses its own steps and uses ``dt`` only as ``max_step``.
    tol : float, optional
        Convergence radius; default ``DEFAULT_TOL_REL`` times the largest start distance.
    method : {"euler", "solve_ivp"}
    ivp_method : str
        ``solve_ivp`` method; ``"BDF"`` and ``"Radau"`` are implicit.
    divergence_factor : float
        Diverged when ``|xi - xi*|`` exceeds this times the largest start distance.
    perturbation : callable, optional
        ``(t, X: (n, d)) -> (n, d)`` added to the velocity.
    record_every : int
        Keep every ``record_every``-th Euler state (the last state is always kept).

    Returns
    -------
    RolloutResult
    """
    f = as_field(field)
    starts = as_array("starts", starts, 2, "(n_starts, n_dims)")
    n, d = starts.shape
    if n == 0:
        raise InputError("Expected at least one start, got starts with shape (0, d)")
    target, x0 = _target_fn(attractor, d)
    if method not in ("euler", "solve_ivp"):
        raise InputError(f"Expected method 'euler' or 'solve_ivp', got {method!r}")
    for name, value in (("dt", dt), ("max_time", max_time), ("tol", tol)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise InputError(f"Expected {name} > 0, got {value!r}")
    if not (np.isfinite(divergence_factor) and divergence_factor > 1):
        raise InputError(f"Expected divergence_factor > 1, got {divergence_factor!r}")
    scale = max(float(np.max(np.linalg.norm(starts - x0, axis=1))), np.finfo(float).tiny)
    if dt is None or max_time is None:
        auto_dt, auto_T = auto_settings(f, starts, x0)
        dt = auto_dt if dt is None else dt
        max_time = auto_T if max_time is None else max_time
    tol = DEFAULT_TOL_REL * scale if tol is None else float(tol)
    radius = divergence_factor * max(scale, tol)

    def velocity(t: float, X: np.ndarray) -> np.ndarray:
        shift = target(t) - x0
        V = np.asarray(f(X - shift), dtype=float)
        if perturbation is not None:
            V = V + np.asarray(perturbation(t, X), dtype=float)
        return V

    if method == "euler":
        return _euler(velocity, starts, target, dt, max_time, tol, radius, max(int(record_every), 1))
    return _ivp(velocity, starts, target, dt, max_time, tol, radius, ivp_method)


def _euler(velocity, starts, target, dt, max_time, tol, radius, every) -> RolloutResult:
    n, d = starts.shape
    n_steps = int(math.ceil(max_time / dt))
    X = starts.copy()
    converged = np.linalg.norm(starts - target(0.0), axis=1) <= tol
    diverged = np.zeros(n, dtype=bool)
    active = ~converged
    dist = np.linalg.norm(starts - target(0.0), axis=1)
    # Stopped states stay frozen in X, so one (n, d) snapshot per recorded step is enough.
    hist, hist_t = [starts.copy()], [0.0]
    stop_row = np.zeros(n, dtype=int)
    with np.errstate(over="ignore", invalid="ignore"):
        for step in range(1, n_steps + 1):
            if not active.any():
                break
            idx = np.flatnonzero(active)
            X[idx] = X[idx] + dt * velocity((step - 1) * dt, X[idx])
            dist_i = np.linalg.norm(X[idx] - target(step * dt), axis=1)
            bad = ~np.isfinite(dist_i) | (dist_i > radius)
            done = (dist_i <= tol) & ~bad
            dist[idx] = np.where(np.isfinite(dist_i), dist_i, np.inf)
            stopped = bad | done
            if step % every == 0 or step == n_steps or stopped.any():
                hist.append(X.copy())
                hist_t.append(step * dt)
            diverged[idx[bad]] = True
            converged[idx[done]] = True
            active[idx[stopped]] = False
            stop_row[idx[stopped]] = len(hist) - 1
    stop_row[active] = len(hist) - 1  # out of time; the last step is always recorded
    H, T = np.stack(hist), np.asarray(hist_t)
    paths = [H[: stop_row[i] + 1, i].copy() for i in range(n)]
    times = [T[: stop_row[i] + 1].copy() for i in range(n)]
    return RolloutResult(paths, times, converged, diverged, dist, tol, dt, max_time, radius, "euler")


def _ivp(velocity, starts, target, dt, max_time, tol, radius, ivp_method) -> RolloutResult:
    from scipy.integrate import solve_ivp

    n, d = starts.shape
    paths, times = [], []
    converged = np.zeros(n, dtype=bool)
    diverged = np.zeros(n, dtype=bool)
    dist = np.empty(n)

    def rhs(t, x):
        return velocity(t, x[None])[0]

    def hit(t, x):
        return np.linalg.norm(x - target(t)) - tol

    def escape(t, x):
        return radius - np.linalg.norm(x - target(t)) if np.all(np.isfinite(x)) else -1.0

    hit.terminal = escape.terminal = True
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(n):
            if np.linalg.norm(starts[i] - target(0.0)) <= tol:
                sol_y, sol_t = starts[i][:, None], np.zeros(1)
                escaped = False
            else:
                sol = solve_ivp(rhs, (0.0, max_time), starts[i], method=ivp_method, events=(hit, escape),
                                max_step=max(dt * 100, max_time / 100), rtol=1e-6, atol=1e-9 * radius)
                sol_y, sol_t = sol.y, sol.t
                escaped = sol.status == 1 and sol.t_events[1].size > 0
            end = sol_y[:, -1]
            dist[i] = np.linalg.norm(end - target(sol_t[-1])) if np.all(np.isfinite(end)) else np.inf
            converged[i] = dist[i] <= tol * (1 + 1e-9)
            diverged[i] = (not converged[i]) and (escaped or not dist[i] < radius)
            paths.append(sol_y.T.copy())
            times.append(sol_t.copy())
    return RolloutResult(paths, times, converged, diverged, dist, tol, dt, max_time, radius,
                         f"solve_ivp:{ivp_method}")


def extend(field, result: RolloutResult, attractor, extra_time: float, which=None,
           n_chunks: int = 8, ivp_method: str = "BDF") -> RolloutResult:
    """Continue the stalled rollouts of ``result`` for ``extra_time`` with an implicit solver.

    The stalled states are integrated together as one block-diagonal system, so slow
    exponential tails (where Euler would need many steps) cost a few large implicit steps.
    The time is split into ``n_chunks``; after each chunk a state that converged, diverged
    or did not get ``EXTEND_SHRINK`` times closer to the attractor is dropped (cycling or stuck states would
    otherwise keep the implicit steps small).  Fixed attractor only.

    Parameters
    ----------
    field : GMM or callable
    result : RolloutResult
    attractor : array_like, shape (n_dims,)
    extra_time : float
    which : ndarray of bool, shape (n_starts,), optional
        Rollouts to continue (only stalled ones are); default all stalled.
    n_chunks : int

    Returns
    -------
    RolloutResult
        A new result; converged / diverged flags re-evaluated.
    """
    from scipy.integrate import solve_ivp
    from scipy.sparse import block_diag

    f = as_field(field)
    mask = result.stalled if which is None else result.stalled & np.asarray(which, dtype=bool)
    target = as_array("attractor", attractor, 1, "(n_dims,)")
    d = target.shape[0]
    out = RolloutResult(list(result.trajectories), list(result.times), result.converged.copy(),
                        result.diverged.copy(), result.final_distance.copy(), result.tol, result.dt,
                        result.max_time + extra_time, result.divergence_radius,
                        result.method + f"+{ivp_method}")
    if not mask.any() or not (np.isfinite(extra_time) and extra_time > 0):
        return out
    jac_fn = f.jacobian if isinstance(f, GMRField) else None
    radius, tol = result.divergence_radius, result.tol
    active = np.flatnonzero(mask)
    span = extra_time / max(int(n_chunks), 1)
    for _ in range(max(int(n_chunks), 1)):
        if active.size == 0:
            break
        m = active.size
        X0 = np.stack([out.trajectories[i][-1] for i in active])

        def rhs(t, y, m=m):
            return np.asarray(f(y.reshape(m, d)), dtype=float).ravel()

        def jac(t, y, m=m):
            Y = y.reshape(m, d)
            J = jac_fn(Y) if jac_fn else numerical_jacobian(f, Y, radius)
            return block_diag(list(J), format="csc")

        def escape(t, y, m=m):
            return radius - np.max(np.linalg.norm(y.reshape(m, d) - target, axis=1))

        escape.terminal = True
        with np.errstate(over="ignore", invalid="ignore"):
            sol = solve_ivp(rhs, (0.0, span), X0.ravel(), method=ivp_method, jac=jac,
                            events=escape, rtol=1e-4, atol=1e-7 * radius)
        Y = sol.y.T.reshape(-1, m, d)
        keep = []
        for j, i in enumerate(active):
            path = Y[:, j]
            dist = np.linalg.norm(path - target, axis=1)
            hit = np.flatnonzero(dist <= tol)  # cut at the first arrival, as Euler does
            stop = hit[0] + 1 if hit.size else len(path)
            t0 = out.times[i][-1]
            start_dist = out.final_distance[i]
            out.trajectories[i] = np.vstack([out.trajectories[i], path[1:stop]])
            out.times[i] = np.concatenate([out.times[i], t0 + sol.t[1:stop]])
            end = dist[stop - 1]
            out.final_distance[i] = end if np.isfinite(end) else np.inf
            out.converged[i] = bool(end <= tol)
            out.diverged[i] = bool(not np.isfinite(end) or end > radius)
            if not (out.converged[i] or out.diverged[i]) and end < EXTEND_SHRINK * start_dist \
                    and sol.status == 0:
                keep.append(i)
        active = np.array(keep, dtype=int)
    return out
