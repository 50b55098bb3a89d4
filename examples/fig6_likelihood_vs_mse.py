"""The paper's Fig. 6 on LASA shapes: SEDS-Likelihood against SEDS-MSE, one small panel each.

Usage: python examples/fig6_likelihood_vs_mse.py [--k K] [--out OUT_DIR] [SHAPE ...]
       (default K = 6, shapes Angle CShape Sine WShape, examples/out/)

Both objectives get the same protocol P1 data, the same K and the same constraints; every model
is checked by the verification module (SEDS refuses an uncertified one). Top row SEDS-Likelihood,
bottom row SEDS-MSE: streamlines, demos (black) and the reproductions from the demo starts (red),
with eq. 23 on the training points in each title.
"""

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from _png import save_png
from seds_casadi import SEDS, load_lasa, protocol_p1
from seds_casadi.app.plotting import extent_of, plot_streamlines
from seds_casadi.verification.measures import eq23

SHAPES = ["Angle", "CShape", "Sine", "WShape"]
OBJECTIVES = (("likelihood", "SEDS-Likelihood"), ("mse", "SEDS-MSE"))


def panel(ax, shape: str, label: str, est, demos) -> float:
    """One small panel; returns eq. 23 on the training points."""
    report = est.verification_
    e = eq23(demos.Xd, est.predict(demos.X))
    n_demo = report.rollouts["n_demo"]
    plot_streamlines(ax, est.model_, extent_of(report, "data"), demos=demos,
                     rollouts=report.rollout_result.trajectories[:n_demo],
                     attractor=demos.target, n_grid=40, density=0.6)
    ax.set_title(f"{shape}, {label}\neq. 23 = {e:.3f}, {report.verdict}", fontsize=8)
    ax.tick_params(labelsize=6)
    ax.set_xlabel("")
    ax.set_ylabel("")
    return e


def main(shapes: list[str], k: int, out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(2.7 * len(shapes) + 0.4, 5.6), layout="constrained")
    axes = np.asarray(fig.subplots(2, len(shapes), squeeze=False))
    for col, shape in enumerate(shapes):
        demos = protocol_p1(load_lasa(shape))
        for row, (objective, label) in enumerate(OBJECTIVES):
            est = SEDS(n_components=k, objective=objective, lyapunov="identity").fit(demos)
            e = panel(axes[row, col], shape, label, est, demos)
            r = est.verification_.rollouts
            print(f"{shape} {label}: {est.verification_.statement}; eq. 23 = {e:.3f}; demo starts "
                  f"reaching the target {r['demo_converged']}/{r['n_demo']}")
    fig.suptitle(f"SEDS-Likelihood (top) against SEDS-MSE (bottom), K = {k}, LASA protocol P1",
                 fontsize=10)
    path = out_dir / "fig6_likelihood_vs_mse.png"
    save_png(fig, path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("shapes", nargs="*", default=SHAPES)
    ap.add_argument("--k", type=int, default=6)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "out")
    args = ap.parse_args()
    raise SystemExit(main(args.shapes, args.k, args.out))
