"""Random loop tasks: position demos of a path that crosses itself once, from rest to rest.

A task is drawn from ``numpy.random.default_rng(seed)`` alone (:func:`random_loop_spec`), so
one seed is one task on every machine.  What varies between tasks:

- the size (the path's diameter, the largest distance between two of its points), log-uniform
  in 1 cm to 1 m, and the duration, log-uniform in 0.5 to 10 s;
- the shape: a chord from the start to the target with one loop on it, the loop's radius,
  where along the chord it sits and how quickly it is run, a bow of the chord, the loop's
  sense (left or right);
- the position (the target, uniform in a 2 m box) and the orientation (any in-plane angle;
  in 3-D a random plane, with a small bulge out of it);
- the timing along the arc length: minimum jerk, or a trapezoidal speed profile;
- 3 to 6 demos per task, each with its own size, duration, loop radius, loop position and
  rotation about the target (a few percent), all ending at the same target at rest;
- the sample rate (50 to 200 Hz) and Gaussian measurement noise on the positions
  (1e-4 to 1e-3 of the size); the velocities are then finite differences, as measured.

Every clean demo path crosses itself exactly once in the loop's plane (a draw that does not
is redrawn, from the same generator).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.exceptions import InputError
from .demos import Demo, Demos

SIZE_RANGE = (0.01, 1.0)
"""Path diameter, metres."""
DURATION_RANGE = (0.5, 10.0)
"""Demo duration, seconds."""
N_DEMOS_RANGE = (3, 6)
RATE_RANGE = (50.0, 200.0)
"""Sample rate, Hz."""
NOISE_RANGE = (1e-4, 1e-3)
"""Position noise standard deviation, relative to the size."""
TIMINGS = ("minimum-jerk", "trapezoidal")
VARIATION = 0.05
"""Relative spread of each demo's size, duration, loop radius and loop position; its
rotation about the target in radians."""
MIN_TURN = 0.03
"""Smallest radius of curvature of a path, relative to its diameter."""
_DENSE = 1500  # samples of a path for its diameter and crossings
_GRID = 20001  # samples of the heading integrated into a path
_MAX_DRAWS = 200


@dataclass(frozen=True)
class LoopShape:
    """One path of unit length by its heading along the arc length ``u`` in [0, 1].

    The heading turns by ``turn`` (about one full turn, radians) while ``u`` passes
    ``center +- width / 2`` (a quintic ramp, so the curvature is smooth and at most
    ``1.875 turn / width``), plus ``bow`` radians spread evenly over the path; straight
    lead-in and lead-out otherwise.  ``sense`` is +1 (left turns) or -1.  The path ends at
    the origin.
    """

    turn: float
    center: float
    width: float
    bow: float
    sense: float

    def heading(self, u: np.ndarray) -> np.ndarray:
        """The heading (radians) at arc-length fractions ``u``, shape (n,)."""
        ramp = _smoothstep((u - self.center) / self.width + 0.5)
        return self.sense * (self.turn * ramp + self.bow * (u - 0.5))

    def points(self, u: np.ndarray) -> np.ndarray:
        """The path at arc-length fractions ``u`` in [0, 1], shape (n, 2)."""
        grid = np.linspace(0.0, 1.0, _GRID)
        th = self.heading(grid)
        step = np.column_stack([np.cos(th), np.sin(th)])
        # trapezoidal cumulative integral of the unit tangent
        path = np.vstack([np.zeros(2), np.cumsum(0.5 * (step[1:] + step[:-1]), axis=0) / (_GRID - 1)])
        path -= path[-1]
        return np.column_stack([np.interp(u, grid, path[:, j]) for j in range(2)])


@dataclass(frozen=True)
class DemoSpec:
    """One demo of a task: its shape, its size (m), duration (s) and rotation (rad)."""

    shape: LoopShape
    size: float
    duration: float
    angle: float


@dataclass(frozen=True)
class LoopSpec:
    """Everything a loop task is made from (:func:`random_loop_spec`).

    Attributes
    ----------
    seed : int
    n_dims : int
        2, or 3 (the loop in a random plane).
    demos : tuple of DemoSpec
    target : ndarray, shape (n_dims,)
    plane : ndarray, shape (2, n_dims)
        Orthonormal rows: the loop's plane (the identity in 2-D).
    lift : float
        Out-of-plane bulge in 3-D, relative to the size.
    timing : str
        One of :data:`TIMINGS`.
    accel_share : float
        Trapezoidal timing: the share of the duration spent speeding up (and slowing down).
    rate : float
        Sample rate, Hz.
    noise : float
        Position noise standard deviation, metres.
    noise_seed : int
    """

    seed: int
    n_dims: int
    demos: tuple
    target: np.ndarray
    plane: np.ndarray
    lift: float
    timing: str
    accel_share: float
    rate: float
    noise: float
    noise_seed: int


# ------------------------------------------------------------------------ geometry
def _smoothstep(s: np.ndarray) -> np.ndarray:
    """Quintic 0 -> 1 ramp with zero first and second derivatives at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def crossing_count(path: np.ndarray) -> int:
    """Proper crossings between non-adjacent segments of a planar polyline.

    Parameters
    ----------
    path : ndarray, shape (n_points, 2)
    """
    P = np.asarray(path, float)
    p, r = P[:-1], np.diff(P, axis=0)
    lo, hi = np.minimum(P[:-1], P[1:]), np.maximum(P[:-1], P[1:])
    # candidate pairs i < j - 1 whose bounding boxes overlap; only these can cross
    box = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=-1)
    i, j = np.nonzero(np.triu(box, k=2))
    # p_i + s r_i = p_j + t r_j, a crossing when s and t are both strictly inside (0, 1)
    dp, ri, rj = p[j] - p[i], r[i], r[j]
    den = ri[:, 0] * rj[:, 1] - ri[:, 1] * rj[:, 0]
    safe = np.where(den == 0, 1.0, den)
    s = (dp[:, 0] * rj[:, 1] - dp[:, 1] * rj[:, 0]) / safe
    t = (dp[:, 0] * ri[:, 1] - dp[:, 1] * ri[:, 0]) / safe
    return int(np.count_nonzero((den != 0) & (s > 0) & (s < 1) & (t > 0) & (t < 1)))


def _diameter(points: np.ndarray) -> float:
    """Largest distance between two of ``points`` (n, 2)."""
    from scipy.spatial.distance import pdist

    return float(np.max(pdist(points[:: max(1, len(points) // 500)])))


def plane_path(spec: DemoSpec, u: np.ndarray) -> np.ndarray:
    """A demo's path in the loop's plane, in metres relative to the target, shape (n, 2).

    The unit-length shape, scaled to the demo's diameter and rotated by its angle.

    Parameters
    ----------
    spec : DemoSpec
    u : ndarray, shape (n,)
        Arc-length fractions in [0, 1].
    """
    c, s = np.cos(spec.angle), np.sin(spec.angle)
    rot = np.array([[c, -s], [s, c]])
    return spec.shape.points(u) @ rot.T * path_length(spec)


def path_length(spec: DemoSpec) -> float:
    """The length (m) of a demo's path: the unit-length shape scaled to the demo's diameter."""
    return spec.size / _diameter(spec.shape.points(np.linspace(0.0, 1.0, _DENSE)))


# ------------------------------------------------------------------------ timing
def timing_profile(tau: np.ndarray, timing: str, accel_share: float = 0.25) -> np.ndarray:
    """Fraction of the path covered at normalised times ``tau`` in [0, 1], shape (n,).

    ``"minimum-jerk"``: ``10 tau^3 - 15 tau^4 + 6 tau^5``; ``"trapezoidal"``: constant
    acceleration for ``accel_share`` of the duration, constant speed, constant deceleration.
    Both start and end at rest.

    Parameters
    ----------
    tau : array_like, shape (n,)
        Normalised times, clipped to [0, 1].
    timing : {"minimum-jerk", "trapezoidal"}
    accel_share : float
        The trapezoid's acceleration (and deceleration) phase, a fraction of the duration.
    """
    tau = np.clip(np.asarray(tau, float), 0.0, 1.0)
    if timing == "minimum-jerk":
        return tau**3 * (10 - 15 * tau + 6 * tau**2)
    if timing != "trapezoidal":
        raise InputError(f"Expected a timing in {TIMINGS}, got {timing!r}")
    a = accel_share
    peak = 1.0 / (1.0 - a)  # speed at cruise, so that the area under the profile is 1
    rising = peak * tau**2 / (2 * a)
    falling = 1.0 - peak * (1.0 - tau) ** 2 / (2 * a)
    return np.where(tau < a, rising, np.where(tau > 1 - a, falling, peak * (tau - a / 2)))


# ------------------------------------------------------------------------ drawing
def _log_uniform(rng, low: float, high: float) -> float:
    return float(np.exp(rng.uniform(np.log(low), np.log(high))))


def _draw_shape(rng) -> LoopShape:
    width = rng.uniform(0.5, 0.9)
    slack = (1.0 - width) / 2  # the lead-in and lead-out together
    return LoopShape(turn=rng.uniform(1.7 * np.pi, 2.4 * np.pi),
                     center=0.5 + rng.uniform(-0.6, 0.6) * slack, width=width,
                     bow=rng.uniform(-1.0, 1.0), sense=float(rng.choice([-1.0, 1.0])))


def _vary(rng, shape: LoopShape, size: float, duration: float, angle: float) -> DemoSpec:
    """One demo's spread around the task's nominal shape, within the size and duration ranges."""
    e = VARIATION * rng.uniform(-1, 1, 6)
    # the heading's spread is smaller: it swings the whole lead-in about the target
    varied = LoopShape(shape.turn * (1 + 0.3 * e[0]), shape.center + 0.3 * e[1], shape.width * (1 + e[2]),
                       shape.bow, shape.sense)
    return DemoSpec(varied, float(np.clip(size * (1 + e[3]), *SIZE_RANGE)),
                    float(np.clip(duration * (1 + e[4]), *DURATION_RANGE)), float(angle + e[5]))


def _acceptable(spec: DemoSpec) -> bool:
    """One crossing, and no turn tighter than :data:`MIN_TURN` of the diameter."""
    shape = spec.shape
    points = shape.points(np.linspace(0.0, 1.0, _DENSE))
    tightest = 1.0 / (1.875 * shape.turn / shape.width + abs(shape.bow))  # of the unit length
    return crossing_count(points[::5]) == 1 and tightest >= MIN_TURN * _diameter(points)


def _draw_demos(rng) -> tuple:
    """The task's demos; a draw whose paths do not all cross themselves once is redrawn."""
    size, duration = _log_uniform(rng, *SIZE_RANGE), _log_uniform(rng, *DURATION_RANGE)
    angle = rng.uniform(0, 2 * np.pi)
    n = int(rng.integers(N_DEMOS_RANGE[0], N_DEMOS_RANGE[1] + 1))
    for _ in range(_MAX_DRAWS):
        shape = _draw_shape(rng)
        demos = tuple(_vary(rng, shape, size, duration, angle) for _ in range(n))
        if all(_acceptable(d) for d in demos):
            return demos
    raise RuntimeError("no loop with one crossing drawn")  # pragma: no cover


def _draw_plane(rng, n_dims: int) -> np.ndarray:
    if n_dims == 2:
        return np.eye(2)
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    return q[:, :2].T.copy()


def random_loop_spec(seed: int, n_dims: int = 2) -> LoopSpec:
    """The parameters of loop task ``seed`` (see the module docstring for the ranges).

    Parameters
    ----------
    seed : int
        Seed of ``numpy.random.default_rng``; everything is drawn from it.
    n_dims : {2, 3}
        A planar loop, or one in a random plane of 3-D space.
    """
    if n_dims not in (2, 3):
        raise InputError(f"Expected n_dims 2 or 3, got {n_dims!r}")
    rng = np.random.default_rng(seed)
    demos = _draw_demos(rng)
    target = rng.uniform(-1.0, 1.0, n_dims)
    plane = _draw_plane(rng, n_dims)
    lift = rng.uniform(-0.1, 0.1) if n_dims == 3 else 0.0
    timing = str(rng.choice(TIMINGS))
    accel_share = rng.uniform(0.1, 0.4)
    rate = rng.uniform(*RATE_RANGE)
    noise = _log_uniform(rng, *NOISE_RANGE) * float(np.mean([d.size for d in demos]))
    return LoopSpec(seed, n_dims, demos, target, plane, float(lift), timing, float(accel_share),
                    float(rate), float(noise), int(rng.integers(2**31)))


# ------------------------------------------------------------------------ demos
def demo_positions(spec: LoopSpec, i: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Clean positions of demo ``i``, their times and the path length (m).

    Returns
    -------
    positions : ndarray, shape (n_steps, n_dims)
    times : ndarray, shape (n_steps,)
    length : float
    """
    demo = spec.demos[i]
    n = max(int(round(demo.duration * spec.rate)) + 1, 51)
    t = np.linspace(0.0, demo.duration, n)
    u = timing_profile(t / demo.duration, spec.timing, spec.accel_share)
    length = path_length(demo)
    pos = plane_path(demo, u) @ spec.plane
    if spec.n_dims == 3:
        normal = np.cross(spec.plane[0], spec.plane[1])
        pos = pos + np.outer(spec.lift * demo.size * np.sin(np.pi * u), normal)
    return pos + spec.target, t, length


def loop_demos(spec: LoopSpec, noise: bool = True) -> Demos:
    """The demos of a task: noisy positions and their finite-difference velocities.

    Parameters
    ----------
    spec : LoopSpec
    noise : bool
        False: the clean positions, velocities by finite differences of them.

    Returns
    -------
    Demos
        ``meta``: ``seed``, ``n_dims``, ``size`` and ``duration`` (the demos' means),
        ``sizes``, ``durations`` and ``path_lengths`` (per demo, clean), ``path_length``
        (their mean), ``timing``, ``rate``, ``noise`` (m), ``plane`` (2 x n_dims rows).
    """
    rng = np.random.default_rng(spec.noise_seed)
    demos, lengths = [], []
    for i in range(len(spec.demos)):
        pos, t, length = demo_positions(spec, i)
        if noise:
            pos = pos + spec.noise * rng.standard_normal(pos.shape)
        demos.append(Demo.from_positions(pos, t))
        lengths.append(length)
    meta = {"seed": spec.seed, "n_dims": spec.n_dims,
            "size": float(np.mean([d.size for d in spec.demos])),
            "duration": float(np.mean([d.duration for d in spec.demos])),
            "sizes": [d.size for d in spec.demos], "durations": [d.duration for d in spec.demos],
            "path_lengths": lengths, "path_length": float(np.mean(lengths)),
            "timing": spec.timing, "rate": spec.rate, "noise": spec.noise if noise else 0.0,
            "plane": spec.plane.tolist()}
    return Demos(tuple(demos), spec.target.copy(), f"loop_task_{spec.seed}", meta)


def random_loop_task(seed: int, n_dims: int = 2, noise: bool = True) -> Demos:
    """Loop task ``seed``: :func:`loop_demos` of :func:`random_loop_spec`.

    Parameters
    ----------
    seed : int
    n_dims : {2, 3}
    noise : bool
        False: the same task without measurement noise.

    Examples
    --------
    >>> demos = random_loop_task(0)
    >>> demos.n_dims, 3 <= len(demos.demos) <= 6
    (2, True)
    """
    return loop_demos(random_loop_spec(seed, n_dims), noise)
