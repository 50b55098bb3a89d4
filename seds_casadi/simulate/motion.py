"""What a controller meets during a rollout: a moving target, pushes, a velocity limit.

Used by :func:`~seds_casadi.simulate.rollout.rollout`:

- a **target** is fixed (an array), a function of time, or a sampled path
  (:class:`TargetPath`, linear between samples, held after the last); the learned field is
  translated with it, ``f(xi - xi*(t) + xi*_0)`` with ``xi*_0`` the model's own attractor
  (the paper's Figs. 7b and 11);
- a **push** (:class:`Push`) makes the state jump by ``jump`` at ``time``;
- a **velocity limit** scales every commanded velocity down to at most ``max_speed``.

The command-line forms (``--target-path FILE``, ``--push T:DX,DY``) are read here too.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from ..core.fileio import read_utf8
from ..core.types import PathLike

FF_REL_STEP = 1e-6  # feed-forward: central difference of the target, relative to its time scale


@dataclass(frozen=True)
class TargetPath:
    """A target sampled in time: linear interpolation, held before the first and after the last.

    Parameters
    ----------
    times : array_like, shape (n_points,)
        Strictly increasing.
    points : array_like, shape (n_points, n_dims)
    """

    times: np.ndarray
    points: np.ndarray

    def __post_init__(self):
        t = as_array("target path times", self.times, 1, "(n_points,)")
        p = as_array("target path points", self.points, 2, "(n_points, n_dims)")
        if p.shape[0] != t.shape[0] or t.shape[0] == 0:
            raise InputError(f"Expected target path times (n,) and points (n, d) with n >= 1, got "
                             f"{t.shape} and {p.shape}")
        if np.any(np.diff(t) <= 0):
            raise InputError("Expected strictly increasing target path times")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "points", p)

    @property
    def n_dims(self) -> int:
        return self.points.shape[1]

    @property
    def stop_time(self) -> float:
        """The time after which the target no longer moves."""
        return float(self.times[-1])

    def __call__(self, t: float) -> np.ndarray:
        """The target at time ``t``, shape (n_dims,)."""
        return np.array([np.interp(t, self.times, col) for col in self.points.T])


@dataclass(frozen=True)
class Target:
    """A target as :func:`~seds_casadi.simulate.rollout.rollout` uses it.

    Attributes
    ----------
    position : callable ``t -> (n_dims,)``
    start : ndarray, shape (n_dims,)
        ``position(0)``.
    stop_time : float
        From this time on the target does not move (0 for a fixed target).
    moving : bool
    """

    position: Callable[[float], np.ndarray]
    start: np.ndarray
    stop_time: float
    moving: bool

    def velocity(self, t: float) -> np.ndarray:
        """``d xi*/dt`` by a central difference (the feed-forward term), shape (n_dims,)."""
        if not self.moving:
            return np.zeros_like(self.start)
        h = FF_REL_STEP * max(1.0, self.stop_time, abs(t))
        return (self.position(t + h) - self.position(t - h)) / (2 * h)


def as_target(attractor, d: int, stop_time: float | None = None) -> Target:
    """A :class:`Target` from an array ``(d,)``, a callable ``t -> (d,)`` or a :class:`TargetPath`.

    A callable cannot say when it stops moving: ``stop_time`` (default 0) does.

    Parameters
    ----------
    attractor : array_like, callable or TargetPath
    d : int
    stop_time : float, optional
        When a callable target stops moving (default 0).
    """
    if isinstance(attractor, TargetPath):
        if attractor.n_dims != d:
            raise InputError(f"Expected a target path with {d} columns, got {attractor.n_dims}")
        stop = attractor.stop_time if stop_time is None else max(stop_time, attractor.stop_time)
        return Target(attractor, attractor(0.0), stop, True)
    if callable(attractor):
        x0 = as_array("attractor(0)", attractor(0.0), 1, f"({d},)")
        if x0.shape != (d,):
            raise InputError(f"Expected attractor(t) with shape ({d},), got {x0.shape}")

        def position(t, fn=attractor):
            return np.asarray(fn(t), float)

        return Target(position, x0, 0.0 if stop_time is None else float(stop_time), True)
    x = as_array("attractor", attractor, 1, f"({d},)")
    if x.shape != (d,):
        raise InputError(f"Expected attractor with shape ({d},), got {x.shape}")
    return Target(lambda t: x, x, 0.0 if stop_time is None else float(stop_time), False)


@dataclass(frozen=True)
class Push:
    """The state jumps by ``jump`` (shape (n_dims,)) at ``time``."""

    time: float
    jump: np.ndarray


def as_pushes(pushes, d: int) -> tuple[Push, ...]:
    """Pushes sorted by time from :class:`Push` objects or ``(time, jump)`` pairs."""
    out = []
    for i, p in enumerate(pushes or ()):
        t, jump = (p.time, p.jump) if isinstance(p, Push) else p
        jump = as_array(f"pushes[{i}] jump", jump, 1, f"({d},)")
        if jump.shape != (d,) or not (np.isfinite(t) and t >= 0):
            raise InputError(f"Expected pushes[{i}] as (time >= 0, jump of shape ({d},)), got "
                             f"time {t!r} and jump shape {jump.shape}")
        out.append(Push(float(t), jump))
    return tuple(sorted(out, key=lambda p: p.time))


def limit_speed(V: np.ndarray, max_speed: float | None) -> np.ndarray:
    """``V`` (n, d) with every row longer than ``max_speed`` scaled down to that length."""
    if max_speed is None:
        return V
    speed = np.linalg.norm(V, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(speed > max_speed, max_speed / speed, 1.0)
    return V * factor[:, None]


# ---------------------------------------------------------------- command-line forms
def parse_push(text: str, d: int) -> Push:
    """``"T:DX,DY[,DZ]"`` -> :class:`Push` (the ``--push`` option)."""
    try:
        t_text, jump_text = text.split(":")
        t = float(t_text)
        jump = np.array([float(v) for v in jump_text.split(",")])
    except ValueError:
        raise InputError(f"--push: expected T:DX,DY,... (a time, a colon, {d} comma-separated "
                         f"numbers), got {text!r}") from None
    if jump.shape != (d,) or not (np.isfinite(t) and t >= 0 and np.all(np.isfinite(jump))):
        raise InputError(f"--push {text!r}: expected a time >= 0 and {d} finite numbers like the "
                         f"model's dimension, got {jump.size}")
    return Push(t, jump)


def load_target_path(path: PathLike, d: int) -> TargetPath:
    """A target path from a CSV file with the header ``t,x1,..,xd`` (UTF-8, one row a sample)."""
    path = Path(path)
    text = read_utf8(path, "target path CSV")
    rows = list(csv.reader(io.StringIO(text)))
    want = ["t"] + [f"x{i + 1}" for i in range(d)]
    if not rows or [c.strip() for c in rows[0]] != want:
        got = rows[0] if rows else "an empty file"
        raise InputError(f"{path}: expected the header {','.join(want)} (the model has {d} "
                         f"dimensions), got {got}")
    body = [row for row in rows[1:] if row]
    for line, row in enumerate(body, start=2):
        if len(row) != d + 1:
            raise InputError(f"{path}: line {line}: expected {d + 1} values like the header, got "
                             f"{len(row)}")
    try:
        values = np.array([[float(c) for c in row] for row in body], float).reshape(-1, d + 1)
    except ValueError as exc:
        raise InputError(f"{path}: expected numbers in every row after the header ({exc})") from None
    if values.shape[0] == 0:
        raise InputError(f"{path}: expected at least one row after the header, got none")
    try:
        return TargetPath(values[:, 0], values[:, 1:])
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
