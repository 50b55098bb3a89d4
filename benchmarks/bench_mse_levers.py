"""SEDS-MSE speed levers that change the start or the Hessian, against the default, in one run.

Per LASA shape (protocol P1, K = 6, EM seed 0, today's defaults otherwise), from the same
constrained-regression start:

- ``default``: one SEDS-MSE solve, exact Hessian;
- ``from likelihood``: a SEDS-Likelihood solve, then SEDS-MSE from its optimum (the time is
  both solves);
- ``Gauss-Newton, then exact``: a Gauss-Newton SEDS-MSE solve of at most
  :data:`GAUSS_NEWTON_ITERATIONS` iterations, then an exact-Hessian solve from its result (two
  solves: Ipopt cannot switch Hessians in mid-solve; without the cap, the two solves on LASA
  Angle took 3150 iterations and 109 s).

Each problem is built once per shape and objective and reused; times are the solver calls.

Usage: python benchmarks/bench_mse_levers.py [--shapes Angle CShape ...] [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import json
import statistics
import warnings

import numpy as np

from _common import header, table, write_section
from _results import RESULTS, Results, load, save, unsaved
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.fit.initial import feasible_start as initial_guess
from seds_casadi.fit.initial import fit_em, start_headroom_for
from seds_casadi.fit.solve import solve
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.verification.measures import eq23

K = 6
PATH = RESULTS / "bench_mse_levers.json"
LEVERS = ("default", "from likelihood", "Gauss-Newton, then exact")
GAUSS_NEWTON_ITERATIONS = 100


def run_shape(name: str) -> list[dict]:
    demos = protocol_p1(load_lasa(name))
    X, Xd, target = demos.X, demos.Xd, demos.target
    em = fit_em(X, Xd, K, attractor=target, random_state=0)
    # the start fit_seds makes: the constrained regression with its headroom above the floor
    identity = np.eye(X.shape[1])
    headroom = start_headroom_for(X, Xd, target, identity)
    guess = initial_guess(em, X, Xd, target, DEFAULT_MARGIN, identity, headroom)
    mse = build_problem(K, X.shape[1], X.shape[0], objective="mse")
    lik = build_problem(K, X.shape[1], X.shape[0], objective="likelihood")

    def one(start, objective="mse", problem=mse, options=None):
        return solve(X, Xd, target, start, objective=objective, problem=problem,
                     solver_options=options)

    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        plans = {
            "default": lambda: [one(guess)],
            "from likelihood": lambda: (lambda r: [r, one(r.model)])(
                one(guess, "likelihood", lik)),
            "Gauss-Newton, then exact": lambda: (lambda r: [r, one(r.model)])(
                one(guess, options={"hessian": "gauss-newton", "max_iter": GAUSS_NEWTON_ITERATIONS})),
        }
        for lever in LEVERS:
            steps = plans[lever]()
            last = steps[-1]
            rows.append({"shape": name, "lever": lever, "status": last.status,
                         "iters": sum(int(s.iterations) for s in steps),
                         "solve_s": sum(float(s.timings["solve_s"]) for s in steps),
                         "eq23": float(eq23(Xd, last.model.velocity(X))),
                         "objective": float(last.objective_value)})
    return rows


def render(stored: Results) -> str:
    rows, summary = stored.rows, []
    for lever in LEVERS:
        sel = [r for r in rows if r["lever"] == lever]
        summary.append([lever, len(sel), sum(r["status"] == "optimal" for r in sel),
                        f"{statistics.median(r['iters'] for r in sel):.0f}",
                        f"{statistics.median(r['solve_s'] for r in sel):.2f}",
                        f"{statistics.fmean(r['eq23'] for r in sel):.4f}"])
    by_shape = {}
    for r in rows:
        by_shape.setdefault(r["shape"], {})[r["lever"]] = r
    per = [[shape] + [f"{c[lv]['status']} / {c[lv]['iters']} / {c[lv]['solve_s']:.2f} / "
                      f"{c[lv]['eq23']:.3f}" for lv in LEVERS] for shape, c in by_shape.items()]
    return "\n".join([
        header(stored.runs_of()), "",
        f"K = {K}, EM seed 0, the constrained-regression start, today's defaults otherwise; "
        "iterations and solve time are summed over a lever's solves (solvers built beforehand); "
        f"status and eq. 23 are the final solve's. The Gauss-Newton solve stops after at most "
        f"{GAUSS_NEWTON_ITERATIONS} iterations.", "",
        table(["lever", "shapes", "optimal", "median iterations", "median solve [s]",
               "mean eq. 23"], summary), "",
        "Per shape (status / iterations / solve s / eq. 23):", "",
        table(["shape", *LEVERS], per), ""])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", nargs="+")
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    published = not args.shapes  # a subset is a check, printed only
    stored = load(PATH)
    if not args.render_only:
        rows = []
        for name in args.shapes or lasa_names():
            rows += run_shape(name)
            print(json.dumps(rows[-3:]), flush=True)
            if published:
                save(PATH, rows)  # saved as it goes: a long run can be cut
        stored = load(PATH) if published else unsaved(rows)
    body = render(stored)
    print(body)
    if not args.no_write and (published or args.render_only):
        write_section("bench_mse_levers", "## SEDS-MSE: a likelihood start and a Gauss-Newton "
                      "first solve (`benchmarks/bench_mse_levers.py`)\n\n" + body)


if __name__ == "__main__":
    main()
