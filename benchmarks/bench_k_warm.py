"""A K sweep warm-started from K - 1 against the default sweep (each K from its own EM fit).

Per LASA shape (protocol P1, P = I, SEDS-Likelihood, K = 1..10, one BLAS thread):

- ``fresh``: the default sweep's solve per K: EM seed 0 with K components, the default start;
- ``warm``: K = 1 as fresh; for K > 1 the optimum of K - 1 plus the component of the K
  component EM fit farthest from its components (:func:`added_component`), the priors
  rescaled, made feasible by ``fit.initial.from_model`` (the components whose rate misses the
  margin are projected).

Both sweeps choose K by BIC (``2 T J + n_parameters log T``, ``J`` the mean negative
log-likelihood).  Reported per shape: the sweep's solve time and iterations, the K chosen, and
the largest relative change of the final objective over K.

Usage: python benchmarks/bench_k_warm.py [--shapes Angle ... | --shapes all] [--render-only]
       [--no-write]
"""

from __future__ import annotations

import argparse
import math
import statistics
import warnings

import numpy as np

from _common import header, table, write_section
from _results import RESULTS, load, save
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.core.threads import run_threads
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.fit.initial import feasible_start, fit_em, from_model, start_headroom_for
from seds_casadi.fit.solve import solve
from seds_casadi.model.gmm import GMM
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.settings import DEFAULT_MARGIN

PATH = RESULTS / "bench_k_warm.json"
KS = range(1, 11)
SHAPES = ("Angle", "CShape", "GShape", "Khamesh", "Leaf_1", "Multi_Models_1", "Sine", "Worm")


def added_component(previous: GMM, em: GMM) -> GMM:
    """``previous`` with the component of ``em`` whose position mean is farthest (the smallest
    Mahalanobis distance to any of ``previous``'s, in its own ``Sigma_x``) added; its prior is
    its EM prior and the others share the rest in their proportions."""
    d = em.n_dims
    far, best = 0, -1.0
    for j in range(em.n_components):
        inv = np.linalg.inv(em.covariances[j, :d, :d])
        gaps = previous.means[:, :d] - em.means[j, :d]
        dist = float(np.min(np.einsum("ki,ij,kj->k", gaps, inv, gaps)))
        if dist > best:
            far, best = j, dist
    new = float(em.priors[far])
    return GMM(np.append(previous.priors * (1.0 - new), new),
               np.vstack([previous.means, em.means[far:far + 1]]),
               np.concatenate([previous.covariances, em.covariances[far:far + 1]]),
               previous.attractor)


def bic(r, T: int) -> float:
    return 2.0 * T * float(r.objective_value) + r.n_parameters * math.log(T)


def sweep_rows(name: str) -> list[dict]:
    """Both sweeps of one shape: one row per sweep and K."""
    demos = protocol_p1(load_lasa(name))
    X, Xd, target = demos.X, demos.Xd, demos.target
    identity = np.eye(X.shape[1])
    headroom = start_headroom_for(X, Xd, target, identity)
    rows, previous = [], None
    for K in KS:
        em = fit_em(X, Xd, K, attractor=target, random_state=0)
        problem = build_problem(K, X.shape[1], X.shape[0])
        starts = {"fresh": feasible_start(em, X, Xd, target, DEFAULT_MARGIN, identity, headroom)}
        starts["warm"] = starts["fresh"] if previous is None else from_model(
            added_component(previous, em), target, DEFAULT_MARGIN, headroom, identity)[0]
        for sweep, start in starts.items():
            with warnings.catch_warnings(), run_threads():
                warnings.simplefilter("ignore", SolverWarning)
                r = solve(X, Xd, target, start, problem=problem)
            rows.append({"shape": name, "sweep": sweep, "K": K, "status": r.status,
                         "iters": int(r.iterations), "solve_s": float(r.timings["solve_s"]),
                         "objective_value": float(r.objective_value), "bic": bic(r, X.shape[0])})
            if sweep == "warm":
                previous = r.model
    return rows


def shape_row(name: str, rows: list[dict]) -> list:
    mine = {(r["sweep"], r["K"]): r for r in rows if r["shape"] == name}
    out = [name]
    for sweep in ("fresh", "warm"):
        rs = [mine[(sweep, K)] for K in KS]
        out += [sum(r["solve_s"] for r in rs), sum(r["iters"] for r in rs),
                min(rs, key=lambda r: r["bic"])["K"], sum(r["status"] == "optimal" for r in rs)]
    change = max(abs(mine[("warm", K)]["objective_value"] - mine[("fresh", K)]["objective_value"])
                 / abs(mine[("fresh", K)]["objective_value"]) for K in KS)
    lower = sum(mine[("warm", K)]["objective_value"] < mine[("fresh", K)]["objective_value"] - 1e-9
                * abs(mine[("fresh", K)]["objective_value"]) for K in KS)
    return [*out, f"{change:.1e}", f"{lower}/{len(KS)}"]


def render(stored) -> str:
    rows = stored.rows
    names = list(dict.fromkeys(r["shape"] for r in rows))
    body = [shape_row(n, rows) for n in names]
    totals = ["all shapes", sum(b[1] for b in body), sum(b[2] for b in body), "-",
              sum(b[4] for b in body), sum(b[5] for b in body), sum(b[6] for b in body), "-",
              sum(b[8] for b in body), "-", "-"]
    ratio = statistics.median(b[5] / b[1] for b in body)
    return "\n\n".join([
        "## K sweeps warm-started from K - 1 (`benchmarks/bench_k_warm.py`)", header(stored.runs_of()),
        "SEDS-Likelihood, LASA protocol P1, P = I, K = 1..10, one BLAS thread. `fresh`: each K "
        "from its own EM fit (the default sweep's start); `warm`: K from the optimum of K - 1 "
        "plus the farthest component of the K-component EM fit, made feasible. `K` the BIC "
        "choice; `objective change` the largest relative difference of a K's final objective "
        "between the sweeps, `warm lower` the Ks whose warm optimum is lower. Not a default "
        "(it changes the optima).",
        table(["shape", "fresh solve s", "fresh iterations", "fresh K", "fresh optimal",
               "warm solve s", "warm iterations", "warm K", "warm optimal", "objective change",
               "warm lower"], [*body, totals]),
        f"- median over the shapes of the warm / fresh sweep time: {ratio:.2f}."])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", nargs="+", default=list(SHAPES))
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="")
    args = ap.parse_args()
    if args.render_only:
        stored = load(PATH)
    else:
        rows = []
        for name in (lasa_names() if args.shapes == ["all"] else args.shapes):
            rows += sweep_rows(name)
            print(name, shape_row(name, rows), flush=True)
        save(PATH, rows, note=args.note)
        stored = load(PATH)
    text = render(stored)
    print(text)
    if not args.no_write:
        write_section("bench_k_warm", text)


if __name__ == "__main__":
    main()
