"""The figure of ``seds-casadi simulate`` and :func:`seds_casadi.simulate.rollout.rollout`: rollouts
over the field's streamlines, moving targets and pushes, and the distance to the target over
time."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .plotting import PAIRS_3D, plot_paths_3d, plot_streamlines, trajectories_of


def figure_rollouts(field, result, demos=None, extent=None, attractor=None) -> Figure:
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
        ax3.legend(loc="upper left", fontsize=7)
        cells = [(pair, fig.add_subplot(grid[(i + 1) // 2, (i + 1) % 2]))
                 for i, pair in enumerate(PAIRS_3D)]
    else:
        fig = Figure(figsize=(7.5, 8.2), layout="constrained")
        grid = fig.add_gridspec(2, 1, height_ratios=(2.2, 1))
        cells = [((0, 1), fig.add_subplot(grid[0, 0]))]
    for n, (pair, ax) in enumerate(cells):
        shown = paths + ([demo.positions for demo in demos.demos] if demos is not None else [])
        ext = extent if extent is not None else _extent_around(shown, targets, pair)
        plot_streamlines(ax, field, ext, demos=demos, rollouts=paths, attractor=att, axes=pair,
                         n_grid=60, density=1.0)
        _mark_targets(ax, moving, pair)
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
