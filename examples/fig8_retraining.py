"""The paper's Fig. 8: add demonstrations where the model had none and retrain from it.

Usage: python examples/fig8_retraining.py [SHAPE] [OUT_DIR]   (default CShape, examples/out/)

SEDS-Likelihood (K = 5, protocol P1) learns from the 4 demos on one side of the starts (sorted
by their first coordinate); the other 3 are then added and the model is retrained from the
previous one (``SEDS(warm_start=True)``; the fit gets all 7 demos, the previous model is only
the start).  A fresh fit on all 7 is the reference.  The figure shows the previous model and
the retrained one with rollouts from the new demos' starts.
"""

import sys
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from seds_casadi import SEDS, Demos, load_lasa, protocol_p1
from seds_casadi.app.plotting import plot_streamlines
from seds_casadi.simulate.rollout import rollout
from seds_casadi.verification.measures import eq23

K = 5
N_OLD = 4


def split(demos) -> tuple[Demos, Demos]:
    """The ``N_OLD`` demos whose starts have the smallest first coordinate, and the others."""
    order = np.argsort([demo.positions[0, 0] for demo in demos.demos])
    pick = [demos.demos[i] for i in order]
    return (Demos(tuple(pick[:N_OLD]), demos.target, "old"),
            Demos(tuple(pick[N_OLD:]), demos.target, "new"))


def scores(model, old, new) -> str:
    return (f"eq. 23 old demos = {eq23(old.Xd, model.velocity(old.X)):.4f}, new demos = "
            f"{eq23(new.Xd, model.velocity(new.X)):.4f}")


def main(shape: str, out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    everything = protocol_p1(load_lasa(shape))
    old, new = split(everything)
    est = SEDS(n_components=K, warm_start=True, objective="likelihood", lyapunov="identity").fit(old)
    previous = est.model_
    print(f"previous (4 demos): {est.verification_.statement}; {scores(previous, old, new)}")
    t0 = time.perf_counter()
    est.fit(everything)
    warm_s = time.perf_counter() - t0
    print(f"retrained (warm start, 7 demos): {est.verification_.statement}; "
          f"{scores(est.model_, old, new)}; {warm_s:.2f} s; start: "
          f"{est.solve_result_.info['warm_start']['message']}")
    t0 = time.perf_counter()
    fresh = SEDS(n_components=K, objective="likelihood", lyapunov="identity").fit(everything)
    print(f"fresh (7 demos): {fresh.verification_.statement}; {scores(fresh.model_, old, new)}; "
          f"{time.perf_counter() - t0:.2f} s")
    fig = Figure(figsize=(11, 5), layout="constrained")
    lo, hi = everything.X.min(axis=0), everything.X.max(axis=0)
    pad = 0.25 * (hi - lo)
    extent = (lo[0] - pad[0], hi[0] + pad[0], lo[1] - pad[1], hi[1] + pad[1])
    starts = np.stack([demo.positions[0] for demo in new.demos])
    for ax, model, title in zip(fig.subplots(1, 2), (previous, est.model_),
                                ("(a) learned from 4 demos (black); 3 new demos (blue)",
                                 "(b) retrained from (a) with all 7 demos"), strict=True):
        res = rollout(model, starts, attractor=everything.target)
        plot_streamlines(ax, model, extent, demos=old, rollouts=res, attractor=everything.target,
                         density=0.9)
        for i, demo in enumerate(new.demos):
            ax.plot(*demo.positions.T, "-", color="tab:blue", lw=1.6,
                    label="new demos" if i == 0 else None)
        ax.set_title(f"{shape}: {title}", fontsize=9)
        ax.legend(loc="lower right", fontsize=7)
    path = out_dir / f"{shape}_retraining.png"
    fig.savefig(path, dpi=65)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(args[0] if args else "CShape",
                  Path(args[1]) if len(args) > 1 else Path(__file__).parent / "out"))
