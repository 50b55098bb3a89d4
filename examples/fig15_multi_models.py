"""The paper's Fig. 15 on LASA: several ways of doing one task, learned as one certified model.

Usage: python examples/fig15_multi_models.py [--k K] [--out OUT_DIR] [SHAPE ...]
       (default K = 7 as in the paper, the four Multi_Models shapes, examples/out/)

Each Multi_Models shape has demos that reach one target by two or three different routes. All
of a shape's demos are pooled, without saying which route each belongs to, and learned by
SEDS-Likelihood as one model, which the verification module certifies. Each panel shows the
streamlines, the demos coloured by route, the reproductions from the demo starts (red) and the
rollouts from 64 random starts in the sample box (orange), which switch smoothly between the
routes on their way to the target.
"""

import argparse
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from _png import save_png
from seds_casadi import SEDS, load_lasa, protocol_p1
from seds_casadi.app.plotting import extent_of, plot_streamlines
from seds_casadi.verification.measures import eq23

SHAPES = [f"Multi_Models_{i}" for i in range(1, 5)]
ROUTE_RADIUS_REL = 0.2  # demos starting within this fraction of the data extent share a route
ROUTE_COLORS = ("tab:blue", "tab:green", "tab:purple", "tab:brown")


def routes(demos) -> list[int]:
    """A route index per demo: demos whose starts lie close together share one."""
    starts = np.array([d.positions[0] for d in demos.demos])
    radius = ROUTE_RADIUS_REL * float(np.max(np.ptp(demos.X, axis=0)))
    heads, labels = [], []
    for s in starts:
        near = [i for i, h in enumerate(heads) if np.linalg.norm(s - h) < radius]
        if not near:
            heads.append(s)
        labels.append(near[0] if near else len(heads) - 1)
    return labels


def panel(ax, shape: str, est, demos) -> tuple[float, int]:
    """One panel; returns eq. 23 and the number of routes."""
    report = est.verification_
    n_demo = report.rollouts["n_demo"]
    paths = report.rollout_result.trajectories
    plot_streamlines(ax, est.model_, extent_of(report, "box"), attractor=demos.target,
                     rollouts=paths[:n_demo], n_grid=50, density=0.7)
    for path in paths[n_demo:]:
        ax.plot(path[:, 0], path[:, 1], "-", color="tab:orange", lw=0.6, alpha=0.6)
    labels = routes(demos)
    for demo, lab in zip(demos.demos, labels, strict=True):
        ax.plot(demo.positions[:, 0], demo.positions[:, 1], "-", lw=2.0,
                color=ROUTE_COLORS[lab % len(ROUTE_COLORS)])
    e = eq23(demos.Xd, est.predict(demos.X))
    r = report.rollouts
    ax.set_title(f"{shape}: {max(labels) + 1} routes, K = {est.n_components_}\n{report.verdict}, "
                 f"eq. 23 = {e:.3f}\nreaching xi*: demo starts {r['demo_converged']}/{r['n_demo']}, "
                 f"random {r['random_converged']}/{r['n_random']}", fontsize=8)
    ax.tick_params(labelsize=6)
    return e, max(labels) + 1


def main(shapes: list[str], k: int, out_dir: Path) -> int:
    out_dir.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(3.3 * len(shapes) + 0.4, 3.9), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(shapes)))
    for ax, shape in zip(axes, shapes, strict=True):
        demos = protocol_p1(load_lasa(shape))
        est = SEDS(n_components=k, objective="likelihood", lyapunov="identity").fit(demos)
        e, n_routes = panel(ax, shape, est, demos)
        r = est.verification_.rollouts
        print(f"{shape}: {est.verification_.statement}; {n_routes} routes; eq. 23 = {e:.3f}; "
              f"demo starts reaching the target {r['demo_converged']}/{r['n_demo']}; random starts "
              f"{r['random_converged']}/{r['n_random']}")
    fig.suptitle("One SEDS-Likelihood model per shape for all its routes (LASA Multi_Models, P1)",
                 fontsize=10)
    path = out_dir / "fig15_multi_models.png"
    save_png(fig, path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("shapes", nargs="*", default=SHAPES)
    ap.add_argument("--k", type=int, default=7)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "out")
    args = ap.parse_args()
    raise SystemExit(main(args.shapes, args.k, args.out))
