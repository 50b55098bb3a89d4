"""Sampled evidence for verification: Vdot samples, spurious equilibria, stalled rollouts.

Evidence only: a positive ``Vdot`` sample or a spurious equilibrium refutes the
certificate's Lyapunov function or the field's stability; their absence proves nothing.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.lyapunov import lyapunov_rate, lyapunov_value
from ..simulate.field import GMRField, numerical_jacobian
from ..simulate.plan import RolloutResult
from .tolerances import (
    DEDUP_REL,
    EQUILIBRIUM_TOL_REL,
    EXTEND_MIN_SPEED_REL,
    N_CONVERGED_SEEDS,
    N_ROOT_SEEDS,
    SETTLE_STEPS,
    SPEED_SPIKE_FACTOR,
    SPIKE_PATH_POINTS,
    SPURIOUS_MIN_DIST_REL,
    VDOT_COS_TOL,
)


# ------------------------------------------------------------------- samples
def box_around(lo: np.ndarray, hi: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo) * scale
    return c - h, c + h


def sobol_unit(n: int, d: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc

    m = max(int(math.ceil(math.log2(max(n, 2)))), 1)
    return qmc.Sobol(d, scramble=True, seed=seed).random_base2(m)[:n]


def box_samples(lo, hi, n: int, seed: int = 0) -> np.ndarray:
    """Dense grid (d = 2) or scrambled Sobol points (d != 2) in the box; shape (~n, d).

    Parameters
    ----------
    lo, hi : array_like, shape (d,)
    n : int
    seed : int
        Seed of the Sobol points.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    d = lo.shape[0]
    if d == 2:
        m = max(int(math.ceil(math.sqrt(n))), 2)
        g0, g1 = np.meshgrid(np.linspace(lo[0], hi[0], m), np.linspace(lo[1], hi[1], m))
        return np.column_stack([g0.ravel(), g1.ravel()])
    return lo + (hi - lo) * sobol_unit(n, d, seed)


def sphere_samples(center, radius: float, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points on the sphere ``|x - center| = radius``, shape (n, d).

    Parameters
    ----------
    center : array_like, shape (d,)
    radius : float
    n : int
    seed : int
        Seed of the directions.
    """
    from scipy.stats import norm

    center = np.asarray(center, float)
    d = center.shape[0]
    if d == 1:
        return center + radius * np.array([[-1.0], [1.0]])
    if d == 2:  # evenly spaced angles, rotated by a seeded phase: other seeds, other directions
        phase = 2 * np.pi * np.random.default_rng(seed).uniform() / n
        t = 2 * np.pi * (np.arange(n) + 0.5) / n + phase
        U = np.column_stack([np.cos(t), np.sin(t)])
    else:
        U = norm.ppf(np.clip(sobol_unit(n, d, seed + 1), 1e-12, 1 - 1e-12))
        U /= np.linalg.norm(U, axis=1, keepdims=True)
    return center + radius * U


def vdot_stats(field, X: np.ndarray, attractor: np.ndarray, length: float,
               P: np.ndarray) -> tuple[dict, np.ndarray]:
    """Statistics of ``Vdot / V`` for ``V = e^T P e`` on samples ``X``
    (n, d); also returns ``f(X)``.

    A certificate with margin ``m`` promises ``Vdot / V <= -m`` everywhere.
    """
    E = X - attractor
    V = lyapunov_value(E, P)
    e2 = np.einsum("ni,ni->n", E, E)
    keep = e2 > (1e-9 * length) ** 2  # 0/0 at the attractor itself
    with np.errstate(over="ignore", invalid="ignore"):
        F = np.asarray(field(X), dtype=float)
        finite = np.all(np.isfinite(F), axis=1)
        vd = lyapunov_rate(E, F, P)
        f_norm = np.sqrt(np.maximum(lyapunov_value(F, P), 0.0))
    ratio = np.full(X.shape[0], -np.inf)
    ok = keep & finite
    ratio[ok] = vd[ok] / V[ok]
    positive = ok & (0.5 * vd > VDOT_COS_TOL * np.sqrt(V) * f_norm)
    i = int(np.argmax(ratio)) if ok.any() else 0
    stats = {
        "n": int(ok.sum()), "n_nonfinite": int((keep & ~finite).sum()),
        "max_ratio": float(ratio[i]) if ok.any() else None, "worst_point": X[i].tolist(),
        "n_positive": int(positive.sum()), "fraction_positive": float(positive.sum() / max(ok.sum(), 1)),
    }
    return stats, F


# ------------------------------------------------------------------ equilibria
def jacobian_function(field, length: float):
    if isinstance(field, GMRField):
        return field.jacobian
    return lambda X: numerical_jacobian(field, X, length)


def classify_equilibrium(eig: np.ndarray) -> str:
    re = eig.real
    if np.all(re < 0):
        return "stable"
    if np.all(re > 0):
        return "unstable"
    if np.any(re > 0) and np.any(re < 0):
        return "saddle"
    return "degenerate"


def find_equilibria(field, seeds: np.ndarray, attractor: np.ndarray, length: float,
                    speed: float) -> list:
    """Roots of ``f`` from ``seeds`` (scipy ``root``) away from the attractor, deduplicated."""
    from scipy.optimize import root

    jac = jacobian_function(field, length)
    found = []
    with np.errstate(all="ignore"):
        for x0 in seeds[:N_ROOT_SEEDS]:
            sol = root(lambda x: np.asarray(field(x[None]), float)[0], x0,
                       jac=lambda x: jac(x[None])[0], method="hybr")
            x = sol.x
            if not np.all(np.isfinite(x)):
                continue
            fx = float(np.linalg.norm(np.asarray(field(x[None]), float)[0]))
            dist = float(np.linalg.norm(x - attractor))
            if fx > EQUILIBRIUM_TOL_REL * speed or dist <= SPURIOUS_MIN_DIST_REL * length:
                continue
            if any(np.linalg.norm(x - e["location"]) <= DEDUP_REL * length for e in found):
                continue
            eig = np.linalg.eigvals(jac(x[None])[0])
            found.append({"location": x, "speed": fx, "distance_to_attractor": dist,
                          "jacobian_eigenvalues": [[float(v.real), float(v.imag)] for v in eig],
                          "type": classify_equilibrium(eig)})
    for e in found:
        e["location"] = e["location"].tolist()
    return found


def eig_summary(J: np.ndarray) -> dict:
    w, V = np.linalg.eig(J)
    return {"eigenvalues": [[float(v.real), float(v.imag)] for v in w],
            "eigenvectors": [[[float(c.real), float(c.imag)] for c in V[:, i]] for i in range(len(w))],
            "jacobian": J.tolist(), "type": classify_equilibrium(w)}


def settle(field, X: np.ndarray, dt: float, n_steps: int = SETTLE_STEPS) -> np.ndarray:
    """Carry the points ``X`` (n, d) on along the field by ``n_steps`` Euler steps of ``dt``.

    Parameters
    ----------
    field : callable
    X : ndarray, shape (n, d)
    dt : float
    n_steps : int
        Euler steps.
    """
    X = np.array(X, float)
    with np.errstate(all="ignore"):
        for _ in range(n_steps):
            step = np.asarray(field(X), float) * dt
            if not np.all(np.isfinite(step)):
                break
            X += step
    return X


def root_seeds(field, result: RolloutResult, X_box: np.ndarray, speeds: np.ndarray,
               attractor: np.ndarray, length: float) -> np.ndarray:
    """Starting points for the root finder: stalled rollouts' ends; the converged rollouts that
    ended farthest from ``xi*``, carried on until they settle (a false equilibrium inside the
    rollouts' tolerance passes for convergence); the slowest box samples away from ``xi*``."""
    d = attractor.shape[0]
    stalled = result.end_points[result.stalled]
    conv = np.flatnonzero(result.converged)
    far_conv = conv[np.argsort(-result.final_distance[conv])[:N_CONVERGED_SEEDS]]
    settled = settle(field, result.end_points[far_conv], result.dt)
    far = np.linalg.norm(X_box - attractor, axis=1) > SPURIOUS_MIN_DIST_REL * length
    slow = X_box[far][np.argsort(speeds[far])[:8]] if far.any() else np.zeros((0, d))
    return np.vstack([stalled, settled[np.all(np.isfinite(settled), axis=1)], slow])


def speed_spikes(field, demos, result: RolloutResult | None, n_demo: int = 0) -> dict | None:
    """Peak speed along dense paths between consecutive training points and along the rollouts
    from the demos' starts (the first ``n_demo`` of ``result``; random starts far out are
    faster by design), against the demos' peak speed; ``None`` without demos.

    A certified model can still race between two training samples (a component collapsed to
    the covariance floor, say): that is flagged above ``SPEED_SPIKE_FACTOR`` times the demos'
    peak speed, as a warning.

    Parameters
    ----------
    field : callable
    demos : Demos, optional
    result : RolloutResult, optional
    n_demo : int
        How many of ``result``'s rollouts start at the demos.
    """
    if demos is None:
        return None
    s = np.linspace(0.0, 1.0, SPIKE_PATH_POINTS, endpoint=False)
    paths = [(p[:-1, None, :] + s[None, :, None] * np.diff(p, axis=0)[:, None, :]).reshape(-1, p.shape[1])
             for p in (dm.positions for dm in demos.demos) if p.shape[0] > 1]
    peak_demo = float(np.max(np.linalg.norm(demos.Xd, axis=1)))
    where = {"between training points": np.vstack(paths) if paths else np.zeros((0, demos.n_dims))}
    if result is not None and n_demo:
        where["along rollouts from the demos' starts"] = np.vstack(
            [np.asarray(t)[np.all(np.isfinite(t), axis=1)] for t in result.trajectories[:n_demo]])
    out = {"demo_peak_speed": peak_demo, "factor": SPEED_SPIKE_FACTOR}
    best = (-1.0, None, None)
    for label, X in where.items():
        if X.shape[0] == 0:
            continue
        with np.errstate(all="ignore"):
            v = np.linalg.norm(np.asarray(field(X), float), axis=1)
        v = np.where(np.isfinite(v), v, -1.0)
        i = int(np.argmax(v))
        out[f"max_speed {label}"] = float(v[i])
        if v[i] > best[0]:
            best = (float(v[i]), label, X[i])
    out.update(max_speed=best[0], where=best[1],
               location=None if best[2] is None else best[2].tolist(),
               ratio=best[0] / peak_demo if peak_demo > 0 else None)
    out["flagged"] = bool(out["ratio"] is not None and out["ratio"] > SPEED_SPIKE_FACTOR)
    return out


def worth_extending(result: RolloutResult, field, speed: float) -> np.ndarray:
    """Stalled rollouts not sitting at an equilibrium (those go to the root finder instead)."""
    with np.errstate(all="ignore"):
        v = np.linalg.norm(np.asarray(field(result.end_points), float), axis=1)
    return result.stalled & np.isfinite(v) & (v > EXTEND_MIN_SPEED_REL * speed)
