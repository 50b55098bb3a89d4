"""Demonstrations: the validated ``Demo`` / ``Demos`` containers, the default target, and the one
check of pooled samples ``(X, Xd, attractor)`` that every learner and check asks.

Without a target the mean of the demos' last points is used.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import DataWarning, InputError
from ..core.types import ArrayLike

ENDPOINT_SPREAD_REL = 0.05
"""Warn when a demo ends farther than this fraction of the data extent from the target."""


def check_times(t: np.ndarray) -> None:
    """Refuse time stamps that repeat or go back, naming the first such pair.

    Parameters
    ----------
    t : ndarray, shape (n_steps,)
    """
    steps = np.diff(t)
    bad = np.flatnonzero(~(steps > 0))
    if bad.size:
        i = int(bad[0])
        what = "a repeated time stamp" if steps[i] == 0 else "time going back"
        raise InputError(f"Expected strictly increasing times in a demo, got t[{i}] = {t[i]:g} and "
                         f"t[{i + 1}] = {t[i + 1]:g} ({what}); drop or fix the duplicate rows")


@dataclass(frozen=True)
class Demo:
    """One demonstration.

    Parameters
    ----------
    positions : ndarray, shape (n_steps, n_dims)
    velocities : ndarray, shape (n_steps, n_dims)
    times : ndarray, shape (n_steps,)
        Strictly increasing.
    """

    positions: np.ndarray
    velocities: np.ndarray
    times: np.ndarray

    def __post_init__(self):
        pos = as_array("positions", self.positions, 2, "(n_steps, n_dims)")
        vel = as_array("velocities", self.velocities, 2, "(n_steps, n_dims)")
        t = as_array("times", self.times, 1, "(n_steps,)")
        if vel.shape != pos.shape:
            raise InputError(f"Expected velocities with shape {pos.shape} like positions, got {vel.shape}")
        if t.shape != (pos.shape[0],):
            raise InputError(f"Expected times with shape ({pos.shape[0]},), got {t.shape}")
        if pos.shape[0] < 2:
            raise InputError(f"Expected a demo with at least 2 samples, got {pos.shape[0]}")
        if pos.shape[1] < 1:
            raise InputError(f"Expected positions with shape (n_steps, n_dims >= 1), got {pos.shape}")
        check_times(t)
        for name, value in (("positions", pos), ("velocities", vel), ("times", t)):
            object.__setattr__(self, name, value)

    @classmethod
    def from_positions(cls, positions: ArrayLike, times: ArrayLike | None = None, dt: float = 1.0,
                       smooth_window: int | None = None, smooth_order: int = 3) -> Demo:
        """Demo whose velocities are finite differences of the positions.

        Parameters
        ----------
        positions : array_like, shape (n_steps, n_dims)
        times : array_like, shape (n_steps,), optional
            Defaults to ``dt * arange(n_steps)``.
        smooth_window : int, optional
            Savitzky-Golay window (odd, uniform times only); ``None`` uses
            second-order central differences (``numpy.gradient``).
        """
        pos = as_array("positions", positions, 2, "(n_steps, n_dims)")
        t = dt * np.arange(pos.shape[0]) if times is None else as_array("times", times, 1, "(n_steps,)")
        if t.shape != (pos.shape[0],):
            raise InputError(f"Expected times with shape ({pos.shape[0]},), got {t.shape}")
        if pos.shape[0] < 2:
            raise InputError(f"Expected a demo with at least 2 samples, got {pos.shape[0]}")
        check_times(t)
        if smooth_window is None:
            vel = np.gradient(pos, t, axis=0)
        else:
            from scipy.signal import savgol_filter

            steps = np.diff(t)
            if np.ptp(steps) > 1e-9 * steps.mean():
                raise InputError("Savitzky-Golay smoothing needs uniformly spaced times")
            if smooth_window % 2 == 0 or smooth_window <= smooth_order or smooth_window > pos.shape[0]:
                raise InputError(
                    f"Expected an odd smooth_window in ({smooth_order}, {pos.shape[0]}], got {smooth_window}"
                )
            vel = savgol_filter(pos, smooth_window, smooth_order, deriv=1, delta=steps.mean(), axis=0)
        return cls(pos, vel, t)


@dataclass(frozen=True)
class Demos:
    """A set of demonstrations of one motion and its target.

    Parameters
    ----------
    demos : list of Demo
        All with the same ``n_dims``.
    target : ndarray, shape (n_dims,)
        The attractor ``xi*``.
    name : str
        A label used in reports and model files.
    meta : dict
        Provenance: the source, the LASA ``dt``, ``order = 2`` for state demos.
    """

    demos: tuple
    target: np.ndarray
    name: str = "demos"
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        demos = tuple(self.demos)
        if not demos:
            raise InputError("Expected at least one demo, got none")
        for i, demo in enumerate(demos):
            if not isinstance(demo, Demo):
                raise InputError(f"Expected Demo objects, demo {i} is {type(demo).__name__}")
        d = demos[0].positions.shape[1]
        for i, demo in enumerate(demos):
            if demo.positions.shape[1] != d:
                raise InputError(
                    f"Expected every demo with {d} dimensions like demo 0, demo {i} has "
                    f"{demo.positions.shape[1]}"
                )
        target = as_array("target", self.target, 1, f"({d},)")
        if target.shape != (d,):
            raise InputError(f"Expected target with shape ({d},), got {target.shape}")
        object.__setattr__(self, "demos", demos)
        object.__setattr__(self, "target", target)

    @classmethod
    def from_positions(cls, positions_list: list, target: ArrayLike | None = None, name: str = "demos",
                       **kwargs) -> Demos:
        """Demos from position arrays alone; see :meth:`Demo.from_positions` for ``kwargs``."""
        demos = [Demo.from_positions(p, **kwargs) for p in positions_list]
        return cls(tuple(demos), resolve_target(target, demos), name)

    @property
    def n_dims(self) -> int:
        return self.target.shape[0]

    @property
    def n_samples(self) -> int:
        return sum(demo.positions.shape[0] for demo in self.demos)

    @property
    def X(self) -> np.ndarray:
        """Pooled positions, shape (n_samples, n_dims)."""
        return np.vstack([demo.positions for demo in self.demos])

    @property
    def Xd(self) -> np.ndarray:
        """Pooled velocities, shape (n_samples, n_dims)."""
        return np.vstack([demo.velocities for demo in self.demos])

    @property
    def longest_duration(self) -> float:
        """The longest demo's duration (its last time minus its first)."""
        return max(float(demo.times[-1] - demo.times[0]) for demo in self.demos)

    def rescaled(self, length: float = 1.0, time: float = 1.0) -> Demos:
        """The same demos in other units: positions times ``length``, times times ``time``.

        Velocities become ``length / time`` times theirs. ``Demos.rescaled(1e-3)`` takes
        millimetres to metres; ``rescaled(1e3, 1 / 3600)`` takes mm, s to micrometres, hours.

        Parameters
        ----------
        length, time : float
            Positive factors.
        """
        for name, value in (("length", length), ("time", time)):
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"Expected {name} as a positive factor, got {value!r}")
        if self.meta.get("order") == 2:
            raise InputError("Expected position demos; rescale second-order states before "
                             "building them")
        demos = tuple(Demo(dm.positions * length, dm.velocities * (length / time), dm.times * time)
                      for dm in self.demos)
        return Demos(demos, self.target * length, self.name, dict(self.meta))

    def select(self, indices: list[int]) -> Demos:
        """The demos at ``indices`` (for train / test splits)."""
        try:
            chosen = tuple(self.demos[i] for i in indices)
        except IndexError:
            raise InputError(
                f"Expected demo indices in 0..{len(self.demos) - 1}, got {list(indices)}"
            ) from None
        return Demos(chosen, self.target, self.name, dict(self.meta))




# ------------------------------------------------------------------ pooled samples
def check_samples(X, Xd, attractor=None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Pooled positions and velocities as finite float arrays of one shape, and the attractor.

    Parameters
    ----------
    X, Xd : array_like, shape (n_samples, n_dims)
    attractor : array_like, shape (n_dims,), optional

    Returns
    -------
    X, Xd : ndarray, shape (n_samples, n_dims)
    attractor : ndarray, shape (n_dims,), or None when not given

    Raises
    ------
    InputError
        Naming the array, the expected shape and the received one.
    """
    X = as_array("X", X, 2, "(n_samples, n_dims)")
    Xd = as_array("Xd", Xd, 2, f"{X.shape} like X")
    if Xd.shape != X.shape:
        raise InputError(f"Expected Xd with shape {X.shape} like X, got {Xd.shape}")
    if attractor is not None:
        d = X.shape[1]
        attractor = as_array("attractor", attractor, 1, f"({d},)")
        if attractor.shape != (d,):
            raise InputError(f"Expected attractor with shape ({d},), got {attractor.shape}")
    return X, Xd, attractor


DEGENERATE_SPREAD = 1e-9
"""Positions or velocities whose spread (root of the summed variances) is at most this times
their root-mean-square size carry no information for a fit: relative, so units do not matter."""


def degenerate_problem(X: np.ndarray, Xd: np.ndarray, n_components: int | None = None) -> str | None:
    """What makes pooled samples unusable for a fit, found before EM, or ``None``.

    Each test is relative to the data's own size (the same demos in other units pass or fail
    alike), except the overflow test, which is the double range itself.

    Parameters
    ----------
    X, Xd : ndarray, shape (n_samples, n_dims)
        Finite positions and velocities.
    n_components : int, optional
        ``K``: as many distinct samples are needed.

    Returns
    -------
    str or None
        ``"what: expected X, got Y; what to do"``.
    """
    for name, A in (("positions", X), ("velocities", Xd)):
        with np.errstate(over="ignore", invalid="ignore"):
            squares = np.sum(np.square(A - A.mean(axis=0))) + np.sum(np.square(A))
        if not np.isfinite(squares):
            return (f"{name}: expected values whose squares are finite doubles (below about 1e150), "
                    f"got values up to {np.max(np.abs(A)):.3g}; rescale the data (other units)")
    for name, A, hint in (("velocities", Xd, "demos must move; record a motion that slows "
                           "down to the target, or give time stamps"),
                          ("positions", X, "demos must move through space")):
        problem = _spread_problem(name, A, hint)
        if problem is not None:
            return problem
    if n_components is not None:
        distinct = len(np.unique(np.hstack([X, Xd]), axis=0))
        if distinct < n_components:
            return (f"samples: expected at least K = {n_components} distinct samples for "
                    f"{n_components} components, got {distinct}; use a smaller K or more data")
    return None


def _spread_problem(name: str, A: np.ndarray, hint: str) -> str | None:
    """All zero, or one value repeated (spread <= DEGENERATE_SPREAD times the size)."""
    size = float(np.sqrt(np.mean(np.sum(A * A, axis=1))))
    spread = float(np.sqrt(np.sum(np.var(A, axis=0))))
    if size == 0.0:
        return f"{name}: expected {name} that are not all zero, got all zero; {hint}"
    if spread <= DEGENERATE_SPREAD * size:
        value = np.array2string(A.mean(axis=0), precision=3)
        return (f"{name}: expected {name} that vary (the fit needs their covariance), got "
                f"{value} at every sample (spread {spread / size:.1g} of their size); {hint}")
    return None


# ---------------------------------------------------------------------- target
def resolve_target(target, demos: list[Demo]):
    """The given target, or the mean of the demos' last points (dims checked by Demos)."""
    if target is not None:
        return target
    dims = {demo.positions.shape[1] for demo in demos}
    if len(dims) != 1:
        return np.zeros(0)  # Demos() reports the dimension mismatch
    return np.mean([demo.positions[-1] for demo in demos], axis=0)


def _extent(X: np.ndarray) -> float:
    """Diagonal of the bounding box of the positions ``X`` (n, d)."""
    return float(np.linalg.norm(np.ptp(X, axis=0)))


def warn_far_endpoints(demos: Demos, given: bool, source: str) -> None:
    """Warn (:class:`DataWarning`) when a demo ends farther than ``ENDPOINT_SPREAD_REL`` of
    the data extent from the target, saying which target is used and how to set it."""
    with np.errstate(over="ignore", invalid="ignore"):  # overflow: degenerate_problem says it
        extent = _extent(demos.X)
        ends = np.array([demo.positions[-1] for demo in demos.demos])
        dist = np.linalg.norm(ends - demos.target, axis=1)
    far = np.flatnonzero(dist > ENDPOINT_SPREAD_REL * extent)
    if extent == 0 or not np.isfinite(extent) or not far.size:
        return
    used = "given" if given else "the mean of the demos' end points"
    warnings.warn(
        f"{source}: demo(s) {', '.join(map(str, far))} end up to {dist.max() / extent:.2g} of the data "
        f"extent from the target (more than {ENDPOINT_SPREAD_REL:g}); the target used is "
        f"{np.array2string(demos.target, precision=4)} ({used}); set it with target = [...] in "
        "[data] of the problem file", DataWarning, stacklevel=4)


def origin_attractor(X: np.ndarray, stacklevel: int = 1) -> np.ndarray:
    """The origin as the attractor for pooled positions ``X`` (n, d) when none is given.

    Warns (:class:`DataWarning`) when no sample lies within ``ENDPOINT_SPREAD_REL`` of the
    data extent from the origin: then the data do not end there.

    Parameters
    ----------
    X : ndarray, shape (n_samples, n_dims)
    stacklevel : int
        The frame the warning points at: 1 is the direct caller, 2 its caller, ...
    """
    nearest = float(np.min(np.linalg.norm(X, axis=1)))
    extent = _extent(X)
    if extent > 0 and nearest > ENDPOINT_SPREAD_REL * extent:
        warnings.warn(
            f"no attractor given, so the origin is used, but the data do not end there: the nearest "
            f"sample is {nearest / extent:.2g} of the data extent away (more than "
            f"{ENDPOINT_SPREAD_REL:g}); pass attractor= or a Demos with its target",
            DataWarning, stacklevel=stacklevel + 1)
    return np.zeros(X.shape[1])
