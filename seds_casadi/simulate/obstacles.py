"""Obstacle avoidance by modulating a velocity field (Khansari-Zadeh and Billard, Autonomous
Robots 2012); the maths, and what it keeps of the field's guarantees, are in docs/theory.md.

An obstacle is a convex super-ellipsoid with distance function
``Gamma(x) = sum_i (|xt_i| / (safety a_i))^(2 p_i)``, ``xt = R^T (x - c)``: ``Gamma = 1`` on
its (safety-enlarged) boundary, ``> 1`` outside.  The modulated field is

    xdot = M(x) (f(x) - v_o) + v_o,   M = M_1 M_2 ... M_N,   M_k = E_k D_k E_k^-1,

with ``E_k = [n_k, tangents]``, ``D_k = diag(lambda_n, lambda_t, ..)``,
``lambda_n = 1 - w_k / Gamma_k^(1/rho_k)``, ``lambda_t = 1 + w_k / Gamma_k^(1/rho_k)``, the
weights ``w_k = prod_{i != k} (Gamma_i - 1) / ((Gamma_k - 1) + (Gamma_i - 1))`` and
``v_o = sum_k w_k v_k`` the obstacles' weighted velocity.  The tangents span the plane normal to
``n_k`` and share one eigenvalue, so ``M_k = lambda_t I + (lambda_n - lambda_t) n n^T`` with
the unit normal ``n``, whatever tangent basis is chosen (:func:`modulation_matrix` builds the
paper's ``E D E^-1`` for the tests).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..core.exceptions import InputError
from ..core.types import ArrayLike, Field
from ..model.gmm import GMM
from .field import as_field


def rotation_2d(angle: float) -> np.ndarray:
    """The rotation by ``angle`` radians, shape (2, 2): obstacle frame -> world."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def rotation_quaternion(q) -> np.ndarray:
    """The rotation of the unit quaternion ``q = [w, x, y, z]`` (scalar first), shape (3, 3)."""
    q = np.asarray(q, float)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _vector(name: str, value, d: int | None) -> np.ndarray:
    try:
        v = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        v = np.full((0, 0), np.nan)  # refused below
    if v.ndim != 1 or v.size == 0 or (d is not None and v.size != d) or \
            not np.all(np.isfinite(v)):
        want = f"{d} finite numbers" if d is not None else "a vector of finite numbers"
        raise InputError(f"Obstacle {name}: expected {want}, got {value!r}")
    return v


class Obstacle:
    """A convex obstacle: a super-ellipsoid, possibly rotated, possibly moving.

    Parameters
    ----------
    center : array_like, shape (d,)
        Its centre at ``t = 0``.
    axes : array_like, shape (d,)
        Semi-axes, > 0, before the safety factor.
    angle : float, optional
        ``d = 2``: rotation in radians (obstacle frame -> world).
    quaternion : array_like, shape (4,), optional
        ``d = 3``: the rotation as a unit quaternion ``[w, x, y, z]`` (scalar first).
    rotation : array_like, shape (d, d), optional
        Any ``d``: the rotation matrix itself (orthogonal, determinant 1).
    power : int or array_like of int, shape (d,)
        ``p_i >= 1`` of ``Gamma = sum_i (|xt_i| / (safety a_i))^(2 p_i)``; 1 is an ellipsoid.
    safety : float
        ``>= 1``: the semi-axes are multiplied by it.
    reactivity : float
        ``rho > 0``: larger reacts farther from the obstacle.
    velocity : array_like, shape (d,), optional
        A moving obstacle's constant velocity: its centre is ``center + velocity t``.
    """

    def __init__(self, center: ArrayLike, axes: ArrayLike, *, angle: float | None = None,
                 quaternion: ArrayLike | None = None, rotation: ArrayLike | None = None,
                 power: int | ArrayLike = 1, safety: float = 1.0, reactivity: float = 1.0,
                 velocity: ArrayLike | None = None):
        self.center = _vector("center", center, None)
        d = self.center.size
        self.axes = _vector("axes", axes, d)
        if np.any(self.axes <= 0):
            raise InputError(f"Obstacle axes: expected {d} numbers > 0, got {self.axes.tolist()}")
        self.rotation = _rotation(d, angle, quaternion, rotation)
        self.power = _powers(power, d)
        for name, value, low in (("safety", safety, 1.0), ("reactivity", reactivity, 0.0)):
            real = isinstance(value, (int, float, np.integer, np.floating)) and \
                not isinstance(value, bool) and np.isfinite(value)
            if not (real and (value >= low if name == "safety" else value > low)):
                relation = ">= 1" if name == "safety" else "> 0"
                raise InputError(f"Obstacle {name}: expected a number {relation}, got {value!r}")
        self.safety, self.reactivity = float(safety), float(reactivity)
        self.velocity = np.zeros(d) if velocity is None else _vector("velocity", velocity, d)

    @property
    def n_dims(self) -> int:
        return self.center.size

    @property
    def moving(self) -> bool:
        return bool(np.any(self.velocity != 0))

    def center_at(self, t: float = 0.0) -> np.ndarray:
        """The centre at time ``t``, shape (d,).

        Parameters
        ----------
        t : float
        """
        return self.center + self.velocity * t

    def gamma(self, X: ArrayLike, t: float = 0.0) -> np.ndarray:
        """``Gamma`` at ``X`` (n, d), shape (n,): 1 on the boundary, > 1 outside.

        Parameters
        ----------
        X : array_like, shape (n, d)
        t : float
            The time (where a moving obstacle is).
        """
        Z = self._scaled(X, t)
        return np.sum(np.abs(Z) ** (2 * self.power), axis=1)

    def normal(self, X: ArrayLike, t: float = 0.0) -> np.ndarray:
        """The unit outward normal ``grad Gamma / |grad Gamma|`` at ``X`` (n, d), shape (n, d).

        Parameters
        ----------
        X : array_like, shape (n, d)
        t : float
            The time (where a moving obstacle is).
        """
        Z = self._scaled(X, t)
        p, a = self.power, self.safety * self.axes
        G = (2 * p / a) * np.sign(Z) * np.abs(Z) ** (2 * p - 1)  # in the obstacle frame
        G = G @ self.rotation.T
        with np.errstate(invalid="ignore", divide="ignore"):
            return G / np.linalg.norm(G, axis=1, keepdims=True)

    def gamma_normal(self, X: ArrayLike, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`gamma` (n,) and :meth:`normal` (n, d) at ``X`` (n, d) in one pass.

        Parameters
        ----------
        X : array_like, shape (n, d)
        t : float
        """
        Z = self._scaled(X, t)
        p, a = self.power, self.safety * self.axes
        A = np.abs(Z)
        G = (2 * p / a) * np.sign(Z) * A ** (2 * p - 1)
        G = G @ self.rotation.T
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.sum(A ** (2 * p), axis=1), G / np.linalg.norm(G, axis=1, keepdims=True)

    def _scaled(self, X, t: float) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return ((X - self.center_at(t)) @ self.rotation) / (self.safety * self.axes)

    def boundary(self, n_points: int = 100) -> np.ndarray:
        """Points of the boundary ``Gamma = 1`` at ``t = 0``: ``d = 2`` a closed curve
        (n_points, 2); ``d = 3`` a (n_points, n_points, 3) surface grid.

        Parameters
        ----------
        n_points : int
            Points per curve (per direction of the surface grid).
        """
        if self.n_dims == 2:
            s = np.linspace(0, 2 * np.pi, n_points)
            U = np.stack([np.cos(s), np.sin(s)], axis=-1)
        elif self.n_dims == 3:
            u, v = np.meshgrid(np.linspace(-np.pi / 2, np.pi / 2, n_points),
                               np.linspace(-np.pi, np.pi, n_points), indexing="ij")
            U = np.stack([np.cos(u) * np.cos(v), np.cos(u) * np.sin(v), np.sin(u)], axis=-1)
        else:
            raise InputError(f"Obstacle.boundary: expected d = 2 or 3, got d = {self.n_dims}")
        Z = _to_unit_gamma(U, self.power) * (self.safety * self.axes)
        return Z @ self.rotation.T + self.center

    def as_dict(self) -> dict:
        """The obstacle as JSON-ready numbers (``rotation`` as its matrix)."""
        return {"center": self.center.tolist(), "axes": self.axes.tolist(),
                "rotation": self.rotation.tolist(), "power": self.power.tolist(),
                "safety": self.safety, "reactivity": self.reactivity,
                "velocity": self.velocity.tolist()}

    def __repr__(self) -> str:
        return (f"Obstacle(center={self.center.tolist()}, axes={self.axes.tolist()}, "
                f"safety={self.safety}, reactivity={self.reactivity}, "
                f"velocity={self.velocity.tolist()})")


def _to_unit_gamma(U, p) -> np.ndarray:
    """Scale each direction of ``U`` (..., d) onto ``sum |u_i|^(2 p_i) = 1`` (bisection: the
    sum grows with the scale)."""
    lo, hi = np.zeros(U.shape[:-1] + (1,)), np.full(U.shape[:-1] + (1,), 4.0)
    for _ in range(60):
        mid = (lo + hi) / 2
        inside = np.sum(np.abs(mid * U) ** (2 * p), axis=-1, keepdims=True) < 1
        lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
    return (lo + hi) / 2 * U


def _rotation(d: int, angle, quaternion, rotation) -> np.ndarray:
    given = [name for name, v in (("angle", angle), ("quaternion", quaternion),
                                  ("rotation", rotation)) if v is not None]
    if len(given) > 1:
        raise InputError(f"Obstacle: expected at most one of angle, quaternion, rotation, got "
                         f"{', '.join(given)}")
    if angle is not None:
        if d != 2 or not np.isfinite(angle):
            raise InputError(f"Obstacle angle: expected a finite number for d = 2, got {angle!r} "
                             f"with d = {d}")
        return rotation_2d(float(angle))
    if quaternion is not None:
        q = _vector("quaternion", quaternion, 4)
        if d != 3 or abs(np.linalg.norm(q) - 1) > QUATERNION_NORM_TOL:
            raise InputError(f"Obstacle quaternion: expected a unit [w, x, y, z] (norm 1 within "
                             f"{QUATERNION_NORM_TOL:g}) for d = 3, got norm "
                             f"{np.linalg.norm(q):.6g} with d = {d}")
        return rotation_quaternion(q)
    if rotation is None:
        return np.eye(d)
    R = np.asarray(rotation, float)
    if R.shape != (d, d) or not np.all(np.isfinite(R)) or \
            np.abs(R.T @ R - np.eye(d)).max() > ROTATION_TOL or np.linalg.det(R) < 0:
        raise InputError(f"Obstacle rotation: expected a ({d}, {d}) rotation matrix, got "
                         f"{np.asarray(rotation).tolist()!r}")
    return R


QUATERNION_NORM_TOL = 1e-3  # a typo, not rounding, moves the norm further; it is normalised
ROTATION_TOL = 1e-9  # |R^T R - I| of a given rotation matrix


def _powers(power, d: int) -> np.ndarray:
    p = np.broadcast_to(np.asarray(power), (d,)) if np.ndim(power) == 0 else np.asarray(power)
    ok = p.shape == (d,) and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool)
                                 and v >= 1 for v in p.tolist())
    if not ok:
        raise InputError(f"Obstacle power: expected an integer >= 1 or {d} of them, got {power!r}")
    return p.astype(float)


# ----------------------------------------------------------------------- the modulation
def weights(G: np.ndarray) -> np.ndarray:
    """The paper's combination weights of ``Gamma`` values ``G`` (n, N), shape (n, N).

    ``w_k = prod_{i != k} (G_i - 1) / ((G_k - 1) + (G_i - 1))``, with ``G - 1`` clipped at 0
    (inside) and ``0 / 0 = 1/2`` (two boundaries met at once); one obstacle has ``w = 1``.
    """
    delta = np.maximum(np.asarray(G, float) - 1.0, 0.0)
    if delta.shape[1] == 1:
        return np.ones_like(delta)
    W = np.empty_like(delta)
    for k in range(delta.shape[1]):
        total = delta[:, k:k + 1] + delta  # (n, N): delta_k + delta_i
        F = np.where(total > 0, delta / np.where(total > 0, total, 1.0), 0.5)
        F[:, k] = 1.0
        W[:, k] = np.prod(F, axis=1)
    return W


def tangent_basis(n: np.ndarray) -> np.ndarray:
    """The paper's tangents of a normal ``n`` (d,): columns ``e_i`` (d, d - 1), ``e_i[0] = -n[i]``,
    ``e_i[i] = n[0]``, each orthogonal to ``n`` (a basis when ``n[0] != 0``)."""
    d = n.size
    E = np.zeros((d, d - 1))
    for i in range(1, d):
        E[0, i - 1], E[i, i - 1] = -n[i], n[0]
    return E


def modulation_matrix(n: np.ndarray, lam_n: float, lam_t: float) -> np.ndarray:
    """``E D E^-1`` with ``E = [n, tangent_basis(n)]``, shape (d, d): the paper's form, for
    checking the closed form of :func:`modulate`."""
    E = np.column_stack([n, tangent_basis(n)])
    D = np.diag([lam_n] + [lam_t] * (n.size - 1))
    return E @ D @ np.linalg.inv(E)


def modulate(X, V, obstacles: Sequence[Obstacle], t: float = 0.0) -> np.ndarray:
    """The modulated velocity ``M (V - v_o) + v_o`` at ``X`` (n, d) of the field values ``V``
    (n, d), shape (n, d).  No obstacles: ``V`` itself.

    Parameters
    ----------
    X, V : array_like, shape (n, d)
    obstacles : sequence of Obstacle
        ``M = M_1 M_2 .. M_N`` in this order.
    t : float
        The time (where moving obstacles are).
    """
    X, V = np.atleast_2d(np.asarray(X, float)), np.atleast_2d(np.asarray(V, float))
    if not obstacles:
        return V
    frames = [ob.gamma_normal(X, t) for ob in obstacles]
    G = np.stack([g for g, _ in frames], axis=1)
    W = weights(G)
    v_o = W @ np.stack([ob.velocity for ob in obstacles])
    U = V - v_o
    with np.errstate(invalid="ignore", divide="ignore"):
        for k in reversed(range(len(obstacles))):  # M_1 M_2 .. M_N applied right to left
            s = W[:, k] / np.abs(G[:, k]) ** (1.0 / obstacles[k].reactivity)
            nrm = frames[k][1]
            along = np.sum(nrm * U, axis=1)
            # lambda_t U + (lambda_n - lambda_t) (n.U) n, lambda = 1 -/+ s
            U = (1.0 + s)[:, None] * U - (2.0 * s * along)[:, None] * nrm
    return U + v_o


def min_gamma(path: ArrayLike, obstacles: Sequence[Obstacle], times: ArrayLike | None = None) -> float:
    """The smallest ``Gamma`` of any obstacle along ``path`` (m, d); ``inf`` without obstacles.

    Parameters
    ----------
    path : array_like, shape (m, d)
    obstacles : sequence of Obstacle
    times : array_like, shape (m,), optional
        The time of each state (needed for moving obstacles; default all 0).
    """
    path = np.atleast_2d(np.asarray(path, float))
    times = np.zeros(len(path)) if times is None else np.asarray(times, float)
    best = np.inf
    for ob in obstacles:
        if ob.moving:
            g = [ob.gamma(x[None], t)[0] for x, t in zip(path, times, strict=True)]
        else:
            g = ob.gamma(path)
        best = min(best, float(np.min(g)))
    return best


class ModulatedField:
    """A velocity field modulated around obstacles: ``(X (n, d), t=0) -> (n, d)``.

    Usable wherever a field is (``rollout``, ``plot_streamlines``, ...); ``rollout`` passes the
    time when an obstacle moves (``time_varying``).

    Parameters
    ----------
    field : GMM or callable
    obstacles : sequence of Obstacle
    """

    def __init__(self, field: GMM | Field, obstacles: Sequence[Obstacle]):
        self.field = as_field(field)
        self.obstacles = tuple(obstacles)
        for i, ob in enumerate(self.obstacles):
            if not isinstance(ob, Obstacle):
                raise InputError(f"obstacle #{i + 1}: expected an Obstacle, got "
                                 f"{type(ob).__name__}")
        dims = {ob.n_dims for ob in self.obstacles}
        own = getattr(self.field, "n_dims", None)
        if len(dims) > 1 or (own is not None and dims and dims != {own}):
            raise InputError(f"obstacles: expected the field's dimension {own}, got "
                             f"{sorted(dims)}")
        self.n_dims = own if own is not None else (dims.pop() if dims else None)
        if getattr(self.field, "attractor", None) is not None:
            self.attractor = np.asarray(self.field.attractor, float)

    @property
    def time_varying(self) -> bool:
        return any(ob.moving for ob in self.obstacles)

    def __call__(self, X, t: float = 0.0) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, float))
        return modulate(X, self.field(X), self.obstacles, t)

    def gamma(self, X: ArrayLike, t: float = 0.0) -> np.ndarray:
        """Every obstacle's ``Gamma`` at ``X`` (n, d), shape (n, N).

        Parameters
        ----------
        X : array_like, shape (n, d)
        t : float
        """
        return np.stack([ob.gamma(X, t) for ob in self.obstacles], axis=1)


def modulated(field: GMM | Field, obstacles: Sequence[Obstacle]) -> ModulatedField:
    """``field`` modulated to avoid ``obstacles`` (:class:`ModulatedField`).

    Parameters
    ----------
    field : GMM or callable ``(n, d) -> (n, d)``
    obstacles : sequence of Obstacle

    Returns
    -------
    ModulatedField
    """
    return ModulatedField(field, list(obstacles))


def check_outside(points, obstacles: Sequence[Obstacle], what: str = "start") -> None:
    """Refuse a point (rows of ``points`` (m, d)) on or inside an obstacle at ``t = 0``.

    Parameters
    ----------
    points : array_like, shape (m, d) or (d,)
    obstacles : sequence of Obstacle
    what : str
        What the points are, for the message.

    Raises
    ------
    InputError
        Naming the point and the obstacle.
    """
    points = np.atleast_2d(np.asarray(points, float))
    for k, ob in enumerate(obstacles):
        g = ob.gamma(points)
        bad = np.flatnonzero(~(g > 1.0))
        if bad.size:
            i = int(bad[0])
            label = f"{what} #{i + 1}" if len(points) > 1 else what
            raise InputError(f"{label} {points[i].tolist()}: expected outside obstacle "
                             f"#{k + 1} (Gamma > 1, safety included), got Gamma = {g[i]:.4g}")
