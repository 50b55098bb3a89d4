"""The implicit integrators behind :func:`~seds_casadi.simulate.rollout.rollout`:
``solve_ivp`` rollouts through pushes and a moving target, and :func:`extend` for stalled ones."""

from __future__ import annotations

import numpy as np

from ..core.checks import as_array
from .field import GMRField, as_field, numerical_jacobian
from .plan import RolloutResult, _Plan, _result

EXTEND_SHRINK = 0.9  # extend(): keep a state only while each chunk brings it this much closer


def _segments(plan: _Plan) -> list[tuple[float, float, np.ndarray | None]]:
    """``(t0, t1, jump at t0)`` pieces of ``[0, max_time]`` split at the pushes and the settle time."""
    cuts = {0.0, min(plan.settle, plan.max_time)} | {p.time for p in plan.pushes
                                                     if p.time < plan.max_time}
    cuts = sorted(cuts)
    ends = [*cuts[1:], plan.max_time]
    out = []
    for a, b in zip(cuts, ends, strict=True):
        here = [p.jump for p in plan.pushes if p.time == a]
        jump = np.sum(here, axis=0) if here else None
        if b > a or jump is not None:
            out.append((a, b, jump))
    return out


def _ivp_one(plan: _Plan, x0: np.ndarray, ivp_method: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """One start through every segment; ``(path (m, d), times (m,), escaped)``."""
    from scipy.integrate import solve_ivp

    target, tol, radius = plan.target.position, plan.tol, plan.radius

    def rhs(t, x):
        return plan.velocity(t, x[None])[0]

    def hit(t, x):
        return np.linalg.norm(x - target(t)) - tol

    def escape(t, x):
        return radius - np.linalg.norm(x - target(t)) if np.all(np.isfinite(x)) else -1.0

    hit.terminal = escape.terminal = True
    ys, ts, x = [x0[None]], [np.zeros(1)], x0
    for a, b, jump in _segments(plan):
        if jump is not None:
            x = x + jump
            ys.append(x[None])
            ts.append(np.array([a]))
        if b <= a:
            continue
        judged = plan.stop == "arrival" and a >= plan.settle
        sol = solve_ivp(rhs, (a, b), x, method=ivp_method,
                        events=(hit, escape) if judged else (escape,),
                        max_step=max(plan.dt * 100, plan.max_time / 100), rtol=1e-6,
                        atol=1e-9 * radius)
        ys.append(sol.y.T[1:])
        ts.append(sol.t[1:])
        x = sol.y[:, -1]
        if sol.status == 1 or sol.status < 0 or not np.all(np.isfinite(x)):
            escaped = sol.status == 1 and sol.t_events[-1].size > 0
            return np.vstack(ys), np.concatenate(ts), bool(escaped)
    return np.vstack(ys), np.concatenate(ts), False


def ivp_rollout(plan: _Plan, starts, ivp_method) -> RolloutResult:
    n = starts.shape[0]
    paths, times = [], []
    converged = np.zeros(n, dtype=bool)
    diverged = np.zeros(n, dtype=bool)
    dist = np.empty(n)
    target, tol = plan.target.position, plan.tol
    immediate = plan.stop == "arrival" and plan.settle <= 0 and not plan.pushes
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(n):
            if immediate and np.linalg.norm(starts[i] - target(0.0)) <= tol:
                path, t, escaped = starts[i][None].copy(), np.zeros(1), False
            else:
                path, t, escaped = _ivp_one(plan, starts[i], ivp_method)
            end = path[-1]
            dist[i] = np.linalg.norm(end - target(t[-1])) if np.all(np.isfinite(end)) else np.inf
            converged[i] = dist[i] <= tol * (1 + 1e-9)
            diverged[i] = (not converged[i]) and (escaped or not dist[i] < plan.radius)
            paths.append(path)
            times.append(t)
    return _result(plan, paths, times, converged, diverged, dist, f"solve_ivp:{ivp_method}")


def extend(field, result: RolloutResult, attractor, extra_time: float, which=None,
           n_chunks: int = 8, ivp_method: str = "BDF") -> RolloutResult:
    """Continue the stalled rollouts of ``result`` for ``extra_time`` with an implicit solver.

    The stalled states are integrated together as one block-diagonal system, so slow
    exponential tails (where Euler would need many steps) cost a few large implicit steps.
    The time is split into ``n_chunks``; after each chunk a state that converged, diverged
    or did not get ``EXTEND_SHRINK`` times closer to the attractor is dropped (cycling or stuck
    states would otherwise keep the implicit steps small).  Fixed attractor only.

    Parameters
    ----------
    field : GMM or callable
    result : RolloutResult
    attractor : array_like, shape (n_dims,)
    extra_time : float
    which : ndarray of bool, shape (n_starts,), optional
        Rollouts to continue (only stalled ones are); default all stalled.
    n_chunks : int
    ivp_method : str
        The ``solve_ivp`` method (implicit: ``"BDF"``, ``"Radau"``).

    Returns
    -------
    RolloutResult
        A new result; converged / diverged flags re-evaluated.
    """
    f = as_field(field)
    mask = result.stalled if which is None else result.stalled & np.asarray(which, dtype=bool)
    target = as_array("attractor", attractor, 1, "(n_dims,)")
    out = RolloutResult(list(result.trajectories), list(result.times), result.converged.copy(),
                        result.diverged.copy(), result.final_distance.copy(), result.tol, result.dt,
                        result.max_time + extra_time, result.divergence_radius,
                        result.method + f"+{ivp_method}", None, result.settle_time, result.pushes,
                        result.max_speed)
    if mask.any() and np.isfinite(extra_time) and extra_time > 0:
        active = np.flatnonzero(mask)
        chunks = max(int(n_chunks), 1)
        for _ in range(chunks):
            if active.size == 0:
                break
            active = _extend_chunk(f, out, active, target, extra_time / chunks, ivp_method)
    out.targets = [np.broadcast_to(target, tr.shape) for tr in out.trajectories]
    return out


def _extend_chunk(f, out: RolloutResult, active: np.ndarray, target: np.ndarray, span: float,
                  ivp_method: str) -> np.ndarray:
    """Integrate the ``active`` rollouts of ``out`` for ``span`` together, append what they did,
    and return those that should go on (neither converged nor diverged, and closer)."""
    from scipy.integrate import solve_ivp

    m, d = active.size, target.shape[0]
    radius = out.divergence_radius
    X0 = np.stack([out.trajectories[i][-1] for i in active])
    rhs, jac, escape = _block_system(f, m, d, target, radius)
    with np.errstate(over="ignore", invalid="ignore"):
        sol = solve_ivp(rhs, (0.0, span), X0.ravel(), method=ivp_method, jac=jac,
                        events=escape, rtol=1e-4, atol=1e-7 * radius)
    Y = sol.y.T.reshape(-1, m, d)
    keep = []
    for j, i in enumerate(active):
        start_dist = out.final_distance[i]
        end = _append_path(out, i, Y[:, j], sol.t, target)
        if not (out.converged[i] or out.diverged[i]) and end < EXTEND_SHRINK * start_dist \
                and sol.status == 0:
            keep.append(i)
    return np.array(keep, dtype=int)


def _block_system(f, m: int, d: int, target: np.ndarray, radius: float) -> tuple:
    """``(rhs, jac, escape)`` of ``m`` states integrated as one block-diagonal system."""
    from scipy.sparse import block_diag

    jac_fn = f.jacobian if isinstance(f, GMRField) else None

    def rhs(t, y):
        return np.asarray(f(y.reshape(m, d)), dtype=float).ravel()

    def jac(t, y):
        Y = y.reshape(m, d)
        J = jac_fn(Y) if jac_fn else numerical_jacobian(f, Y, radius)
        return block_diag(list(J), format="csc")

    def escape(t, y):
        return radius - np.max(np.linalg.norm(y.reshape(m, d) - target, axis=1))

    escape.terminal = True
    return rhs, jac, escape


def _append_path(out: RolloutResult, i: int, path: np.ndarray, t: np.ndarray,
                 target: np.ndarray) -> float:
    """Append ``path`` (cut at its first arrival, as Euler does) to rollout ``i`` and update its
    flags; returns its final distance."""
    dist = np.linalg.norm(path - target, axis=1)
    hit = np.flatnonzero(dist <= out.tol)
    stop = hit[0] + 1 if hit.size else len(path)
    t0 = out.times[i][-1]
    out.trajectories[i] = np.vstack([out.trajectories[i], path[1:stop]])
    out.times[i] = np.concatenate([out.times[i], t0 + t[1:stop]])
    end = dist[stop - 1]
    out.final_distance[i] = end if np.isfinite(end) else np.inf
    out.converged[i] = bool(end <= out.tol)
    out.diverged[i] = bool(not np.isfinite(end) or end > out.divergence_radius)
    return end
