"""Second-order demonstrations (paper Section V.C, eq. 24-25): the state ``xi = [x; v]``, the
data ``[v; a]``.

A second-order motion ``a = g(x, v)`` is learned as a first-order SEDS on the ``2 d``
dimensional state ``xi = [x; v]`` with target ``[x*; 0]`` (:mod:`seds_casadi.fit.second_order`).
This module builds the state demos and reads positions back out of states.
"""

from __future__ import annotations

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from .demos import Demo, Demos


def accelerations(demo: Demo) -> np.ndarray:
    """Finite differences (``numpy.gradient`` over the times) of a demo's velocities, (n_steps, d)."""
    return np.gradient(demo.velocities, demo.times, axis=0)


def state_demo(demo: Demo, acc: np.ndarray | None = None) -> Demo:
    """The demo with state ``[x; v]`` (n_steps, 2 d) and derivative ``[v; a]`` (n_steps, 2 d).

    ``acc`` (n_steps, d) defaults to :func:`accelerations`.

    Parameters
    ----------
    demo : Demo
        A position demo.
    acc : ndarray, shape (n_steps, d), optional
        Its accelerations (default: :func:`accelerations`).
    """
    shape = str(demo.velocities.shape)
    acc = accelerations(demo) if acc is None else as_array("accelerations", acc, 2, shape)
    if acc.shape != demo.velocities.shape:
        raise InputError(f"Expected accelerations with shape {demo.velocities.shape}, got {acc.shape}")
    return Demo(np.hstack([demo.positions, demo.velocities]), np.hstack([demo.velocities, acc]),
                demo.times)


def is_state_demos(demos: Demos) -> bool:
    """Whether ``demos`` already holds second-order states (``meta["order"] == 2``)."""
    return demos.meta.get("order") == 2


def state_demos(demos: Demos, accs: list | None = None) -> Demos:
    """Second-order state demos: ``[x; v]`` and ``[v; a]`` per demo, target ``[x*; 0]``.

    Parameters
    ----------
    demos : Demos
        Position demos (d dimensions) with their velocities.
    accs : list of ndarray, each (n_steps_i, d), optional
        Accelerations per demo; default finite differences of the velocities.

    Returns
    -------
    Demos
        ``n_dims = 2 d``; ``meta`` gains ``order = 2`` and ``position_dims = d``.
    """
    if is_state_demos(demos):
        raise InputError("Expected position demos, got demos that already hold [x; v] states")
    accs = [None] * len(demos.demos) if accs is None else list(accs)
    out = tuple(state_demo(demo, acc) for demo, acc in zip(demos.demos, accs, strict=True))
    target = np.concatenate([demos.target, np.zeros(demos.n_dims)])
    return Demos(out, target, demos.name, dict(demos.meta, order=2, position_dims=demos.n_dims))


def split_state(X, d: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(x, v)`` of states ``X`` (n, 2 d): the first and the last ``d`` columns.

    Parameters
    ----------
    X : array_like, shape (n, 2 d)
    d : int, optional
        The position dimension (default: half the columns).
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if X.shape[1] % 2:
        raise InputError(f"Expected second-order states with an even number of columns, got {X.shape}")
    d = X.shape[1] // 2 if d is None else d
    return X[:, :d], X[:, d:]


def positions(trajectory) -> np.ndarray:
    """The positions (first half of the columns) of a state trajectory (n_steps, 2 d)."""
    return split_state(trajectory)[0]


def state_target(attractor, d2: int) -> np.ndarray:
    """The ``2 d`` target from a position target ``(d,)`` or a state target ``(2 d,)``, ``v* = 0``."""
    a = as_array("attractor", attractor, 1, f"({d2 // 2},) or ({d2},)")
    if a.shape == (d2 // 2,):
        return np.concatenate([a, np.zeros(d2 // 2)])
    if a.shape != (d2,) or np.any(a[d2 // 2:] != 0):
        raise InputError(f"Expected the attractor as a position ({d2 // 2},) or a state ({d2},) with "
                         f"zero velocity part, got {np.array2string(a, precision=4)}")
    return a


# ------------------------------------------------------------------------ fitting
def state_inputs(X, Xd=None, attractor=None):
    """The estimator's inputs for order 2 as state arrays.

    ``X`` is position demos (their states are built, accelerations by finite differences
    of the velocities), state demos (from ``preprocess(motion_order=2)``), or pooled states
    ``(n, 2 d)`` with their derivatives ``Xd = [v; a]``.

    Parameters
    ----------
    X : Demos or array_like, shape (n_samples, 2 d)
        Position demos, state demos, or pooled states.
    Xd : array_like, shape (n_samples, 2 d), optional
        With pooled states: their derivatives ``[v; a]``.
    attractor : array_like, shape (d,) or (2 d,), optional
        A position or a state target.

    Returns
    -------
    X, Xd : ndarray, shape (n_samples, 2 d), or Xd None (the caller reports it)
    attractor : ndarray, shape (2 d,), or None
    demos : Demos or None
        The state demos, when demos were given.
    """
    if isinstance(X, Demos):
        if Xd is not None:
            raise InputError("Expected Xd=None when X is a Demos container")
        demos = X if is_state_demos(X) else state_demos(X)
        target = demos.target if attractor is None else state_target(attractor, demos.n_dims)
        return demos.X, demos.Xd, target, demos
    X = as_array("X", X, 2, "(n_samples, 2 d)")
    if X.shape[1] % 2:
        raise InputError(f"Expected second-order states [x; v] with shape (n_samples, 2 d), got "
                         f"{X.shape} (an odd number of columns)")
    target = None if attractor is None else state_target(attractor, X.shape[1])
    return X, Xd, target, None
