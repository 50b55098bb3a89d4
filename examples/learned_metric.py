"""P = I against a learned Lyapunov metric on a LASA shape (SEDS-Likelihood, K = 6).

Usage: python examples/learned_metric.py [SHAPE] [OUT_DIR]   (default Angle, examples/out/)

Both models are certified by the verification module, each with its own V. The top row shows
streamlines, demos and level sets of V (green); the bottom row the training samples that move
away from the target in that V (red, e^T P xd > 0), which no model certified by V can follow.
"""

import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from seds_casadi import SEDS, load_lasa, protocol_p1
from seds_casadi.app.plotting import extent_of, plot_lyapunov_levels, plot_streamlines
from seds_casadi.model.lyapunov import fraction_away, lyapunov_rate
from seds_casadi.verification.measures import eq23


def main(shape: str, out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    demos = protocol_p1(load_lasa(shape))
    fig = Figure(figsize=(11, 10), layout="constrained")
    axes = fig.subplots(2, 2)
    E = demos.X - demos.target
    for col, lyapunov in enumerate(("identity", "learned")):
        est = SEDS(n_components=6, objective="likelihood", lyapunov=lyapunov).fit(demos)
        model, report = est.model_, est.verification_
        e = eq23(demos.Xd, est.predict(demos.X))
        away = fraction_away(E, demos.Xd, model.metric)
        print(f"{lyapunov}: {report.statement}; eq. 23 = {e:.3f}; {100 * away:.1f}% of samples away")
        ext = extent_of(report, "box")
        ax = axes[0, col]
        plot_streamlines(ax, model, ext, demos=demos, attractor=demos.target)
        plot_lyapunov_levels(ax, demos.target, ext, model.metric)
        ax.set_title(f"{shape}, P {'= I' if model.metric_is_identity else 'learned'}: "
                     f"{report.verdict}, eq. 23 = {e:.3f}", fontsize=9)
        ax = axes[1, col]
        moving_away = lyapunov_rate(E, demos.Xd, model.metric) > 0
        ax.plot(demos.X[~moving_away, 0], demos.X[~moving_away, 1], ".", color="0.6", ms=3)
        ax.plot(demos.X[moving_away, 0], demos.X[moving_away, 1], ".", color="tab:red", ms=4)
        plot_lyapunov_levels(ax, demos.target, ext, model.metric)
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"samples moving away in this V (red): {100 * away:.1f}%", fontsize=9)
    path = out_dir / f"{shape}_learned_metric.png"
    fig.savefig(path, dpi=100)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    args = sys.argv[1:]
    sys.exit(main(args[0] if args else "Angle",
                  Path(args[1]) if len(args) > 1 else Path(__file__).parent / "out"))
