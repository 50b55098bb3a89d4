"""Rollouts of a velocity field from many starts.

``rollout`` integrates ``xidot = f(xi)`` from a batch of starts until each one
is within ``tol`` of the attractor, leaves a large ball (divergence) or runs out
of time.  Two integrators: explicit Euler, vectorised across starts (the
reference), and ``scipy.integrate.solve_ivp`` per start (``BDF`` by default,
implicit, for stiff models).

What a controller meets on the way (:mod:`seds_casadi.simulate.motion`): a moving target (a callable
``t -> (d,)`` or a sampled :class:`~seds_casadi.simulate.motion.TargetPath`; the field is translated with
it), pushes (state jumps at given times), an additive velocity disturbance
(``perturbation``), a velocity limit (``max_speed``) and stopping rules (``stop``,
``settle_time``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from ..core.types import ArrayLike, Field
from ..model.gmm import GMM
from .field import as_field, numerical_jacobian
from .ivp import ivp_rollout
from .motion import TargetPath, as_pushes, as_target, limit_speed
from .obstacles import ModulatedField, check_outside
from .plan import RolloutResult, _Plan, _result

DEFAULT_TOL_REL = 1e-3  # convergence radius, relative to the largest start distance
DEFAULT_DIVERGENCE_FACTOR = 1e3  # diverged once |xi - xi*| > factor * largest start distance
DEFAULT_MAX_STEPS = 20_000  # Euler step budget when dt / max_time are automatic
EULER_RATE_STEP = 0.05  # automatic dt: dt * (fastest local rate) <= this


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


def budgeted_settings(field, starts: np.ndarray, attractor: np.ndarray, max_time: float | None,
                      max_steps: int) -> tuple[float, float]:
    """:func:`auto_settings` with the horizon ``max_time`` if given, the step widened so that a
    rollout takes at most ``max_steps`` steps.

    Parameters
    ----------
    field : callable
    starts : ndarray, shape (n_starts, n_dims)
    attractor : ndarray, shape (n_dims,)
    max_time : float, optional
        The horizon; default :func:`auto_settings`'.
    max_steps : int

    Returns
    -------
    dt, max_time : float
    """
    dt, auto_time = auto_settings(field, starts, attractor)
    max_time = auto_time if max_time is None else max_time
    return max(dt, max_time / max_steps), max_time


STOP_RULES = ("arrival", "horizon")
"""``"arrival"``: a rollout stops once it is within ``tol`` of the target after the settle
time; ``"horizon"``: every rollout runs to ``max_time`` (a controller that keeps running) and
is judged at its end."""


def rollout(field: GMM | Field, starts: ArrayLike, *, attractor: ArrayLike | Callable | TargetPath,
            dt: float | None = None, max_time: float | None = None,
            tol: float | None = None, method: str = "euler", ivp_method: str = "BDF",
            divergence_factor: float = DEFAULT_DIVERGENCE_FACTOR,
            perturbation: Callable | None = None, record_every: int = 1, pushes: Sequence = (),
            max_speed: float | None = None, feed_forward: bool = False, settle_time: float | None = None,
            stop: str = "arrival") -> RolloutResult:
    """Integrate ``xidot = f(xi)`` from every start until converged, diverged or out of time.

    Parameters
    ----------
    field : GMM or callable
        ``f(X: (n, d)) -> (n, d)``; a GMM is evaluated through :class:`~seds_casadi.simulate.field.GMRField`.
        A field modulated around obstacles (:func:`~seds_casadi.simulate.obstacles.modulated`)
        is called with the time when an obstacle moves; a start on or inside an obstacle is
        refused, and so is a moving target.
    starts : array_like, shape (n_starts, n_dims)
    attractor : array_like, shape (n_dims,), callable or TargetPath
        The target, fixed or ``t -> (n_dims,)``.  A moving one (callable or
        :class:`~seds_casadi.simulate.motion.TargetPath`) translates the field with it:
        ``f(xi - xi*(t) + xi*_0)``, where ``xi*_0`` is the field's own attractor (a GMM's;
        ``xi*(0)`` for a plain callable).  Without ``feed_forward`` the translated field only
        sees where the target is, not where it goes: it lags a target that keeps moving (by
        about speed / rate), so convergence is judged only after the target stops
        (``settle_time``).
    dt, max_time : float, optional
        Euler step and time limit; automatic (:func:`auto_settings`, plus the settle time
        and, with ``max_speed``, the time to cover the start distance at that speed).
        ``solve_ivp`` chooses its own steps and uses ``dt`` only as ``max_step``.
    tol : float, optional
        Convergence radius; default ``DEFAULT_TOL_REL`` times the largest start distance.
    method : {"euler", "solve_ivp"}
    ivp_method : str
        ``solve_ivp`` method; ``"BDF"`` and ``"Radau"`` are implicit.
    divergence_factor : float
        Diverged when ``|xi - xi*|`` exceeds this times the largest start distance.
    perturbation : callable, optional
        ``(t, X: (n, d)) -> (n, d)``: an additive velocity disturbance (not limited by
        ``max_speed``: it is not the controller's command).
    record_every : int
        Keep every ``record_every``-th Euler state (the last state is always kept).
    pushes : sequence of Push or (time, jump (n_dims,)) pairs
        The state jumps by ``jump`` at ``time``.
    max_speed : float, optional
        Velocity limit: a commanded velocity longer than this is scaled down to it.
    feed_forward : bool
        Add the target's own velocity ``d xi*/dt`` to the command (removes the lag of a
        steadily moving target).
    settle_time : float, optional
        Convergence is not judged before ``max(settle_time, target stop time, last push)``.
        A callable target cannot say when it stops: pass its stop time here.
    stop : {"arrival", "horizon"}
        Stopping rule (:data:`STOP_RULES`).

    Returns
    -------
    RolloutResult
    """
    f = as_field(field)
    starts = as_array("starts", starts, 2, "(n_starts, n_dims)")
    if starts.shape[0] == 0:
        raise InputError("Expected at least one start, got starts with shape (0, d)")
    if isinstance(f, ModulatedField):
        check_outside(starts, f.obstacles)
    bad = start_problem(f, starts)
    if bad is not None:
        raise InputError(f"start {bad[0]}: {bad[1]}")
    plan = _make_plan(f, starts, attractor, dt, max_time, tol, divergence_factor, perturbation,
                      pushes, max_speed, feed_forward, settle_time, stop, method)
    if method == "euler":
        return _euler(plan, starts, max(int(record_every), 1))
    return ivp_rollout(plan, starts, ivp_method)


def start_problem(field, starts: np.ndarray) -> tuple[int, str] | None:
    """The first start a rollout cannot begin from and why, or ``None``.

    A start must be finite, its squared norm too (distances, tolerances and the divergence
    radius are computed from it), and the field's velocity there must be finite.

    Parameters
    ----------
    field : callable
        ``(n, d) -> (n, d)`` velocities.
    starts : ndarray, shape (n_starts, n_dims)
    """
    with np.errstate(all="ignore"):
        squares = np.sum(starts * starts, axis=1)
        velocity = np.asarray(field(starts), dtype=float) if np.all(np.isfinite(squares)) else None
    for i, start in enumerate(starts):
        if not np.isfinite(squares[i]):
            return i, (f"expected a start whose squared norm is a finite double, got "
                       f"{np.array2string(start, precision=3)}; rescale the data (other units)")
        if not np.all(np.isfinite(velocity[i])):
            return i, (f"expected a start where the field's velocity is finite, got "
                       f"{np.array2string(velocity[i], precision=3)} at "
                       f"{np.array2string(start, precision=3)}")
    return None


def _check_settings(dt, max_time, tol, divergence_factor, max_speed, settle_time, stop, method):
    if method not in ("euler", "solve_ivp"):
        raise InputError(f"Expected method 'euler' or 'solve_ivp', got {method!r}")
    if stop not in STOP_RULES:
        raise InputError(f"Expected stop in {STOP_RULES}, got {stop!r}")
    for name, value in (("dt", dt), ("max_time", max_time), ("tol", tol), ("max_speed", max_speed)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise InputError(f"Expected {name} > 0, got {value!r}")
    if settle_time is not None and not (np.isfinite(settle_time) and settle_time >= 0):
        raise InputError(f"Expected settle_time >= 0, got {settle_time!r}")
    if not (np.isfinite(divergence_factor) and divergence_factor > 1):
        raise InputError(f"Expected divergence_factor > 1, got {divergence_factor!r}")


def _make_plan(f, starts, attractor, dt, max_time, tol, divergence_factor, perturbation, pushes,
               max_speed, feed_forward, settle_time, stop, method) -> _Plan:
    """Validate the settings, fill in the automatic ones and build the velocity function."""
    _check_settings(dt, max_time, tol, divergence_factor, max_speed, settle_time, stop, method)
    d = starts.shape[1]
    target = as_target(attractor, d, settle_time)
    if target.moving and isinstance(f, ModulatedField):
        raise InputError("Expected a fixed target with obstacles (the obstacles are placed in the "
                         "world, the field is translated with a moving target), got a moving one")
    pushes = as_pushes(pushes, d)
    settle = max([target.stop_time, *(p.time for p in pushes)])
    own = getattr(f, "attractor", None)
    ref = target.start if own is None or not target.moving else np.asarray(own, float)
    scale = max(float(np.max(np.linalg.norm(starts - target.start, axis=1))),
                float(np.max(np.linalg.norm(starts - target.position(settle), axis=1))),
                np.finfo(float).tiny)
    if dt is None or max_time is None:
        auto_dt, auto_T = auto_settings(f, starts - (target.start - ref), ref)
        if max_speed is not None:
            auto_T += scale / max_speed
        dt = auto_dt if dt is None else dt
        max_time = settle + auto_T if max_time is None else max_time
    if settle >= max_time:
        raise InputError(f"Expected max_time beyond the settle time {settle:g} (the target's stop "
                         f"and the last push), got max_time {max_time:g}")
    tol = DEFAULT_TOL_REL * scale if tol is None else float(tol)

    def velocity(t: float, X: np.ndarray) -> np.ndarray:
        Y = X - (target.position(t) - ref)
        V = np.asarray(f(Y, t) if getattr(f, "time_varying", False) else f(Y), dtype=float)
        if feed_forward:
            V = V + target.velocity(t)
        V = limit_speed(V, max_speed)
        if perturbation is not None:
            V = V + np.asarray(perturbation(t, X), dtype=float)
        return V

    return _Plan(velocity, target, float(dt), float(max_time), tol,
                 divergence_factor * max(scale, tol), settle, pushes, stop, max_speed)


def _euler(plan: _Plan, starts, every) -> RolloutResult:
    n, d = starts.shape
    dt, target, tol = plan.dt, plan.target.position, plan.tol
    n_steps = int(math.ceil(plan.max_time / dt))
    jumps = {}
    for p in plan.pushes:  # a push acts at the start of the step from round(time / dt)
        k = int(round(p.time / dt))
        jumps[k] = jumps.get(k, 0.0) + p.jump
    settle_step = max([int(math.ceil(plan.settle / dt - 1e-9)), *jumps])
    arrival = plan.stop == "arrival"
    X = starts.copy()
    dist = np.linalg.norm(starts - target(0.0), axis=1)
    converged = (dist <= tol) & arrival & (settle_step <= 0) & (not jumps)
    diverged = np.zeros(n, dtype=bool)
    active = ~converged
    # Stopped states stay frozen in X, so one (n, d) snapshot per recorded step is enough.
    hist, hist_t = [starts.copy()], [0.0]
    stop_row = np.zeros(n, dtype=int)
    with np.errstate(over="ignore", invalid="ignore"):
        for step in range(1, n_steps + 1):
            if not active.any():
                break
            if step - 1 in jumps:
                if len(hist_t) == 1 or hist_t[-1] != (step - 1) * dt:
                    hist.append(X.copy())
                    hist_t.append((step - 1) * dt)
                X[active] = X[active] + jumps[step - 1]
                hist.append(X.copy())
                hist_t.append((step - 1) * dt)
            idx = np.flatnonzero(active)
            X[idx] = X[idx] + dt * plan.velocity((step - 1) * dt, X[idx])
            dist_i = np.linalg.norm(X[idx] - target(step * dt), axis=1)
            bad = ~np.isfinite(dist_i) | (dist_i > plan.radius)
            done = (dist_i <= tol) & ~bad & arrival & (step > settle_step)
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
    if not arrival:
        converged = ~diverged & (dist <= tol)
    H, T = np.stack(hist), np.asarray(hist_t)
    paths = [H[: stop_row[i] + 1, i].copy() for i in range(n)]
    times = [T[: stop_row[i] + 1].copy() for i in range(n)]
    return _result(plan, paths, times, converged, diverged, dist, "euler")
