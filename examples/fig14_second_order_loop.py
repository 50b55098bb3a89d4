"""A self-intersecting loop, first- against second-order SEDS (paper Section V.C, Fig. 14).

Usage: python examples/fig14_second_order_loop.py [OUT_DIR]   (default examples/out/)

Five synthetic demos of a one-loop path over 3 s (``synthetic_loop``). A first-order SEDS on
the positions cannot make the loop: its rollouts are solutions of an autonomous ODE in the
plane, which never cross themselves. The second-order SEDS learns the 4-D field on
``[x; v]`` (data ``[v; a]`` by finite differences, every 6th sample, K = 7, SEDS-Likelihood
with a learned Lyapunov metric P, per-block scaling); its rollouts start from the demos'
starts at rest, and the plot shows their positions. Both models are verified: the second-order
one as the 4-D field it is, in user units, with its own P.
"""

import sys
import warnings
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from seds_casadi import SEDS
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.data.preprocess import preprocess
from seds_casadi.data.states import positions
from seds_casadi.data.synthetic import synthetic_loop
from seds_casadi.simulate.rollout import rollout
from seds_casadi.simulate.states import rollout_states
from seds_casadi.verification.measures import reproduction_scores

SUBSAMPLE = 6
MAX_ITER = 500  # Ipopt iterations (docs/benchmarks.md: 150 are not enough here)
ROLLOUT = dict(dt=0.005, max_time=15.0)  # s; 5 times the demos' duration


def fit_both(raw):
    """The first-order and the second-order estimator, fitted on the loop demos."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)  # the iteration limit; reported below
        first = SEDS(n_components=7, objective="likelihood", lyapunov="identity").fit(
            preprocess(raw, subsample=SUBSAMPLE))
        states = preprocess(raw, subsample=SUBSAMPLE, motion_order=2)
        # the setup docs/theory.md section 8 describes: the likelihood, learned P, s_v the RMS speed
        second = SEDS(order=2, n_components=7, objective="likelihood", lyapunov="learned",
                      velocity_scales=(1.0,), solver_options={"max_iter": MAX_ITER}).fit(states)
    return first, second


def position_rollouts(est, raw):
    """Positions and times of rollouts from the demos' starts (at rest for order 2)."""
    x0 = np.array([demo.positions[0] for demo in raw.demos])
    if est.order == 2:
        result = rollout_states(est.model_, x0, **ROLLOUT)
        return [positions(tr) for tr in result.trajectories], result.times
    result = rollout(est.model_, x0, attractor=est.model_.attractor, **ROLLOUT)
    return result.trajectories, result.times


def main(out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    raw = synthetic_loop()
    fig = Figure(figsize=(9, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharex=True, sharey=True)
    labels = ("first order", "second order")
    for ax, label, est in zip(axes, labels, fit_both(raw), strict=True):
        paths, times = position_rollouts(est, raw)
        scores = reproduction_scores(paths, times, raw)
        status = est.solve_result_.status
        print(f"{label}: {est.verification_.statement}; n_dims = {est.model_.n_dims}; "
              f"DTW per point = {scores['dtw_per_point']:.4f} m; loops = {scores['loops']}/5; "
              f"final distance = {scores['final_distance']:.2g} m; status = {status}")
        for i, demo in enumerate(raw.demos):
            ax.plot(*demo.positions.T, color="0.6", lw=1.0, label="demos" if i == 0 else None)
        for i, path in enumerate(paths):
            ax.plot(*path.T, color="tab:red", lw=1.2, label="rollouts" if i == 0 else None)
        ax.plot(*np.array([d.positions[0] for d in raw.demos]).T, "k.", ms=5)
        ax.plot(0.0, 0.0, "k*", ms=10)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x1 (m)")
        ax.set_title(f"{label}: {est.verification_.verdict}, {scores['loops']}/5 loops, "
                     f"DTW/point {1000 * scores['dtw_per_point']:.1f} mm", fontsize=9)
    axes[0].set_ylabel("x2 (m)")
    axes[0].legend(fontsize=8, loc="upper left")
    path = out_dir / "fig14_second_order_loop.png"
    fig.savefig(path, dpi=90)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent / "out"))
