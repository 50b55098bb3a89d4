"""A pushed motion recovering, in 3-D: the state is pushed twice and the field brings it back.

Usage: python examples/push_recovery.py [OUT_DIR]   (default examples/out/)

SEDS-Likelihood (K = 3) learns a 3-D motion from 4 synthetic demos (a curling approach in
the first two coordinates, a decay in the third; ``seds_casadi.data.synthetic``).  Rollouts from
the demos' starts are pushed at t = 1 s and t = 2.5 s (state jumps) under a velocity limit;
the figure shows them on 3-D axes, in the three pairwise projections and as the distance to
the target over time.  Convergence is judged after the last push.
"""

import sys
from pathlib import Path

import numpy as np

from seds_casadi import SEDS
from seds_casadi.app.rollout_figure import figure_rollouts
from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.simulate.rollout import rollout

STARTS = np.array([[3.0, 1.0, 2.0], [2.5, -2.0, 1.5], [-1.0, 3.0, 2.5], [-3.0, -1.0, 1.0]])
PUSHES = [(1.0, [1.5, -1.0, 1.0]), (2.5, [-1.0, 1.5, -0.5])]
MAX_SPEED = 4.0


def main(out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    demos = synthetic_nonlinear(STARTS, n_steps=80, dt=0.05)
    est = SEDS(n_components=3, objective="likelihood", lyapunov="learned").fit(demos)
    print(f"model: {est.verification_.statement}")
    res = rollout(est.model_, STARTS, attractor=demos.target, pushes=PUSHES, max_speed=MAX_SPEED)
    for i in range(len(STARTS)):
        print(f"rollout {i}: converged {bool(res.converged[i])}, final distance "
              f"{res.final_distance[i]:.3g} (tol {res.tol:.3g}) at t = {res.times[i][-1]:.3g} s, "
              f"judged after the last push at t = {res.settle_time:g} s")
    print(f"converged after the pushes: {int(res.converged.sum())} of {len(STARTS)}")
    fig = figure_rollouts(est.model_, res, demos=demos, attractor=demos.target)
    path = out_dir / "push_recovery_3d.png"
    fig.savefig(path, dpi=46)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(Path(args[0]) if args else Path(__file__).parent / "out"))
