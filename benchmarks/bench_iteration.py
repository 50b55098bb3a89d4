"""Where a solve's time goes, the code before and after the speed work, and solver levers, for
SEDS-Likelihood and SEDS-MSE in one run.

Per LASA shape (protocol P1, K = 6, EM seed 0, ``P = I``, today's defaults otherwise; the
start and problems of bench_mse_levers.py), one solve per lever from the same start, all with
one BLAS / OpenMP thread (``seds_casadi.core.threads``, as ``solve`` and ``batch`` run):

- ``before``: the package at ``--before COMMIT`` (``git archive`` into a temporary folder, in a
  worker process per shape, interleaved with the others);
- ``default``: today's package;
- levers on today's package: the Hessians' sample products on BLAS in 2-D too
  (``nlp.lagrangian.BLAS_MIN_DIMS = 2``), compiled kernels off (``SEDS_CASADI_JIT=0``), Ipopt's
  ``mu_strategy = "adaptive"``, and a limited-memory (L-BFGS) start: 10 iterations with
  ``hessian_approximation = "limited-memory"``, then the exact solve from where they ended
  (both solves counted).

The solve time is split by CasADi's and Ipopt's own timers: objective (``nlp_f``), its
gradient, constraints and their Jacobian, the Hessian of the Lagrangian, the linear solves
(Ipopt's ``PDSystemSolverTotal``), the iteration callback (Python) and the rest (Ipopt's own
work).  Medians over the shapes; the time per iteration is ``solve_s / iterations``.

Usage: python benchmarks/bench_iteration.py [--shapes Angle CShape ... | --shapes all]
       [--before COMMIT] [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

from _common import ROOT, header, table, write_section
from _results import RESULTS, Results, load, save, unsaved
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.core.threads import run_threads
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.fit.initial import feasible_start, fit_em, start_headroom_for
from seds_casadi.fit.solve import solve
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.verification.measures import eq23

K = 6
PATH = RESULTS / "bench_iteration.json"
OBJECTIVES = ("likelihood", "mse")
LBFGS_ITERATIONS = 10
LEVERS = {"default": {}, "BLAS products in 2-D": {"graph": {"BLAS_MIN_DIMS": 2}},
          "compiled kernels off": {"env": {"SEDS_CASADI_JIT": "0"}},
          "mu adaptive": {"options": {"mu_strategy": "adaptive"}},
          f"L-BFGS for {LBFGS_ITERATIONS} iterations first": {"lbfgs_first": True}}
"""Lever name -> how it differs from today's default (``graph``: ``nlp.lagrangian`` settings
while the problem is built; ``env``: environment while it is built; ``options``: Ipopt's)."""
PARTS = {"objective": ("nlp_f",), "gradient": ("nlp_grad_f",), "constraints": ("nlp_g", "nlp_jac_g"),
         "Hessian": ("nlp_hess_l",), "callback": ("callback_fun",)}


def parts_of(timings: dict) -> dict[str, float]:
    """Seconds of one solve by part (:data:`PARTS`, linear solve, rest)."""
    out = {name: sum(float(timings.get(k, 0.0)) for k in keys) for name, keys in PARTS.items()}
    out["linear solve"] = float(timings.get("ipopt", {}).get("PDSystemSolverTotal", 0.0))
    out["rest"] = max(float(timings["solve_s"]) - sum(out.values()), 0.0)
    return out


def shape_start(name: str) -> tuple:
    """``(X, Xd, target, start)`` of a shape: protocol P1, EM seed 0, the default start."""
    demos = protocol_p1(load_lasa(name))
    X, Xd, target = demos.X, demos.Xd, demos.target
    em = fit_em(X, Xd, K, attractor=target, random_state=0)
    identity = np.eye(X.shape[1])
    headroom = start_headroom_for(X, Xd, target, identity)
    return X, Xd, target, feasible_start(em, X, Xd, target, DEFAULT_MARGIN, identity, headroom)


@contextlib.contextmanager
def built_with(lever: dict):
    """The lever's graph settings and environment while a problem is built."""
    from seds_casadi.nlp import lagrangian

    graph, env = lever.get("graph", {}), lever.get("env", {})
    old_graph = {k: getattr(lagrangian, k) for k in graph}
    old_env = {k: os.environ.get(k) for k in env}
    for k, v in graph.items():
        setattr(lagrangian, k, v)
    os.environ.update(env)
    try:
        yield
    finally:
        for k, v in old_graph.items():
            setattr(lagrangian, k, v)
        for k, v in old_env.items():
            os.environ.pop(k) if v is None else os.environ.__setitem__(k, v)


def one_solve(X, Xd, target, guess, objective: str, problem, lever: dict) -> dict:
    """One solve (two for the L-BFGS start) with the lever: what the tables need."""
    with warnings.catch_warnings(), run_threads():
        warnings.simplefilter("ignore", SolverWarning)
        first = None
        if lever.get("lbfgs_first"):
            first = solve(X, Xd, target, guess, objective=objective, problem=problem,
                          solver_options={"hessian_approximation": "limited-memory",
                                          "max_iter": LBFGS_ITERATIONS})
            guess = first.model
        r = solve(X, Xd, target, guess, objective=objective, problem=problem,
                  solver_options=lever.get("options"))
    parts = parts_of(r.timings)
    iters, solve_s = int(r.iterations), float(r.timings["solve_s"])
    if first is not None:
        iters += int(first.iterations)
        solve_s += float(first.timings["solve_s"])
        parts["rest"] += float(first.timings["solve_s"])
    return {"objective": objective, "status": r.status, "iters": iters, "solve_s": solve_s,
            "objective_value": float(r.objective_value), "parts": parts,
            "eq23": float(eq23(Xd, r.model.velocity(X)))}


def run_shape(name: str, levers: dict) -> list[dict]:
    """Every lever's solve of one shape, both objectives."""
    X, Xd, target, guess = shape_start(name)
    rows = []
    for objective in OBJECTIVES:
        for lever_name, lever in levers.items():
            with built_with(lever):
                problem = build_problem(K, X.shape[1], X.shape[0], objective=objective)
                problem.solver("ipopt", lever.get("options"))
            rows.append(dict(one_solve(X, Xd, target, guess, objective, problem, lever),
                             shape=name, lever=lever_name))
    return rows


def before_rows(name: str, tree: Path) -> list[dict]:
    """The default solves of one shape with the package in ``tree``, in a worker process."""
    code = (f"import sys, json; sys.path.insert(0, {str(tree)!r}); import seds_casadi; "
            f"sys.path.insert(1, {str(ROOT / 'benchmarks')!r}); import bench_iteration as b; "
            f"print(json.dumps(b.run_shape({name!r}, {{'before': {{}}}})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=dict(os.environ, PYTHONPATH=str(tree)))
    return json.loads(out.stdout.strip().splitlines()[-1])


def _med(rows, key):
    return statistics.median(r[key] for r in rows)


def lever_row(lever: str, rs: list[dict], base: dict) -> list:
    """One row of a lever table, compared with today's default per shape."""
    ratio = statistics.median(r["solve_s"] / base[r["shape"]]["solve_s"] for r in rs)
    change = max(abs(r["objective_value"] - base[r["shape"]]["objective_value"])
                 / max(abs(base[r["shape"]]["objective_value"]), 1e-12) for r in rs)
    d_iters = max(abs(r["iters"] - base[r["shape"]]["iters"]) for r in rs)
    same = sum(r["status"] == base[r["shape"]]["status"] for r in rs)
    optimal = sum(r["status"] == "optimal" for r in rs)
    return [lever, _med(rs, "solve_s"), f"{ratio:.2f}", _med(rs, "iters"),
            1e3 * statistics.median(r["solve_s"] / max(r["iters"], 1) for r in rs),
            f"{optimal}/{len(rs)}", f"{same}/{len(rs)}", f"{change:.1e}", d_iters,
            f"{statistics.fmean(r['eq23'] for r in rs):.4f}"]


def parts_table(mine: list[dict]) -> str:
    """Where an iteration goes, before and today (medians over the shapes)."""
    cols, body = ["part"], {}
    for lever in ("before", "default"):
        rs = [r for r in mine if r["lever"] == lever]
        if not rs:
            continue
        cols += [f"{lever} ms / iteration", f"{lever} share"]
        for n in rs[0]["parts"]:
            body.setdefault(n, [n]).extend(
                [1e3 * statistics.median(r["parts"][n] / max(r["iters"], 1) for r in rs),
                 f"{100 * statistics.median(r['parts'][n] / r['solve_s'] for r in rs):.0f}%"])
    return table(cols, list(body.values()))


def render(results: Results, before: str) -> str:
    rows = results.rows
    shapes = sorted({r["shape"] for r in rows})
    out = ["## Where a solve goes, and solver levers (bench_iteration.py)", header(results.runs_of()),
           f"LASA, protocol P1, K = 6, EM seed 0, P = I, one solve per shape and lever from the "
           f"same start, one BLAS thread; medians over {len(shapes)} shapes. `before`: the "
           f"package at {before} (before the solve-speed work) in the same run; `default` today's, "
           "which takes the data's features as NLP parameters, evaluates the likelihood's "
           "weights and the MSE's loss with compiled kernels and reads the iterate in the "
           "callback from CasADi's buffers, all with the same numbers. Against "
           "today's default per shape: `vs default` the median time ratio, `same status` the "
           "shapes with the same status, `objective change` the largest relative change of "
           "the final objective, `iterations change` the largest change of the iteration "
           "count; `eq. 23` the mean over the shapes (protocol P1). The L-BFGS start counts "
           "both solves' iterations and time."]
    for objective in OBJECTIVES:
        mine = [r for r in rows if r["objective"] == objective]
        base = {r["shape"]: r for r in mine if r["lever"] == "default"}
        body = [lever_row(lever, rs, base) for lever in ["before", *LEVERS]
                if (rs := [r for r in mine if r["lever"] == lever])]
        out += [f"**SEDS-{objective.capitalize() if objective != 'mse' else 'MSE'}**",
                table(["lever", "solve s", "vs default", "iterations", "ms / iteration",
                       "optimal", "same status", "objective change", "iterations change",
                       "eq. 23"], body),
                "Where an iteration goes (medians over shapes):", parts_table(mine)]
    return "\n\n".join(out)


def measure(names: list[str], before: str | None) -> list[dict]:
    """Every shape's rows, the ``before`` worker first."""
    tree = None
    if before:
        tree = Path(tempfile.mkdtemp(prefix="bench-iteration-"))
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", before], capture_output=True,
                                 check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    try:
        rows = []
        for name in names:
            mine = (before_rows(name, tree) if tree else []) + run_shape(name, LEVERS)
            rows += mine
            print(name, "; ".join(f"{r['objective']}/{r['lever']}: {r['solve_s']:.3f} s "
                                  f"{r['iters']} it" for r in mine), flush=True)
        return rows
    finally:
        if tree is not None:
            shutil.rmtree(tree, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", nargs="+", default=["Angle", "CShape", "Sine"])
    ap.add_argument("--before", default=None, help="the commit the `before` rows run")
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="")
    args = ap.parse_args()
    published = args.shapes == ["all"]
    if args.render_only:
        stored = load(PATH)
    else:
        rows = measure(lasa_names() if published else args.shapes, args.before)
        if published:
            save(PATH, rows, note=args.note or (f"before: {args.before}" if args.before else ""))
        stored = load(PATH) if published else unsaved(rows)
    notes = [run.get("note", "") for run in stored.runs_of()]
    before = next((n.split("before: ")[1] for n in notes if "before: " in n), args.before or "-")
    text = render(stored, f"commit {before}")
    print(text)
    if (published or args.render_only) and not args.no_write:
        write_section("bench_iteration", text)


if __name__ == "__main__":
    main()
