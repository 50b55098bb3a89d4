"""Speed and stiffness of a field over the whole data box, not only along the demos.

A component collapsed onto a few samples can give a certified field speeds far above the
demos' and local rates that no fixed-step controller can integrate. Both are measured here,
on samples of the data box and of the demos: the peak speed against the demos' peak, and the
largest spectral radius of the Jacobian with the explicit-Euler step it allows.
"""

from __future__ import annotations

import numpy as np

from .evidence import box_samples, jacobian_function
from .tolerances import SPEED_BOX_SAMPLES, SPEED_SPIKE_FACTOR, STIFFNESS_SAMPLES


def euler_step_limit(spectral_radius: float) -> float:
    """The explicit-Euler step a local rate allows: ``2 / rho`` (``|1 + h lambda| <= 1`` for a real
    ``lambda = -rho``; inf for ``rho = 0``).

    >>> euler_step_limit(200.0)
    0.01
    """
    return 2.0 / spectral_radius if spectral_radius > 0 else float("inf")


def euler_rate_limit(step: float) -> float:
    """The largest real rate explicit Euler at ``step`` keeps stable: ``2 / step``.

    >>> euler_rate_limit(0.01)
    200.0
    """
    return 2.0 / step


def _sample_points(lo, hi, demos, n: int, seed: int) -> np.ndarray:
    pts = box_samples(lo, hi, n, seed)
    if demos is not None:
        pts = np.vstack([pts, demos.X])
    return pts


def speed_and_stiffness(field, lo: np.ndarray, hi: np.ndarray, demos, length: float,
                        seed: int = 0, control_period: float | None = None) -> dict:
    """Peak speed and Jacobian spectral radius over the data box ``[lo, hi]`` and the demos.

    Parameters
    ----------
    field : callable, (n, d) -> (n, d)
    lo, hi : ndarray, shape (d,)
        The data box.
    demos : Demos, optional
        Their peak speed is the yardstick; their sample times give the default step.
    length : float
        The data extent (the finite-difference scale of the Jacobian).
    seed : int
        Seed of the Sobol samples (outside 2-D).
    control_period : float, optional
        The step the model must be stable under with explicit Euler; default the demos' median
        sample interval.

    Returns
    -------
    dict
        ``peak_speed``, ``location``, ``demo_peak_speed``, ``peak_ratio``; ``spectral_radius``
        (1/time) and ``euler_step_max`` (time); ``control_period`` and where it came from;
        ``flags``: the warnings (empty when both are within bounds).
    """
    X = _sample_points(lo, hi, demos, SPEED_BOX_SAMPLES, seed)
    with np.errstate(all="ignore"):
        speed = np.linalg.norm(np.asarray(field(X), float), axis=1)
    speed = np.where(np.isfinite(speed), speed, np.inf)
    i = int(np.argmax(speed))
    out = {"peak_speed": float(speed[i]), "location": X[i].tolist(), "demo_peak_speed": None,
           "peak_ratio": None, "speed_factor": SPEED_SPIKE_FACTOR}
    if demos is not None:
        peak = float(np.max(np.linalg.norm(demos.Xd, axis=1)))
        out.update(demo_peak_speed=peak, peak_ratio=float(speed[i] / peak) if peak > 0 else None)
    out.update(_stiffness(field, lo, hi, demos, length, seed))
    out["control_period"], out["control_period_source"] = _control_period(control_period, demos)
    out["flags"] = stiffness_flags(out)
    return out


def _stiffness(field, lo, hi, demos, length, seed) -> dict:
    Xj = _sample_points(lo, hi, None, STIFFNESS_SAMPLES, seed + 7)
    if demos is not None:  # the demos' own points, thinned to the same budget
        Xd = demos.X[:: max(demos.X.shape[0] // STIFFNESS_SAMPLES, 1)]
        Xj = np.vstack([Xj, Xd])
    with np.errstate(all="ignore"):
        eig = np.linalg.eigvals(jacobian_function(field, length)(Xj))
    finite = np.all(np.isfinite(eig), axis=1)
    radius = np.where(finite, np.max(np.abs(np.where(np.isfinite(eig), eig, 0)), axis=1), np.inf)
    j = int(np.argmax(radius))
    return {"spectral_radius": float(radius[j]), "stiff_location": Xj[j].tolist(),
            "euler_step_max": euler_step_limit(float(radius[j]))}


def _control_period(control_period, demos) -> tuple[float | None, str]:
    if control_period is not None:
        return float(control_period), "given"
    if demos is None:
        return None, "none"
    steps = np.concatenate([np.diff(demo.times) for demo in demos.demos])
    return float(np.median(steps)), "the demos' median sample interval"


def stiffness_flags(stats: dict) -> list:
    """The warnings of :func:`speed_and_stiffness`'s statistics (pure)."""
    flags = []
    ratio = stats.get("peak_ratio")
    if ratio is not None and ratio > stats["speed_factor"]:
        flags.append(f"peak speed {stats['peak_speed']:.4g} in the data box is {ratio:.3g}x the "
                     f"demos' peak speed {stats['demo_peak_speed']:.4g} (flagged above "
                     f"{stats['speed_factor']:g}x)")
    h = stats.get("control_period")
    if h is not None and stats["euler_step_max"] < h:
        flags.append(f"explicit Euler at step {h:.3g} ({stats['control_period_source']}) is unstable "
                     f"where the Jacobian's spectral radius reaches {stats['spectral_radius']:.4g} "
                     f"1/time; steps up to {stats['euler_step_max']:.3g} are stable")
    return flags
