"""The paper's Fig. 3 on a LASA shape: GMR, GPR and SEDS-Likelihood learned from the same demos.

Usage: python examples/fig3_gmr_gpr_seds.py [SHAPE] [OUT_DIR]   (default Angle, examples/out/)

GMR (EM only) and SEDS-Likelihood get K = 6, GPR one scikit-learn GaussianProcessRegressor per
output dimension (seds_casadi.fit.baselines); all three learn from the same protocol P1 data and go
through the verification module with the same settings. Each panel shows the streamlines, the
demos (black) and the verification's rollouts (red) from the demo starts and 64 random starts.
Grey shading marks where the field is slower than 1% of the demos' median speed: there a motion
practically stops (GPR's zero prior mean makes the whole region away from the demos such a
place). GPR has no Theorem 1 certificate to check: its verdict is the sampled evidence only.
"""

import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from _png import save_png
from seds_casadi import SEDS, load_lasa, protocol_p1
from seds_casadi.app.plotting import extent_of, plot_streamlines
from seds_casadi.fit.baselines import GPRBaseline
from seds_casadi.fit.initial import fit_em
from seds_casadi.verification.measures import eq23
from seds_casadi.verification.verify import verify


def models(demos) -> list:
    """(label, field) of the three methods, in the paper's order."""
    gmr = fit_em(demos.X, demos.Xd, 6, random_state=0)
    gpr = GPRBaseline().fit(demos)
    seds = SEDS(n_components=6, objective="likelihood", lyapunov="identity").fit(demos).model_
    return [("GMR (EM only)", gmr), ("GPR", gpr), ("SEDS-Likelihood", seds)]


SLOW_REL = 0.01  # shade where |f| < this * the demos' median speed


def shade_slow(ax, field, extent, speed: float, n: int = 120) -> float:
    """Grey where ``|f| < SLOW_REL * speed``; returns that fraction of the plotted square."""
    gx, gy = np.meshgrid(np.linspace(extent[0], extent[1], n), np.linspace(extent[2], extent[3], n))
    F = field(np.column_stack([gx.ravel(), gy.ravel()]))
    slow = (np.linalg.norm(F, axis=1) < SLOW_REL * speed).reshape(gx.shape)
    ax.contourf(gx, gy, slow.astype(float), levels=[0.5, 1.5], colors=["0.85"], zorder=0)
    return float(slow.mean())


def main(shape: str, out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    demos = protocol_p1(load_lasa(shape))
    fig = Figure(figsize=(13, 4.6), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, (label, field) in zip(axes, models(demos), strict=True):
        report = verify(field, demos, attractor=demos.target)
        f = field if callable(field) else field.velocity
        e = eq23(demos.Xd, f(demos.X))
        r = report.rollouts
        print(f"{label}: {report.statement}; eq. 23 = {e:.3f}; demo starts reaching the target "
              f"{r['demo_converged']}/{r['n_demo']}; spurious equilibria {len(report.spurious_equilibria)}")
        ext = extent_of(report, "box")
        slow = shade_slow(ax, f, ext, float(np.median(np.linalg.norm(demos.Xd, axis=1))))
        plot_streamlines(ax, field, ext, demos=demos, rollouts=report.rollout_result,
                         attractor=demos.target, n_grid=60, density=0.8)
        head = report.verdict if report.is_gmm else "no certificate (sampled evidence only)"
        ax.set_title(f"{label}: eq. 23 = {e:.3f}, {head}\nrollouts reaching xi*: demo starts "
                     f"{r['demo_converged']}/{r['n_demo']}, random {r['random_converged']}/"
                     f"{r['n_random']}\nspurious equilibria: {len(report.spurious_equilibria)}; "
                     f"near-still (grey): {100 * slow:.0f}%", fontsize=9)
    path = out_dir / f"fig3_{shape}_gmr_gpr_seds.png"
    fig.suptitle(f"LASA {shape}, protocol P1: three methods, one data set", fontsize=10)
    save_png(fig, path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    args = sys.argv[1:]
    sys.exit(main(args[0] if args else "Angle",
                  Path(args[1]) if len(args) > 1 else Path(__file__).parent / "out"))
