"""Solver benchmark: Ipopt exact / limited-memory / SQP on LASA shapes (protocol P1, K = 6).

Keeps the rows in benchmarks/results/bench_solvers_OBJECTIVE.json, writes its section of
docs/benchmarks.md between the bench_solvers markers and prints it.

    python benchmarks/bench_solvers.py [--objective likelihood] [--shapes Angle CShape Sine]
        [--repeats 1] [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

from _common import header, write_section
from _results import RESULTS, Results, load, save, unsaved
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.data.lasa import load_lasa, protocol_p1
from seds_casadi.fit.initial import fit_em, stabilize
from seds_casadi.fit.solve import solve
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.verification.measures import eq23


def run_one(shape: str, solver: str, objective: str, K: int, repeats: int) -> dict:
    demos = protocol_p1(load_lasa(shape))
    X, Xd = demos.X, demos.Xd
    guess = stabilize(fit_em(X, Xd, K, attractor=demos.target, random_state=0),
                      margin=DEFAULT_MARGIN)
    rows = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        problem = build_problem(K, 2, X.shape[0], objective=objective)
        t_sym = time.perf_counter() - t0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SolverWarning)
            res = solve(X, Xd, demos.target, guess, objective=objective, solver=solver,
                        problem=problem)
        t = res.timings
        ip = t.get("ipopt", {})
        rows.append({
            "build": t_sym + t["build_s"], "solve": t["solve_s"], "iters": int(res.iterations),
            "f": t.get("nlp_f", 0.0) + t.get("nlp_fg", 0.0),
            "grad": t.get("nlp_grad_f", 0.0) + t.get("nlp_jac_g", 0.0) + t.get("nlp_jac_fg", 0.0),
            "hess": t.get("nlp_hess_l", 0.0),
            "lin": ip.get("LinearSystemFactorization", 0.0) + ip.get("LinearSystemBackSolve", 0.0)
            if ip else float("nan"),
            "status": res.status, "eq23": eq23(Xd, res.model.velocity(X)),
            "obj": res.objective_value, "n": int(X.shape[0]),
        })
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]
           if isinstance(rows[0][k], float) and k != "eq23"}
    return {"shape": shape, "solver": solver, "repeats": repeats, "K": K, **rows[-1], **med}


def render(stored: Results, objective: str) -> str:
    first = stored.rows[0] if stored.rows else {"K": "-", "repeats": "-"}
    lines = [
        f"## Solvers, {objective} (benchmarks/bench_solvers.py)",
        "",
        header(stored.runs_of()),
        f"Protocol P1, K = {first['K']}, objective {objective}, margin {DEFAULT_MARGIN:g} 1/s, "
        f"initial guess Algorithm 1 (EM seed 0); median of {first['repeats']} run(s). "
        "build = symbolic problem + solver construction; solve = wall time of the solver "
        "call; f / grad / Hessian = CasADi `t_wall_nlp_*` totals (grad includes the "
        "constraint Jacobian); lin. = Ipopt's LinearSystemFactorization + BackSolve.",
        "",
        "| shape | T | solver | status | iters | build s | solve s | f s | grad s | Hessian s "
        "| lin. s | objective | eq. 23 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [f"| {r['shape']} | {r['n']} | {r['solver']} | {r['status']} | {r['iters']} | "
              f"{r['build']:.3f} | {r['solve']:.3f} | {r['f']:.3f} | {r['grad']:.3f} | "
              f"{r['hess']:.3f} | {r['lin']:.3f} | {r['obj']:.4f} | {r['eq23']:.3f} |"
              for r in stored.rows]
    return "\n".join(lines) + "\n"


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--shapes", nargs="+", default=["Angle", "CShape", "Sine"])
    ap.add_argument("--solvers", nargs="+", default=["ipopt", "ipopt-lbfgs", "sqp"])
    ap.add_argument("--objective", default="likelihood")
    ap.add_argument("--K", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--render-only", action="store_true",
                    help="re-render the table from benchmarks/results/ without solving")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    path = RESULTS / f"bench_solvers_{args.objective}.json"
    published = all(getattr(args, k) == ap.get_default(k) for k in ("shapes", "solvers", "K"))
    stored = load(path)
    if not args.render_only:
        rows = []
        for shape in args.shapes:
            for solver in args.solvers:
                rows.append(run_one(shape, solver, args.objective, args.K, args.repeats))
                print(rows[-1], flush=True)
        if published:  # other shapes, solvers or K are a check, printed only
            save(path, rows)
        stored = load(path) if published else unsaved(rows)
    section = render(stored, args.objective)
    print(section)
    if not args.no_write and (published or args.render_only):
        write_section(f"bench_solvers_{args.objective}", section)
    return section

if __name__ == "__main__":
    main()
