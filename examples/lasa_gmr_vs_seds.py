"""The paper's Fig. 3(a) vs 3(e) on a LASA shape: unconstrained GMR against SEDS-Likelihood.

Usage: python examples/lasa_gmr_vs_seds.py [SHAPE] [OUT_DIR]   (default Sine, examples/out/)

Both models get K = 6 on protocol P1 data and go through the verification module; the figure
shows streamlines, demos and rollouts from the verification's starts for each, and the
Vdot sign maps below (red: Vdot > 0, where V = |xi - xi*|^2 proves nothing).
"""

import sys
from pathlib import Path

from matplotlib.figure import Figure

from seds_casadi import SEDS, load_lasa, protocol_p1
from seds_casadi.app.plotting import extent_of, plot_streamlines, plot_vdot_sign
from seds_casadi.fit.initial import fit_em
from seds_casadi.verification.verify import verify


def main(shape: str, out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    demos = protocol_p1(load_lasa(shape))
    gmr = fit_em(demos.X, demos.Xd, 6, random_state=0)
    seds = SEDS(n_components=6, objective="likelihood", lyapunov="identity").fit(demos)
    fig = Figure(figsize=(11, 10), layout="constrained")
    axes = fig.subplots(2, 2)
    for col, (label, model) in enumerate((("GMR (EM only)", gmr), ("SEDS-Likelihood", seds.model_))):
        report = verify(model, demos)
        print(f"{label}: {report.statement}")
        ext = extent_of(report, "box")
        plot_streamlines(axes[0, col], model, ext, demos=demos, rollouts=report.rollout_result,
                         attractor=demos.target)
        axes[0, col].set_title(f"{shape}: {label}\n{report.verdict}, "
                               f"{len(report.spurious_equilibria)} spurious equilibria", fontsize=9)
        plot_vdot_sign(axes[1, col], model, demos.target, ext)
    path = out_dir / f"{shape}_gmr_vs_seds.png"
    fig.savefig(path, dpi=100)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(args[0] if args else "Sine",
                  Path(args[1]) if len(args) > 1 else Path(__file__).parent / "out"))
