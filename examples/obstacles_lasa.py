"""Obstacles on the demos' path: the learned field modulated around them, in real time.

Usage: python examples/obstacles_lasa.py [SHAPE] [OUT_DIR]   (default Angle, examples/out/)

SEDS-Likelihood (K = 5, protocol P1) is rolled out from the 7 demo starts three ways, each
with the field modulated (``seds_casadi.modulated``, Khansari-Zadeh and Billard 2012):
around one circular obstacle at half the first demo's arc length; around two (a rotated ellipse
at a third of the first demo, a rounded square at two thirds of the fourth); and around one
obstacle that moves across the path and is there just when the unmodulated motion from the
first start would pass.  Printed per scenario: how many rollouts reach the target, the
smallest ``Gamma`` seen (> 1: no rollout entered an obstacle), and the extra path length
against the same rollouts without obstacles.
"""

import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from _png import save_png
from seds_casadi import SEDS, Obstacle, load_lasa, modulated, protocol_p1
from seds_casadi.app.plotting import plot_streamlines
from seds_casadi.app.rollout_figure import draw_obstacles, outside_obstacles
from seds_casadi.simulate.obstacles import min_gamma
from seds_casadi.simulate.rollout import rollout

RADIUS = 0.08  # obstacle size, relative to the demos' largest extent


def point_on(path: np.ndarray, fraction: float) -> tuple[np.ndarray, int]:
    """The point at ``fraction`` of ``path``'s arc length (n, d), and its row."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    i = int(np.searchsorted(s, fraction * s[-1]))
    return path[min(i, len(path) - 1)], min(i, len(path) - 1)


def length(path: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def scenarios(model, demos) -> dict:
    """Name -> (obstacles, time at which to draw them)."""
    r = RADIUS * float(np.ptp(demos.X, axis=0).max())
    first, fourth = demos.demos[0].positions, demos.demos[3].positions
    plain = rollout(model, first[:1], attractor=demos.target)
    meet, k = point_on(plain.trajectories[0], 0.5)
    t_meet = float(plain.times[0][k])
    heading = plain.trajectories[0][k + 1] - plain.trajectories[0][k - 1]
    across = np.array([-heading[1], heading[0]]) / np.linalg.norm(heading)
    velocity = 2.0 * r / t_meet * across  # crosses two radii of the path in t_meet
    return {
        "one obstacle": ([Obstacle(point_on(first, 0.5)[0], [r, r])], 0.0),
        "two obstacles": ([Obstacle(point_on(first, 1 / 3)[0], [1.4 * r, 0.8 * r], angle=0.8,
                                    safety=1.1),
                           Obstacle(point_on(fourth, 2 / 3)[0], [r, r], power=2)], 0.0),
        "moving obstacle": ([Obstacle(meet - velocity * t_meet, [r, r], velocity=velocity)],
                            t_meet),
    }


def main(shape: str, out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    demos = protocol_p1(load_lasa(shape))
    model = SEDS(n_components=5, objective="likelihood", lyapunov="identity").fit(demos).model_
    starts = np.array([demo.positions[0] for demo in demos.demos])
    plain = rollout(model, starts, attractor=demos.target)
    fig = Figure(figsize=(15, 5.2), layout="constrained")
    lo, hi = demos.X.min(axis=0), demos.X.max(axis=0)
    pad = 0.15 * (hi - lo)
    extent = (lo[0] - pad[0], hi[0] + pad[0], lo[1] - pad[1], hi[1] + pad[1])
    for ax, (name, (obstacles, t_draw)) in zip(fig.subplots(1, 3), scenarios(model, demos).items(),
                                               strict=True):
        field = modulated(model, obstacles)
        res = rollout(field, starts, attractor=demos.target)
        gamma = min(min_gamma(p, obstacles, t) for p, t in zip(res.trajectories, res.times,
                                                                strict=True))
        extra = np.mean([length(a) / length(b) - 1 for a, b in zip(res.trajectories,
                                                                   plain.trajectories, strict=True)])
        print(f"{name}: reached the target {int(res.converged.sum())}/{len(starts)}, smallest "
              f"Gamma {gamma:.4g}, extra path length {100 * extra:.1f}%")
        shown = [Obstacle(ob.center_at(t_draw), ob.axes, rotation=ob.rotation,
                          power=ob.power.astype(int).tolist(), safety=ob.safety,
                          velocity=ob.velocity) for ob in obstacles]
        at_t = outside_obstacles(lambda X, f=field, t=t_draw: f(X, t), shown)
        plot_streamlines(ax, at_t, extent, demos=demos,
                         rollouts=res, attractor=demos.target, density=0.9)
        draw_obstacles(ax, shown)
        for ob in obstacles:
            if ob.moving:
                track = np.array([ob.center_at(t) for t in (0.0, res.times[0][-1])])
                ax.plot(track[:, 0], track[:, 1], ":", color="k", lw=1.0,
                        label="obstacle's centre")
        ax.set_title(f"{shape}: {name}" + (f" (drawn at t = {t_draw:.2g} s)" if t_draw else ""))
        ax.legend(loc="lower right", fontsize=7)
    path = out_dir / f"{shape}_obstacles.png"
    save_png(fig, path, dpi=60)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(args[0] if args else "Angle",
                  Path(args[1]) if len(args) > 1 else Path(__file__).parent / "out"))
