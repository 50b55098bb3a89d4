"""Shooting grids of the rollout term (:mod:`seds_casadi.nlp.rollout`): the windows cut from
the demos, their NLP parameter vector, and the fixed-step numpy rollout on a grid that the
symbolic one is checked against (and that the refinement's guard runs)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core.exceptions import InputError
from ..model.gmm import GMM

INTEGRATORS = ("euler", "rk4")
"""Fixed-step integrators of the shooting windows: explicit Euler or classic RK4."""


# ------------------------------------------------------------------ parameter vector
@dataclass(frozen=True)
class WindowVector:
    """The rollout term's NLP parameters: ``[vec X0 (d x W), vec DT (H x W), vec Y (d H x W),
    vec C (H x W)]``, the start, step sizes, targets and the square roots of the weights of
    ``W`` windows of ``H`` steps.

    Parameters
    ----------
    n_dims, n_windows, horizon : int
        ``d``, ``W`` and ``H``.
    """

    n_dims: int
    n_windows: int
    horizon: int

    def __post_init__(self):
        for name in ("n_dims", "n_windows", "horizon"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise InputError(f"Expected {name} as an integer >= 1, got {value!r}")

    @property
    def size(self) -> int:
        d, W, H = self.n_dims, self.n_windows, self.horizon
        return W * (d + 2 * H + d * H)

    def split(self, p):
        """``(X0 (d, W), DT (H, W), Y (d H, W), C (H, W))`` views of a symbolic ``p``."""
        d, W, H = self.n_dims, self.n_windows, self.horizon
        cuts = np.cumsum([0, d * W, H * W, d * H * W, H * W])
        rows = (d, H, d * H, H)
        return tuple(ca.reshape(p[int(a):int(b)], r, W)
                     for a, b, r in zip(cuts[:-1], cuts[1:], rows, strict=True))

    def assemble(self, starts: np.ndarray, steps: np.ndarray, targets: np.ndarray,
                 weights: np.ndarray) -> np.ndarray:
        """Numeric ``p`` from ``starts (W, d)``, ``steps (W, H)``, ``targets (W, H, d)`` and
        ``weights (W, H)``."""
        d, W, H = self.n_dims, self.n_windows, self.horizon
        shapes = {"starts": (W, d), "steps": (W, H), "targets": (W, H, d), "weights": (W, H)}
        arrays = {"starts": starts, "steps": steps, "targets": targets, "weights": weights}
        for name, shape in shapes.items():
            if np.shape(arrays[name]) != shape:
                raise InputError(f"Expected {name} with shape {shape}, got {np.shape(arrays[name])}")
        arrays["weights"] = np.sqrt(np.asarray(weights, float))  # p holds their square roots
        return np.concatenate([np.asarray(arrays[n], float).ravel() for n in shapes])


def shooting_windows(positions: list, times: list, subsample: int = 1,
                     horizon: int | None = None, stride: int | None = None) -> tuple:
    """The windows of a set of demos, as arrays for :meth:`WindowVector.assemble`.

    Parameters
    ----------
    positions : list of ndarray, each (n_steps_i, n_dims)
        Each demo's positions (the units the NLP uses).
    times : list of ndarray, each (n_steps_i,)
        Strictly increasing time stamps, same units.
    subsample : int
        The time grid keeps every ``subsample``-th sample (and each demo's last one).
    horizon : int, optional
        Steps per window on that grid; ``None``: one window per demo from its start (single
        shooting).
    stride : int, optional
        Grid points between window starts (default ``horizon``).

    Returns
    -------
    starts (W, d), steps (W, H), targets (W, H, d), weights (W, H) : ndarray
        The weights are one over the number of compared points, 0 on padding.
    """
    grids = []
    for pos, t in zip(positions, times, strict=True):
        idx = np.arange(0, len(t), subsample)
        idx = idx if idx[-1] == len(t) - 1 else np.append(idx, len(t) - 1)
        grids.append((np.asarray(pos, float)[idx], np.asarray(t, float)[idx]))
    H = max(len(t) - 1 for _, t in grids) if horizon is None else int(horizon)
    step = H if (stride is None or horizon is None) else int(stride)
    rows = [_window(pos, t, i, H) for pos, t in grids for i in range(0, len(t) - 1, step)]
    starts, steps, targets, mask = (np.array(a) for a in zip(*rows, strict=True))
    return starts, steps, targets, mask / mask.sum()


def _window(pos: np.ndarray, t: np.ndarray, i: int, H: int) -> tuple:
    """One window from grid point ``i``: ``H`` steps, padded with ``dt = 0`` past the end."""
    n = min(H, len(t) - 1 - i)
    steps, targets, mask = np.zeros(H), np.repeat(pos[i + n][None], H, axis=0), np.zeros(H)
    steps[:n] = np.diff(t[i:i + n + 1])
    targets[:n] = pos[i + 1:i + n + 1]
    mask[:n] = 1.0
    return pos[i], steps, targets, mask


# ------------------------------------------------------------------ numpy reference
def numpy_rollout(model: GMM, x0, times, integrator: str = "rk4") -> np.ndarray:
    """Fixed-step rollouts of ``model.velocity`` on a time grid (the reference of
    :func:`trajectory_function`).

    Parameters
    ----------
    model : GMM
    x0 : array_like, shape (n_dims,) or (n_starts, n_dims)
    times : array_like, shape (n_steps,) or (n_starts, n_steps)
        Non-decreasing (a step of 0 stays put: padding); one step per interval; a grid per
        start when 2-D.
    integrator : {"euler", "rk4"}

    Returns
    -------
    ndarray, shape (n_steps, n_dims) or (n_steps, n_starts, n_dims)
        The states at ``times`` (the first is ``x0``).
    """
    if integrator not in INTEGRATORS:
        raise InputError(f"Expected integrator in {INTEGRATORS}, got {integrator!r}")
    x0 = np.asarray(x0, float)
    x = np.atleast_2d(x0)
    out = [x]
    f = model.velocity
    steps = np.diff(np.asarray(times, float), axis=-1)
    for dt in (steps if steps.ndim == 1 else steps.T[:, :, None]):
        k1 = f(x)
        if integrator == "euler":
            x = x + dt * k1
        else:
            k2 = f(x + 0.5 * dt * k1)
            k3 = f(x + 0.5 * dt * k2)
            k4 = f(x + dt * k3)
            x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x)
    out = np.array(out)
    return out[:, 0] if x0.ndim == 1 else out
