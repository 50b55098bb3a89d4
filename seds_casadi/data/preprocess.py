"""Preprocessing of demonstrations, in one fixed order (docs/design.md section 8): velocities from
the full-rate positions, subsampling, trimming slow ends, shifting to the target, zeroing the
last velocity, and the second-order states."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.checks import check_positive_int
from ..core.exceptions import InputError
from ..core.params import Nothing, Options, Real, check
from ..model.gmm import check_order
from .demos import Demo, Demos
from .states import accelerations, state_demos

VELOCITY_METHODS = ("finite-difference", "savgol")
DEFAULT_SAVGOL_ORDER = 3


# ------------------------------------------------------------------ preprocess
def preprocess(demos: Demos, subsample: int = 1, trim_speed: float | None = None,
               shift_to_target: bool = False, zero_final_velocity: bool = False,
               velocity: str | None = None, window: int | None = None,
               order: int | None = None, motion_order: int = 1) -> Demos:
    """Apply the optional preprocessing steps, in this order.

    1. ``velocity``: recompute the velocities from the full-rate positions (and, for
    ``motion_order = 2``, the accelerations, by the same method);
    2. ``subsample``; 3. ``trim_speed``; 4. ``shift_to_target``; 5. ``zero_final_velocity``;
    6. for ``motion_order = 2``, the state demos ``[x; v]`` with data ``[v; a]``
    (:func:`seds_casadi.data.states.state_demos`).

    Differentiating before subsampling uses every sample; with noisy positions choose
    ``"savgol"`` (a Savitzky-Golay fit smooths and differentiates in one step), since plain
    differences of noisy samples give noisy speeds that ``trim_speed`` then misreads.

    Parameters
    ----------
    velocity : {"finite-difference", "savgol"}, optional
        ``None`` keeps the demos' velocities (given in the file, or finite differences of
        the positions when the file has none); ``"finite-difference"`` is second-order
        central differences (``numpy.gradient`` over the times).
    window : int, optional
        Savitzky-Golay window in samples (odd, more than ``order``); required for ``"savgol"``.
    order : int, optional
        Savitzky-Golay polynomial order (default 3); ``"savgol"`` only.
    subsample : int
        Keep every ``subsample``-th sample, starting with the first.
    trim_speed : float, optional
        Drop the leading and trailing samples of each demo whose speed is below this.
    shift_to_target : bool
        Translate each demo so that its last point is the target.
    zero_final_velocity : bool
        Set each demo's last velocity to zero (and, for ``motion_order = 2``, its last
        acceleration).
    motion_order : {1, 2}
        The problem file's ``[data] order``: 2 returns second-order state demos (``2 d``
        dimensions, target ``[x*; 0]``).  Accelerations are ``numpy.gradient`` of the
        velocities over the times (the velocities given, or ``"finite-difference"``), or, with
        ``"savgol"``, the second derivative of the same Savitzky-Golay fit (``order >= 2``).
        Not to be confused with ``order``, the Savitzky-Golay polynomial order.
    """
    motion_order = check_order(motion_order, "motion_order")
    subsample = check_positive_int("subsample", subsample)
    check("trim_speed", trim_speed, (Real(0), Nothing()))
    window, order = _check_velocity_options(velocity, window, order)
    if motion_order == 2 and velocity == "savgol" and order < 2:
        raise InputError(f"Expected a Savitzky-Golay order >= 2 for accelerations (motion order 2), "
                         f"got {order}")
    steps = _Steps(subsample, trim_speed, shift_to_target, zero_final_velocity, velocity, window,
                   order, motion_order)
    out, accs = [], []
    for i, demo in enumerate(demos.demos):
        demo, acc = _preprocess_demo(demo, steps, f"demo {i} of {demos.name!r}", demos.target)
        out.append(demo)
        accs.append(acc)
    result = Demos(tuple(out), demos.target, demos.name, dict(demos.meta))
    return state_demos(result, accs) if motion_order == 2 else result


@dataclass(frozen=True)
class _Steps:
    """:func:`preprocess`'s settings, checked."""

    subsample: int
    trim_speed: float | None
    shift_to_target: bool
    zero_final_velocity: bool
    velocity: str | None
    window: int | None
    order: int | None
    motion_order: int


def _preprocess_demo(demo: Demo, steps: _Steps, label: str, target) -> tuple[Demo, np.ndarray]:
    """One demo through :func:`preprocess`'s steps: the demo and its accelerations (n_steps, d)
    (its velocities again for a first-order motion, unused)."""
    if steps.velocity is not None:
        demo = _differentiate(demo, steps.velocity, steps.window, steps.order, label)
    acc = (_accelerate(demo, steps.velocity, steps.window, steps.order) if steps.motion_order == 2
           else demo.velocities)
    every = steps.subsample
    pos, vel, t, acc = demo.positions[::every], demo.velocities[::every], demo.times[::every], acc[::every]
    if len(pos) < 2:
        raise InputError(f"{label}: subsample = {every}: expected a step that keeps at least 2 of "
                         f"its {len(demo.positions)} samples, got {len(pos)} kept")
    if steps.trim_speed is not None:
        speed = np.linalg.norm(vel, axis=1)
        moving = np.flatnonzero(speed >= steps.trim_speed)
        if moving.size < 2:
            raise InputError(f"{label}: trim_speed = {steps.trim_speed:g}: expected at least 2 "
                             f"samples at least this fast, got {moving.size} (the fastest moves at "
                             f"{speed.max():.3g})")
        sl = slice(moving[0], moving[-1] + 1)
        pos, vel, t, acc = pos[sl], vel[sl], t[sl], acc[sl]
    if steps.shift_to_target:
        pos = pos - pos[-1] + target
    if steps.zero_final_velocity:
        vel, acc = vel.copy(), acc.copy()
        vel[-1], acc[-1] = 0.0, 0.0
    return Demo(pos, vel, t), acc


def _accelerate(demo: Demo, velocity: str | None, window, order) -> np.ndarray:
    """Accelerations (n_steps, d) of a full-rate demo by the configured differentiation."""
    if velocity != "savgol":
        return accelerations(demo)
    from scipy.signal import savgol_filter

    step = float(np.mean(np.diff(demo.times)))
    return savgol_filter(demo.positions, window, order, deriv=2, delta=step, axis=0)


def _check_velocity_options(velocity, window, order) -> tuple[int | None, int | None]:
    check("velocity", velocity, (Options(VELOCITY_METHODS), Nothing()))
    if velocity != "savgol":
        if window is not None or order is not None:
            raise InputError(f"Expected window and order only with velocity 'savgol', got velocity "
                             f"{velocity!r}")
        return None, None
    order = DEFAULT_SAVGOL_ORDER if order is None else check_positive_int("order", order)
    if window is None:
        raise InputError("Expected a window (odd number of samples) for velocity 'savgol', got none")
    window = check_positive_int("window", window)
    if window % 2 == 0 or window <= order:
        raise InputError(f"Expected an odd window > order = {order}, got {window}")
    return window, order


def _differentiate(demo: Demo, velocity: str, window, order, label: str) -> Demo:
    if velocity == "savgol" and window > demo.positions.shape[0]:
        raise InputError(f"{label}: expected a window of at most its {demo.positions.shape[0]} "
                         f"samples, got {window}")
    try:
        return Demo.from_positions(demo.positions, demo.times, smooth_window=window,
                                   smooth_order=order or DEFAULT_SAVGOL_ORDER)
    except InputError as exc:
        raise InputError(f"{label}: {exc}") from None
