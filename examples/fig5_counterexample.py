"""Reproduce the paper's Fig. 5: two Hurwitz linear systems whose GMR mixture is unstable.

Usage: python examples/fig5_counterexample.py [OUT_DIR]   (default examples/out/)

Writes fig5_counterexample.png and a full verification report (verify.json, report.md,
report.html) for the built-in counterexample model, and prints the verdict.
"""

import sys
from pathlib import Path

import numpy as np

from seds_casadi.app.plotting import figure_counterexample
from seds_casadi.app.report import write_report
from seds_casadi.model.zoo import counterexample
from seds_casadi.simulate.rollout import rollout
from seds_casadi.verification.verify import verify


def main(out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    model = counterexample()
    A, _ = model.linear_systems()
    for k, a in enumerate(A):
        print(f"A^{k + 1} = {a.round(6).tolist()}, eigenvalues {np.linalg.eigvals(a).round(3)}")
    # starts on the line xi2 = xi1 converge; tiny offsets from it diverge along [1, -1]
    starts = np.array([[3.0, 3.0], [-3.0, -3.0], [2.0, 2.05], [-2.0, -2.05], [1.0, 0.9]])
    res = rollout(model, starts, attractor=np.zeros(2), dt=1e-3, max_time=5.0, tol=1e-3,
                  divergence_factor=3.0)
    for x0, c, dv in zip(starts, res.converged, res.diverged, strict=True):
        print(f"rollout from {x0.tolist()}: {'converged' if c else 'diverged' if dv else 'stalled'}")
    fig = figure_counterexample(model, rollouts=res)
    fig_path = out_dir / "fig5_counterexample.png"
    fig.savefig(fig_path, dpi=110)
    rep = verify(model)
    paths = write_report(out_dir / "report", model, rep, title="Paper eq. 11-12 counterexample")
    print(rep.summary())
    print(f"wrote {fig_path} and {paths['html']}")
    return 0 if not rep.certified else 1  # the verifier must refuse this model


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent / "out"))
