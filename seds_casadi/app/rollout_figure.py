"""The figure of ``seds-casadi simulate`` and :func:`seds_casadi.simulate.rollout.rollout`: rollouts
over the field's streamlines, moving targets and pushes, and the distance to the target over
time."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .plotting import PAIRS_3D, plot_paths_3d, plot_streamlines, trajectories_of


def figure_rollouts(field, result, demos=None, extent=None, attractor=None,
                    obstacles=()) -> Figure:
    """Rollouts of :func:`seds_casadi.simulate.rollout.rollout` with their target paths and pushes.

    ``d = 2``: streamlines of ``field`` (at its own attractor) on one panel; ``d = 3``: 3-D axes
    and the three pairwise projections; ``d > 3``: the first two coordinates.  A panel below
    shows the distance to the target over time, with the settle time marked.

    Parameters
    ----------
    field : GMM or callable
    result : RolloutResult
    demos : Demos, optional
        Drawn with the rollouts.
    extent : (xmin, xmax, ymin, ymax), optional
        Default: around the rollouts and targets.
    attractor : array_like, optional
        The model's own attractor, marked.
    obstacles : sequence of Obstacle
        Drawn where they are at ``t = 0`` (their boundary ``Gamma = 1``, safety included).
    """
    paths = trajectories_of(result)
    d = paths[0].shape[1]
    targets = [np.asarray(t) for t in (result.targets or [])]
    moving = [t for t in targets if len(t) and np.ptp(t, axis=0).max() > 0]
    att = np.asarray(attractor if attractor is not None else result.final_targets[0], float)
    if d == 3:
        fig = Figure(figsize=(10, 12), layout="constrained")
        grid = fig.add_gridspec(3, 2, height_ratios=(1.6, 1.6, 1))
        ax3 = fig.add_subplot(grid[0, 0], projection="3d")
        plot_paths_3d(ax3, demos, paths, att, moving)
        draw_obstacles_3d(ax3, obstacles)
        ax3.legend(loc="upper left", fontsize=7)
        cells = [(pair, fig.add_subplot(grid[(i + 1) // 2, (i + 1) % 2]))
                 for i, pair in enumerate(PAIRS_3D)]
    else:
        fig = Figure(figsize=(7.5, 8.2), layout="constrained")
        grid = fig.add_gridspec(2, 1, height_ratios=(2.2, 1))
        cells = [((0, 1), fig.add_subplot(grid[0, 0]))]
    for n, (pair, ax) in enumerate(cells):
        shown = paths + ([demo.positions for demo in demos.demos] if demos is not None else []) \
            + [ob.boundary(30).reshape(-1, d) for ob in obstacles]
        ext = extent if extent is not None else _extent_around(shown, targets, pair)
        plot_streamlines(ax, outside_obstacles(field, obstacles), ext, demos=demos, rollouts=paths,
                         attractor=att, axes=pair, n_grid=60, density=1.0)
        _mark_targets(ax, moving, pair)
        draw_obstacles(ax, obstacles, pair)
        _mark_pushes(ax, result, pair)
        if n == 0:
            ax.legend(loc="lower right", fontsize=7)
    _plot_distances(fig.add_subplot(grid[-1, :]), result, paths, targets, att)
    return fig


def _mark_targets(ax, moving, pair) -> None:
    for i, tg in enumerate(moving):
        ax.plot(tg[:, pair[0]], tg[:, pair[1]], "--", color="tab:green", lw=1.6,
                label="target path" if i == 0 else None)
    if moving:
        end = moving[0][-1]
        ax.plot(end[pair[0]], end[pair[1]], "*", color="tab:green", mec="k", ms=11,
                label="target's final position")


def _plot_distances(ax, result, paths, targets, att) -> None:
    """``|xi - xi*(t)|`` over time per rollout, the tolerance and the settle time."""
    for i, (path, t) in enumerate(zip(paths, result.times, strict=True)):
        tg = targets[i] if targets else att
        ax.semilogy(t, np.maximum(np.linalg.norm(path - tg, axis=1), 1e-12), lw=1.0)
    ax.axhline(result.tol, color="k", lw=0.8, ls=":", label="tol")
    if result.settle_time > 0:
        ax.axvline(result.settle_time, color="tab:green", lw=0.8, ls="--",
                   label="settle time (target stopped, last push)")
    ax.set_xlabel("t")
    ax.set_ylabel("|xi - xi*(t)|")
    ax.legend(fontsize=7)


def _extent_around(paths, targets, pair, pad: float = 0.1) -> tuple[float, float, float, float]:
    pts = np.vstack([p[:, list(pair)] for p in paths] + [np.asarray(t)[:, list(pair)]
                                                       for t in targets])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.maximum(hi - lo, 1e-9 + 1e-6 * np.abs(hi).max())
    lo, hi = lo - pad * span, hi + pad * span
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def _mark_pushes(ax, result, pair) -> None:
    """An arrow per push on every rollout, from the state before the jump to the one after."""
    for path, t in zip(trajectories_of(result), result.times, strict=True):
        same = np.flatnonzero(np.diff(np.asarray(t)) == 0)
        for j in same:
            a, b = path[j][list(pair)], path[j + 1][list(pair)]
            ax.annotate("", xy=b, xytext=a, arrowprops={"arrowstyle": "->", "color": "tab:purple",
                                                        "lw": 1.4})


def draw_obstacles(ax, obstacles, pair=(0, 1)) -> None:
    """Each obstacle's boundary at ``t = 0`` (``d = 2``) or its projection on the coordinates
    ``pair`` (``d = 3``), filled grey; a moving one gets an arrow along its velocity.

    Parameters
    ----------
    ax : matplotlib Axes
    obstacles : sequence of Obstacle
    pair : (int, int)
        The coordinates shown.
    """
    from scipy.spatial import ConvexHull

    for i, ob in enumerate(obstacles):
        pts = ob.boundary(60).reshape(-1, ob.n_dims)[:, list(pair)]
        pts = pts[ConvexHull(pts).vertices]  # the obstacle is convex, so is its projection
        ax.fill(pts[:, 0], pts[:, 1], color="0.35", alpha=0.45, lw=1.0, ec="k",
                label="obstacle" if i == 0 else None, zorder=3)
        if ob.moving:
            c, v = ob.center[list(pair)], ob.velocity[list(pair)]
            ax.annotate("", xy=c + v, xytext=c, zorder=4,
                        arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.4})


def draw_obstacles_3d(ax, obstacles) -> None:
    """Each 3-D obstacle's boundary surface at ``t = 0``, as a wire frame."""
    for i, ob in enumerate(obstacles):
        S = ob.boundary(18)
        ax.plot_wireframe(S[..., 0], S[..., 1], S[..., 2], color="0.35", lw=0.5,
                          label="obstacle" if i == 0 else None)


def outside_obstacles(field, obstacles):
    """``field`` with NaN inside the obstacles (no streamlines drawn there).

    Parameters
    ----------
    field : callable ``(n, d) -> (n, d)``
    obstacles : sequence of Obstacle
        Where they are at ``t = 0``.
    """
    if not obstacles:
        return field

    def masked(X):
        X = np.atleast_2d(np.asarray(X, float))
        V = np.array(field(X), dtype=float)
        inside = np.any([ob.gamma(X) < 1 for ob in obstacles], axis=0)
        V[inside] = np.nan
        return V

    masked.n_dims = getattr(field, "n_dims", None)
    return masked
