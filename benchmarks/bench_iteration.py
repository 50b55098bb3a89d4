"""Where a solve's time goes, and solver levers, for SEDS-Likelihood and SEDS-MSE in one run.

Per LASA shape (protocol P1, K = 6, EM seed 0, ``P = I``, today's defaults otherwise; the
start and problems of bench_mse_levers.py), one solve per lever from the same start:

- ``default``: the solve as a fit makes it, with the BLAS threads the process has;
- ``one thread``: the same solve with one BLAS / OpenMP thread (``seds_casadi.core.threads``,
  what ``solve`` and ``batch`` runs now use);
- ``mu adaptive``: Ipopt's ``mu_strategy = "adaptive"`` (one thread).

The solve time is split by CasADi's and Ipopt's own timers: objective (``nlp_f``), its
gradient, constraints and their Jacobian, the Hessian of the Lagrangian, the linear solves
(Ipopt's ``PDSystemSolverTotal``), the iteration callback (Python) and the rest (Ipopt's own
work).  Medians over the shapes; the time per iteration is ``solve_s / iterations``.

Usage: python benchmarks/bench_iteration.py [--shapes Angle CShape ... | --shapes all]
       [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import warnings

import numpy as np

from _common import header, table, write_section
from _results import RESULTS, Results, load, save, unsaved
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.core.threads import run_threads
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.fit.initial import feasible_start, fit_em, start_headroom_for
from seds_casadi.fit.solve import solve
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.settings import DEFAULT_MARGIN

K = 6
PATH = RESULTS / "bench_iteration.json"
OBJECTIVES = ("likelihood", "mse")
LEVERS = {"default": (False, None), "one thread": (True, None),
          "mu adaptive": (True, {"mu_strategy": "adaptive"})}
PARTS = {"objective": ("nlp_f",), "gradient": ("nlp_grad_f",), "constraints": ("nlp_g", "nlp_jac_g"),
         "Hessian": ("nlp_hess_l",), "callback": ("callback_fun",)}


def parts_of(timings: dict) -> dict[str, float]:
    """Seconds of one solve by part (:data:`PARTS`, linear solve, rest)."""
    out = {name: sum(float(timings.get(k, 0.0)) for k in keys) for name, keys in PARTS.items()}
    out["linear solve"] = float(timings.get("ipopt", {}).get("PDSystemSolverTotal", 0.0))
    out["rest"] = max(float(timings["solve_s"]) - sum(out.values()), 0.0)
    return out


def run_shape(name: str) -> list[dict]:
    demos = protocol_p1(load_lasa(name))
    X, Xd, target = demos.X, demos.Xd, demos.target
    em = fit_em(X, Xd, K, attractor=target, random_state=0)
    identity = np.eye(X.shape[1])
    headroom = start_headroom_for(X, Xd, target, identity)
    guess = feasible_start(em, X, Xd, target, DEFAULT_MARGIN, identity, headroom)
    rows = []
    for objective in OBJECTIVES:
        problem = build_problem(K, X.shape[1], X.shape[0], objective=objective)
        for lever, (one_thread, options) in LEVERS.items():
            with warnings.catch_warnings(), (run_threads() if one_thread else contextlib.nullcontext()):
                warnings.simplefilter("ignore", SolverWarning)
                r = solve(X, Xd, target, guess, objective=objective, problem=problem,
                          solver_options=options)
            rows.append({"shape": name, "objective": objective, "lever": lever,
                         "status": r.status, "iters": int(r.iterations),
                         "solve_s": float(r.timings["solve_s"]),
                         "objective_value": float(r.objective_value),
                         "parts": parts_of(r.timings)})
    return rows


def _med(rows, key):
    return statistics.median(r[key] for r in rows)


def render(results: Results) -> str:
    rows = results.rows
    shapes = sorted({r["shape"] for r in rows})
    out = ["## Where a solve goes, and solver levers (bench_iteration.py)", header(results.runs_of()),
           f"LASA, protocol P1, K = 6, EM seed 0, P = I, one solve per shape and lever from the same "
           f"start; medians over {len(shapes)} shapes. `vs default` is the median over shapes of "
           "the per-shape time ratio; `objective change` the largest relative change of the "
           "final objective against the default. Neither lever is kept as a default for the "
           "solve (the thread count is, for the whole run: EM and the metric search gain from "
           "it: the wall section). The two graph levers kept (the likelihood's sample blocks "
           "above 1000 samples, BLAS products from d = 3; scaling section) leave these 2-D "
           "graphs of fewer than 1000 samples as they were."]
    for objective in OBJECTIVES:
        mine = [r for r in rows if r["objective"] == objective]
        base = {r["shape"]: r for r in mine if r["lever"] == "default"}
        body = []
        for lever in LEVERS:
            rs = [r for r in mine if r["lever"] == lever]
            if not rs:
                continue
            ratio = statistics.median(r["solve_s"] / base[r["shape"]]["solve_s"] for r in rs)
            change = max(abs(r["objective_value"] - base[r["shape"]]["objective_value"])
                         / max(abs(base[r["shape"]]["objective_value"]), 1e-12) for r in rs)
            optimal = sum(r["status"] == "optimal" for r in rs)
            body.append([lever, _med(rs, "solve_s"), f"{ratio:.2f}", _med(rs, "iters"),
                         1e3 * statistics.median(r["solve_s"] / max(r["iters"], 1) for r in rs),
                         f"{optimal}/{len(rs)}", f"{change:.1e}"])
        out += [f"**SEDS-{objective.capitalize() if objective != 'mse' else 'MSE'}**",
                table(["lever", "solve s", "vs default", "iterations", "ms / iteration",
                       "optimal", "objective change"], body)]
        one = [r for r in mine if r["lever"] == "one thread"] or [r for r in mine
                                                                  if r["lever"] == "default"]
        names = list(one[0]["parts"])
        shares = [[n, 1e3 * statistics.median(r["parts"][n] / max(r["iters"], 1) for r in one),
                   f"{100 * statistics.median(r['parts'][n] / r['solve_s'] for r in one):.0f}%"]
                  for n in names]
        out += [f"Where an iteration goes ({one[0]['lever']}, medians over shapes):",
                table(["part", "ms / iteration", "share of the solve"], shares)]
    return "\n\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", nargs="+", default=["Angle", "CShape", "Sine"])
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="")
    args = ap.parse_args()
    published = args.shapes == ["all"]
    if args.render_only:
        stored = load(PATH)
    else:
        names = lasa_names() if published else args.shapes
        rows = []
        for name in names:
            rows += run_shape(name)
            print(name, "; ".join(f"{r['objective']}/{r['lever']}: {r['solve_s']:.2f} s "
                                  f"{r['iters']} it" for r in rows if r["shape"] == name), flush=True)
        if published:
            save(PATH, rows, note=args.note)
        stored = load(PATH) if published else unsaved(rows)
    text = render(stored)
    print(text)
    if (published or args.render_only) and not args.no_write:
        write_section("bench_iteration", text)


if __name__ == "__main__":
    main()
