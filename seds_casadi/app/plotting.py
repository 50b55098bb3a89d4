"""Figures for verification reports: streamlines, demos and rollouts, Vdot sign maps, eigenvalues.

The figure of a simulated run (targets, pushes) is :mod:`seds_casadi.app.rollout_figure`.

Library code never calls ``plt.show``; figures are created with the object API on
the Agg canvas and returned to the caller.  For ``d = 3`` the figures show the paths on 3-D
axes and the three pairwise projections, each over the field's slice through the attractor
in that pair of coordinates; for ``d > 3`` the slice in the first two coordinates.
"""

from __future__ import annotations

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from ..core.exceptions import InputError
from ..model.lyapunov import lyapunov_rate, lyapunov_value
from ..simulate.field import as_field

PAIRS_3D = ((0, 1), (0, 2), (1, 2))
"""The three pairwise projections of a 3-D figure."""

STREAM_DENSITY = 1.0
"""Matplotlib's streamline density for a panel about 5 inches wide: lines about 1/30 of the
panel apart (its cost grows with the square; 1.2 took 40% longer for no more legible a field)."""


def _fixed_layout(fig: Figure, **margins) -> Figure:
    """Fixed margins instead of the constrained layout, which measured every tick label at each
    draw (a third of a report figure's time); the report's figures have fixed contents."""
    fig.subplots_adjust(**margins)
    return fig


def _planar(field, attractor, d: int, axes=(0, 1)):
    """``g(P: (n, 2)) -> (n, 2)``: the field on the slice through ``attractor`` in ``axes``."""
    f = as_field(field)
    if d == 2 and tuple(axes) == (0, 1):
        return f
    if d < 2:
        raise InputError(f"Expected a field with n_dims >= 2 for a planar plot, got {d}")
    i, j = axes
    base = np.asarray(attractor, float)

    def g(P):
        X = np.tile(base, (P.shape[0], 1))
        X[:, i], X[:, j] = P[:, 0], P[:, 1]
        return np.asarray(f(X))[:, [i, j]]

    return g


def _check_extent(extent) -> tuple[float, float, float, float]:
    ext = np.asarray(extent, float).ravel()
    if ext.shape != (4,) or not np.all(np.isfinite(ext)) or ext[1] <= ext[0] or ext[3] <= ext[2]:
        raise InputError(f"Expected extent (xmin, xmax, ymin, ymax) with min < max, got {extent!r}")
    return tuple(float(v) for v in ext)


def _grid(extent, n: int):
    x0, x1, y0, y1 = extent
    gx, gy = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    return gx, gy, np.column_stack([gx.ravel(), gy.ravel()])


def _metric_or_identity(P, d: int) -> np.ndarray:
    """``P`` as a float matrix; the identity when not given (the plots' only default)."""
    return np.eye(d) if P is None else np.asarray(P, float)


def plot_lyapunov_levels(ax, attractor, extent, P=None, n_levels: int = 6, n_grid: int = 120):
    """Level sets of ``V = e^T P e`` (the first two coordinates of ``P``; ``None``: identity).

    Parameters
    ----------
    ax : matplotlib Axes
    attractor : array_like, shape (d,)
    extent : (xmin, xmax, ymin, ymax)
    P : array_like, shape (d, d), optional
        The metric (identity if not given).
    n_levels : int
        Level sets drawn.
    n_grid : int
        Grid points per axis.
    """
    extent = _check_extent(extent)
    att = np.asarray(attractor, float)
    Pp = _metric_or_identity(P, att.shape[0])[:2, :2]
    gx, gy, G = _grid(extent, n_grid)
    V = lyapunov_value(G - att[:2], Pp).reshape(gx.shape)
    levels = np.quantile(V, np.linspace(0.02, 0.6, n_levels))
    ax.contour(gx, gy, V, levels=np.unique(levels), colors="tab:green", linewidths=0.6,
               linestyles="--", alpha=0.8)
    return ax


def plot_streamlines(ax, field, extent, demos=None, rollouts=None, attractor=None,
                     n_grid: int = 80, density: float = STREAM_DENSITY, axes=(0, 1)):
    """Streamlines of ``field`` with optional demos (black) and rollouts (red) on ``ax``.

    Parameters
    ----------
    ax : matplotlib Axes
    field : GMM or callable ``(n, d) -> (n, d)``
    extent : (xmin, xmax, ymin, ymax)
    demos : Demos, optional
    rollouts : RolloutResult or list of ndarray (n_steps, d), optional
    attractor : array_like, shape (d,), optional
        Marked with a star; needed for ``d > 2`` (slice point).
    axes : (int, int)
        The coordinates shown: the field on the slice through the attractor, the demos and
        rollouts projected.
    n_grid : int
        Grid points per axis of the streamline field.
    density : float
        Matplotlib's streamline density.
    """
    extent = _check_extent(extent)
    d = getattr(field, "n_dims", None) or (len(attractor) if attractor is not None else 2)
    att = np.zeros(d) if attractor is None else np.asarray(attractor, float)
    g = _planar(field, att, d, axes)
    a, b = axes
    gx, gy, P = _grid(extent, n_grid)
    with np.errstate(all="ignore"):
        V = np.asarray(g(P), float)
    U, W = V[:, 0].reshape(gx.shape), V[:, 1].reshape(gx.shape)
    speed = np.hypot(U, W)
    ok = np.isfinite(speed)
    U, W = np.where(ok, U, 0.0), np.where(ok, W, 0.0)
    ax.streamplot(gx, gy, U, W, color="0.55", density=density, linewidth=0.7, arrowsize=0.8)
    if demos is not None:
        for i, demo in enumerate(demos.demos):
            ax.plot(demo.positions[:, a], demo.positions[:, b], "k-", lw=1.6,
                    label="demos" if i == 0 else None)
    if rollouts is not None:
        paths = getattr(rollouts, "trajectories", rollouts)
        for i, path in enumerate(paths):
            path = np.asarray(path)
            ax.plot(path[:, a], path[:, b], "-", color="tab:red", lw=1.0, alpha=0.8,
                    label="rollouts" if i == 0 else None)
            ax.plot(path[0, a], path[0, b], "o", color="tab:red", ms=2.5)
    ax.plot(att[a], att[b], "*", color="gold", mec="k", ms=13, zorder=5, label="attractor")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(rf"$\xi_{a + 1}$")
    ax.set_ylabel(rf"$\xi_{b + 1}$")
    return ax


def plot_vdot_sign(ax, field, attractor, extent, n_grid: int = 200, P=None, axes=(0, 1)):
    """Sign of ``Vdot = 2 (xi - xi*)^T P f(xi)`` on a grid: red where positive, blue where negative.

    Parameters
    ----------
    ax : matplotlib Axes
    field : GMM or callable
    attractor : array_like, shape (d,)
    extent : (xmin, xmax, ymin, ymax)
    P : array_like, shape (d, d), optional
        The Lyapunov metric (identity if None); its ``axes`` block on the slice.
    axes : (int, int)
        The slice through the attractor in these coordinates.
    n_grid : int
        Grid points per axis.
    """
    extent = _check_extent(extent)
    att = np.asarray(attractor, float)
    g = _planar(field, att, att.shape[0], axes)
    a, b = axes
    gx, gy, G = _grid(extent, n_grid)
    with np.errstate(all="ignore"):
        F = np.asarray(g(G), float)
        Pp = _metric_or_identity(P, att.shape[0])[np.ix_([a, b], [a, b])]
        vdot = lyapunov_rate(G - att[[a, b]], F, Pp).reshape(gx.shape)
    sign = np.where(np.isfinite(vdot), np.sign(vdot), np.nan)
    cmap = ListedColormap(["#4477aa", "#f7f7f7", "#cc3311"])
    ax.imshow(sign, origin="lower", extent=extent, cmap=cmap, vmin=-1.5, vmax=1.5,
              interpolation="nearest", aspect="equal")
    ax.plot(att[a], att[b], "*", color="gold", mec="k", ms=13)
    frac = float(np.mean(vdot > 0))
    ax.set_title(f"sign of Vdot (red > 0: {100 * frac:.1f}% of grid)", fontsize=9)
    ax.set_xlabel(rf"$\xi_{a + 1}$")
    ax.set_ylabel(rf"$\xi_{b + 1}$")
    return ax


def extent_of(verification, which: str = "box", axes=(0, 1)) -> tuple[float, float, float, float]:
    """Planar plot extent from a VerificationReport: ``"box"`` (sample box) or ``"data"``.

    Parameters
    ----------
    verification : VerificationReport
    which : {"box", "data"}
        The sample box or the data box.
    axes : (int, int)
        The two coordinates drawn.
    """
    lo = np.asarray(verification.extent[f"{which}_lo"], float)
    hi = np.asarray(verification.extent[f"{which}_hi"], float)
    a, b = axes
    return float(lo[a]), float(hi[a]), float(lo[b]), float(hi[b])


def figure_overview(field, verification, demos=None) -> Figure:
    """Two panels: streamlines with demos and rollouts, and the Vdot sign map (sample box).

    For ``d = 3``: :func:`figure_overview_3d` instead.

    Parameters
    ----------
    field : GMM or callable
    verification : VerificationReport
    demos : Demos, optional
        Drawn over the field.
    """
    if int(np.asarray(verification.attractor).shape[0]) == 3:
        return figure_overview_3d(field, verification, demos)
    fig = _fixed_layout(Figure(figsize=(11, 5)), left=0.06, right=0.99, bottom=0.09, top=0.94,
                        wspace=0.15)
    ax1, ax2 = fig.subplots(1, 2)
    ext = extent_of(verification, "box")
    rr = verification.rollout_result
    plot_streamlines(ax1, field, ext, demos=demos, rollouts=rr, attractor=verification.attractor)
    plot_lyapunov_levels(ax1, verification.attractor, ext, verification.metric)
    for eq in verification.spurious_equilibria:
        ax1.plot(eq["location"][0], eq["location"][1], "X", color="tab:purple", ms=10, mec="k")
    ax1.set_title("streamlines, demos (black), rollouts (red), spurious equilibria (X), "
                  "level sets of V (green)", fontsize=9)
    ax1.legend(loc="lower right", fontsize=7)
    plot_vdot_sign(ax2, field, verification.attractor, ext, P=verification.metric)
    return fig


def figure_eigenvalues(verification) -> Figure:
    """Eigenvalues of every ``A_k`` in the complex plane and ``lambda_max(A_k + A_k^T)`` per k."""
    fig = _fixed_layout(Figure(figsize=(10, 4)), left=0.07, right=0.99, bottom=0.12, top=0.92,
                        wspace=0.2)
    ax1, ax2 = fig.subplots(1, 2)
    comps = verification.components
    for c in comps:
        eig = np.asarray(c["eig_A"], float)
        ax1.plot(eig[:, 0], eig[:, 1], "o", label=f"k={c['k']}")
    ax1.axvline(0.0, color="k", lw=0.8)
    ax1.set_xlabel("Re")
    ax1.set_ylabel("Im")
    ax1.set_title("eigenvalues of A_k (Hurwitz: left of the line)", fontsize=9)
    if comps:
        ax1.legend(fontsize=7)
        lam = [c["sym_eig_max"] for c in comps]
        thr = [c["sym_eig_threshold"] for c in comps]
        colors = ["tab:blue" if v <= t else "tab:red" for v, t in zip(lam, thr, strict=True)]
        ax2.bar([c["k"] for c in comps], lam, color=colors)
        ax2.axhline(0.0, color="k", lw=0.8)
        ax2.axhline(-verification.settings["margin"], color="tab:green", ls="--", lw=0.8,
                    label="-margin")
        ax2.legend(fontsize=7)
    ax2.set_xlabel("component k")
    ax2.set_title(r"$\lambda_{max}(A_k + A_k^T)$ (condition b: red fails)", fontsize=9)
    return fig


def figure_counterexample(model, extent=(-4.0, 4.0, -4.0, 4.0), rollouts=None) -> Figure:
    """The paper's Fig. 5: ``A^1 xi``, ``A^2 xi`` and the mixture, with the line ``xi2 = xi1``.

    Parameters
    ----------
    model : GMM
        The paper's counterexample (:func:`seds_casadi.model.zoo.counterexample`).
    extent : (xmin, xmax, ymin, ymax)
    rollouts : RolloutResult, optional
        Drawn over the field.
    """
    from ..simulate.field import GMRField

    lin = GMRField(model)
    fig = Figure(figsize=(13, 4.4), layout="constrained")
    axes = fig.subplots(1, 3)
    fields = [lambda X, A=lin.A[0]: X @ A.T, lambda X, A=lin.A[1]: X @ A.T, lin]
    titles = [r"$\dot\xi = A^1 \xi$", r"$\dot\xi = A^2 \xi$",
              r"$\dot\xi = h^1 A^1 \xi + h^2 A^2 \xi$"]
    for ax, fld, title in zip(axes, fields, titles, strict=True):
        plot_streamlines(ax, fld, extent, attractor=np.zeros(2), density=1.4)
        ax.set_title(title)
    axes[2].plot(extent[:2], extent[:2], "k-", lw=2.0, label=r"$\xi_2 = \xi_1$")
    if rollouts is not None:
        for path in getattr(rollouts, "trajectories", rollouts):
            axes[2].plot(path[:, 0], path[:, 1], color="tab:red", lw=1.2)
    axes[2].set_xlim(extent[0], extent[1])
    axes[2].set_ylim(extent[2], extent[3])
    axes[2].legend(loc="lower right", fontsize=8)
    return fig


# ----------------------------------------------------------------------------- 3-D
def trajectories_of(rollouts) -> list:
    """The paths of a rollout result or of a list of paths, as arrays of shape (n_steps, d)."""
    return [np.asarray(p) for p in getattr(rollouts, "trajectories", rollouts or [])]


def plot_paths_3d(ax, demos=None, rollouts=None, attractor=None, target_paths=None):
    """Demos (black), rollouts (red), target paths (green) and the attractor on 3-D axes.

    Parameters
    ----------
    ax : matplotlib Axes3D (``projection="3d"``)
    demos : Demos, optional
    rollouts : RolloutResult or list of ndarray (n_steps, 3), optional
    attractor : array_like, shape (3,), optional
    target_paths : list of ndarray (n_steps, 3), optional
    """
    if demos is not None:
        for i, demo in enumerate(demos.demos):
            x = demo.positions
            ax.plot(x[:, 0], x[:, 1], x[:, 2], "k-", lw=1.4, label="demos" if i == 0 else None)
    for i, path in enumerate(trajectories_of(rollouts)):
        ax.plot(path[:, 0], path[:, 1], path[:, 2], "-", color="tab:red", lw=1.0, alpha=0.8,
                label="rollouts" if i == 0 else None)
        ax.plot([path[0, 0]], [path[0, 1]], [path[0, 2]], "o", color="tab:red", ms=2.5)
    for i, path in enumerate(target_paths or []):
        ax.plot(path[:, 0], path[:, 1], path[:, 2], "--", color="tab:green", lw=1.4,
                label="target path" if i == 0 else None)
    if attractor is not None:
        att = np.asarray(attractor, float)
        ax.plot([att[0]], [att[1]], [att[2]], "*", color="gold", mec="k", ms=13,
                label="attractor")
    ax.set_xlabel(r"$\xi_1$")
    ax.set_ylabel(r"$\xi_2$")
    ax.set_zlabel(r"$\xi_3$")
    return ax


def figure_overview_3d(field, verification, demos=None) -> Figure:
    """``d = 3``: the paths on 3-D axes and in the three pairwise projections (over the
    field's streamlines on the slice through ``xi*``), then the Vdot sign on those slices.

    Parameters
    ----------
    field : GMM or callable
    verification : VerificationReport
    demos : Demos, optional
        Drawn with the rollouts.
    """
    fig = Figure(figsize=(13, 8.5), layout="constrained")
    grid = fig.add_gridspec(2, 4)
    rr = verification.rollout_result
    ax3 = fig.add_subplot(grid[0, 0], projection="3d")
    plot_paths_3d(ax3, demos, rr, verification.attractor)
    ax3.set_title("demos (black), rollouts (red)", fontsize=9)
    ax3.legend(loc="upper left", fontsize=7)
    for col, pair in enumerate(PAIRS_3D, start=1):
        ax = fig.add_subplot(grid[0, col])
        ext = extent_of(verification, "box", pair)
        plot_streamlines(ax, field, ext, demos=demos, rollouts=rr,
                         attractor=verification.attractor, axes=pair, n_grid=50, density=0.9)
        ax.set_title(f"(xi{pair[0] + 1}, xi{pair[1] + 1}): paths projected,\nstreamlines of "
                     "the slice through xi*", fontsize=8)
        ax_v = fig.add_subplot(grid[1, col])
        plot_vdot_sign(ax_v, field, verification.attractor, ext, n_grid=120,
                       P=verification.metric, axes=pair)
    ax_text = fig.add_subplot(grid[1, 0])
    ax_text.axis("off")
    ax_text.text(0.0, 0.9, "Bottom row: sign of Vdot on the three\ncoordinate planes through xi*\n"
                 "(red > 0: not certified by V there).", fontsize=9, va="top")
    return fig
