"""Synthetic demonstrations from known globally stable systems (tests and examples)."""

from __future__ import annotations

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from .demos import Demo, Demos


def synthetic_linear(A, target, starts, dt: float = 0.01, n_steps: int = 200,
                     noise: float = 0.0, random_state: int | None = 0) -> Demos:
    """Demos of ``xidot = A (xi - target)``, integrated exactly (matrix exponential).

    Parameters
    ----------
    A : array_like, shape (n_dims, n_dims)
    target : array_like, shape (n_dims,)
    starts : array_like, shape (n_demos, n_dims)
    noise : float
        Standard deviation of Gaussian noise added to the velocities.
    dt : float
        Time step.
    n_steps : int
        Samples per demo.
    random_state : int, optional
        Seed of the noise.
    """
    from scipy.linalg import expm

    A = as_array("A", A, 2, "(n_dims, n_dims)")
    target = as_array("target", target, 1, "(n_dims,)")
    starts = as_array("starts", starts, 2, "(n_demos, n_dims)")
    d = target.shape[0]
    if A.shape != (d, d) or starts.shape[1] != d:
        raise InputError(f"Expected A ({d}, {d}) and starts (n_demos, {d}), got {A.shape}, {starts.shape}")
    rng = np.random.default_rng(random_state)
    step = expm(A * dt)
    t = dt * np.arange(n_steps)
    demos = []
    for x0 in starts:
        e = np.empty((n_steps, d))
        e[0] = x0 - target
        for i in range(1, n_steps):
            e[i] = step @ e[i - 1]
        vel = e @ A.T + noise * rng.standard_normal((n_steps, d))
        demos.append(Demo(e + target, vel, t))
    return Demos(tuple(demos), target, "synthetic_linear", {"A": A.tolist(), "noise": noise})


def curl_field(X, target, rate: float = 1.0, max_angle: float = 1.2, radius: float = 1.0) -> np.ndarray:
    """A nonlinear globally stable field: ``-rate R(theta(r)) (xi - target)`` in the first two axes.

    The rotation angle ``theta(r) = max_angle * r^2 / (r^2 + radius^2)`` stays below
    ``pi/2``, so ``Vdot = -rate cos(theta) |xi - target|^2 < 0``: trajectories curve but converge.

    Parameters
    ----------
    X : ndarray, shape (n_samples, n_dims)
    target : array_like, shape (n_dims,)
    rate : float
        Speed of approach (1/time).
    max_angle : float
        Largest turn of the velocity away from the target (radians).
    radius : float
        Distance over which the turn fades.

    Returns
    -------
    Xd : ndarray, shape (n_samples, n_dims)
    """
    E = np.asarray(X, float) - target
    r2 = np.sum(E * E, axis=1)
    theta = max_angle * r2 / (r2 + radius**2)
    out = -rate * E
    if E.shape[1] >= 2:
        c, s = np.cos(theta), np.sin(theta)
        out[:, 0] = -rate * (c * E[:, 0] - s * E[:, 1])
        out[:, 1] = -rate * (s * E[:, 0] + c * E[:, 1])
    return out


def synthetic_nonlinear(starts, target=None, dt: float = 0.01, n_steps: int = 400,
                        noise: float = 0.0, random_state: int | None = 0, **field_kwargs) -> Demos:
    """Demos of :func:`curl_field`, integrated with RK4 at step ``dt``.

    Parameters
    ----------
    starts : array_like, shape (n_demos, n_dims)
    target : array_like, shape (n_dims,), optional
        Defaults to the origin.
    dt : float
        Time step.
    n_steps : int
        Samples per demo.
    noise : float
        Standard deviation of Gaussian noise added to the velocities (the positions stay on the
        integrated path).
    random_state : int, optional
        Seed of the noise.
    **field_kwargs
        Passed to :func:`curl_field` (``rate``, ``max_angle``, ``radius``).
    """
    starts = as_array("starts", starts, 2, "(n_demos, n_dims)")
    target = np.zeros(starts.shape[1]) if target is None else as_array("target", target, 1, "(n_dims,)")
    rng = np.random.default_rng(random_state)

    def f(x):
        return curl_field(x, target, **field_kwargs)

    x = starts.copy()
    traj = np.empty((n_steps, *x.shape))
    for i in range(n_steps):
        traj[i] = x
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    t = dt * np.arange(n_steps)
    demos = []
    for j in range(starts.shape[0]):
        vel = f(traj[:, j]) + noise * rng.standard_normal(traj[:, j].shape)
        demos.append(Demo(traj[:, j], vel, t))
    return Demos(tuple(demos), target, "synthetic_nonlinear", {"noise": noise})


def synthetic_loop(n_demos: int = 5, duration: float = 3.0, n_steps: int = 301,
                   advance: float = 0.4, radius: float = 0.1, spread: float = 0.05,
                   noise: float = 0.0, random_state: int | None = 0) -> Demos:
    """Demos of a planar self-intersecting loop (one arch of a prolate trochoid) ending at rest
    at the origin.

    With ``c = advance / (2 pi)`` the path is ``p(th) = [c th - R sin th - advance / 2,
    R (1 + cos th)]`` for ``th`` from ``-pi`` to ``pi``, run with a minimum-jerk timing over
    ``duration``, so every demo starts and ends at rest; it crosses itself once because
    ``R > c``.  Each demo scales ``advance`` and ``R``
    by ``1 + spread N(0, 1)`` and rotates the path by ``spread`` radians times ``N(0, 1)``
    about the target.  First-order SEDS cannot follow it: at the crossing the path has two
    directions (paper Section V.C, Fig. 14).

    Parameters
    ----------
    noise : float
        Standard deviation of Gaussian noise added to the positions (data units, metres).
    n_demos : int
    duration : float
        Seconds per demo.
    n_steps : int
        Samples per demo.
    advance : float
        How far the loop's centre moves over a demo.
    radius : float
        Loop radius.
    spread : float
        Relative spread of each demo's ``advance`` and ``radius``, and the standard deviation
        of its rotation (radians).
    random_state : int, optional
        Seed of the spread and of the noise.

    Returns
    -------
    Demos
        Positions (n_steps, 2) in metres, finite-difference velocities, target at the origin.
    """
    rng = np.random.default_rng(random_state)
    t = np.linspace(0.0, duration, n_steps)
    tau = t / duration
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    demos = []
    for _ in range(n_demos):
        c, R = advance * (1 + spread * rng.standard_normal()), radius * (1 + spread * rng.standard_normal())
        angle = spread * rng.standard_normal()
        th = np.pi * (2 * s - 1)
        path = np.column_stack([c / (2 * np.pi) * th - R * np.sin(th) - c / 2, R * (1 + np.cos(th))])
        rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        pos = path @ rot.T + noise * rng.standard_normal(path.shape)
        demos.append(Demo.from_positions(pos, t))
    return Demos(tuple(demos), np.zeros(2), "synthetic_loop",
                 {"duration": duration, "advance": advance, "radius": radius, "noise": noise})
