"""Obstacle avoidance in 3-D: a learned 3-D motion modulated around two rotated ellipsoids.

Usage: python examples/obstacles_3d.py [OUT_DIR]   (default examples/out/)

SEDS-Likelihood (K = 3) learns a 3-D motion from 4 synthetic demos
(``seds_casadi.data.synthetic``, as in push_recovery.py).  Two ellipsoids are placed on the
unmodulated rollouts' way: one at half the path from the first start, rotated by the quaternion
``[w, x, y, z] = [cos 0.4, 0, sin 0.4, 0]`` (scalar first: 0.8 rad about the second axis), the
other, a rounded box (power 2), at 40% of the path from the third start.  The field is
modulated (``seds_casadi.modulated``) and rolled out from the demos' starts; printed: how many
reach the target and the smallest ``Gamma`` with and without the modulation.
"""

import sys
from pathlib import Path

import numpy as np

from _png import save_png
from seds_casadi import SEDS, Obstacle, modulated
from seds_casadi.app.rollout_figure import figure_rollouts
from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.simulate.obstacles import min_gamma
from seds_casadi.simulate.rollout import rollout

STARTS = np.array([[3.0, 1.0, 2.0], [2.5, -2.0, 1.5], [-1.0, 3.0, 2.5], [-3.0, -1.0, 1.0]])


def point_on(path: np.ndarray, fraction: float) -> np.ndarray:
    """The point at ``fraction`` of ``path``'s arc length (n, d)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    return path[min(int(np.searchsorted(s, fraction * s[-1])), len(path) - 1)]


def main(out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    demos = synthetic_nonlinear(STARTS, n_steps=80, dt=0.05)
    est = SEDS(n_components=3, objective="likelihood", lyapunov="learned").fit(demos)
    print(f"model: {est.verification_.statement}")
    plain = rollout(est.model_, STARTS, attractor=demos.target)
    obstacles = [Obstacle(point_on(plain.trajectories[0], 0.5), [0.5, 0.3, 0.4],
                          quaternion=[np.cos(0.4), 0.0, np.sin(0.4), 0.0], safety=1.1),
                 Obstacle(point_on(plain.trajectories[2], 0.4), [0.4, 0.4, 0.3], power=2)]
    res = rollout(modulated(est.model_, obstacles), STARTS, attractor=demos.target)
    before = min(min_gamma(p, obstacles) for p in plain.trajectories)
    after = min(min_gamma(p, obstacles) for p in res.trajectories)
    print(f"without modulation: smallest Gamma {before:.3g} (an obstacle is crossed: < 1)")
    print(f"with modulation: reached the target {int(res.converged.sum())}/{len(STARTS)}, "
          f"smallest Gamma {after:.4g}")
    fig = figure_rollouts(modulated(est.model_, obstacles), res, demos=demos,
                          attractor=demos.target, obstacles=obstacles)
    path = out_dir / "obstacles_3d.png"
    save_png(fig, path, dpi=56)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(Path(args[0]) if args else Path(__file__).parent / "out"))
