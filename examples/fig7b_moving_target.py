"""The paper's Figs. 7(b) and 11: the target moves during the motion and the learned field follows.

Usage: python examples/fig7b_moving_target.py [SHAPE] [OUT_DIR]   (default Angle, examples/out/)

SEDS-Likelihood (K = 5, protocol P1) is rolled out from the first demo's start three ways: to
the fixed target; with the target displaced at t = 1.5 s (Fig. 7b; Fig. 11 displaces it at
t = 2 s); and with the target moving steadily from t = 0.5 s to 2.5 s, without and with a
feed-forward of the target's velocity.  The field is translated with the target,
``f(xi - xi*(t) + xi*_0)``; without feed-forward it lags a target that keeps moving (printed:
the distance just before the target stops), so convergence is judged after the target stops.
With feed-forward the motion relative to the target is the learned one.
"""

import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from seds_casadi import SEDS, load_lasa, protocol_p1
from seds_casadi.app.plotting import plot_streamlines
from seds_casadi.simulate.motion import TargetPath
from seds_casadi.simulate.rollout import rollout
from seds_casadi.verification.measures import final_distance, tracking_error

DISPLACED_AT = 1.5  # s, as in Fig. 7(b)
MOVE = (2.0, 4.0)  # s: the steadily moving target's start and stop


def scenarios(model, demos) -> dict:
    """Name -> RolloutResult for the fixed, displaced and moving targets."""
    start = demos.demos[0].positions[:1]
    x0 = demos.target
    span = np.ptp(demos.X, axis=0)
    shift = np.array([0.3, -0.35]) * span  # where the target is displaced to
    common = {"dt": 2e-3, "max_time": 12.0}
    moving = TargetPath([0.0, MOVE[0], MOVE[1]], [x0, x0, x0 + np.array([0.3, 0.3]) * span])
    return {
        "fixed target": rollout(model, start, attractor=x0, **common),
        f"target displaced at t = {DISPLACED_AT} s": rollout(
            model, start, attractor=lambda t: x0 + shift if t >= DISPLACED_AT else x0,
            settle_time=DISPLACED_AT, **common),
        "moving target, no feed-forward": rollout(model, start, attractor=moving, **common),
        "moving target, feed-forward": rollout(model, start, attractor=moving, feed_forward=True,
                                               **common),
    }


def main(shape: str, out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    demos = protocol_p1(load_lasa(shape))
    model = SEDS(n_components=5, objective="likelihood", lyapunov="identity").fit(demos).model_
    runs = scenarios(model, demos)
    fig = Figure(figsize=(12, 5), layout="constrained")
    ax, ax_d = fig.subplots(1, 2)
    lo, hi = demos.X.min(axis=0), demos.X.max(axis=0)
    pad = 0.45 * (hi - lo)
    plot_streamlines(ax, model, (lo[0] - pad[0], hi[0] + pad[0], lo[1] - pad[1], hi[1] + pad[1]),
                     demos=demos, attractor=demos.target, density=0.8)
    colors = ("tab:blue", "tab:purple", "tab:orange", "tab:red")
    for (name, res), color in zip(runs.items(), colors, strict=True):
        path, t, tg = res.trajectories[0], res.times[0], res.targets[0]
        ax.plot(path[:, 0], path[:, 1], color=color, lw=1.0 if name == "fixed target" else 2.0,
                label=name)
        ax.plot(tg[-1, 0], tg[-1, 1], "*", color=color, mec="k", ms=12)
        ax_d.semilogy(t, np.maximum(tracking_error(path, tg), 1e-6), color=color, label=name)
        lag = tracking_error(path, tg)[np.searchsorted(t, MOVE[1] - 0.1)]
        print(f"{name}: converged {bool(res.converged[0])}, final distance "
              f"{final_distance(path, tg):.3g} (tol {res.tol:.3g}) after the target stopped at "
              f"t = {res.settle_time:g} s, distance to the target at t = {MOVE[1] - 0.1:g} s "
              f"{lag:.3g}")
    ax.plot(*np.asarray(runs["moving target, feed-forward"].targets[0]).T, "--", color="tab:green",
            lw=1.5, label="moving target's path")
    ax.legend(loc="lower left", fontsize=7)
    ax.set_title(f"{shape}: SEDS-Likelihood, target moved during the motion", fontsize=9)
    ax_d.axvline(DISPLACED_AT, color="k", ls=":", lw=0.8)
    ax_d.axvspan(*MOVE, color="tab:green", alpha=0.1, label="target moving")
    ax_d.set_xlim(0, 8)
    ax_d.set_xlabel("t [s]")
    ax_d.set_ylabel("distance to the current target [mm]")
    ax_d.legend(fontsize=7)
    path = out_dir / f"{shape}_moving_target.png"
    fig.savefig(path, dpi=75)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(args[0] if args else "Angle",
                  Path(args[1]) if len(args) > 1 else Path(__file__).parent / "out"))
