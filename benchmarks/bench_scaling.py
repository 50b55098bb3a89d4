"""Cost of a solve iteration against the number of samples T and the dimension d, and the 4-D
second-order task, in one run.

- **T**: LASA Angle (protocol P1) resampled with replacement to T = 1e3, 1e4, 1e5 samples
  (Gaussian jitter of 1% of the data's spread, so no two samples coincide), K = 6, P = I.
- **d**: ``xidot = A (xi - xi*)`` (``data.synthetic.synthetic_linear``, ``A = -I + S - S^T``),
  5 demos of 200 samples (T = 1000), K = 6, P = I, d = 2, 3, 4, 6.

Each case is one SEDS-Likelihood and one SEDS-MSE solve of at most :data:`ITERATIONS`
iterations from the default start (EM seed 0, constrained regression): the build time, the
solver's time per iteration and, for T, the time per iteration and 1000 samples (flat if the
cost is linear in T).
- **order 2** (part ``order2``, minutes): the synthetic loop of bench_second_order.py at full
  rate (5 demos, 4-D state), K = 7, SEDS-Likelihood, the default settings
  (``fit.second_order.fit_states``), one full fit: iterations, time per iteration, solve and
  wall time.
- **order 2 in 3-D** (part ``order2-6d``, minutes): the same loop lifted out of its plane
  (:func:`loop_3d`, 5 demos of 201 samples, 6-D state), K = 7, one fit with SEDS-MSE (the
  order-2 default objective) and one with SEDS-Likelihood, today's graph.

The parts not run keep their stored rows (with their runs).  One discarded round of the first
case runs first: a process's first solves were up to 3x slower (loading, first allocations).

Usage: python benchmarks/bench_scaling.py [--parts T d order2 order2-6d] [--render-only]
       [--no-write]
"""

from __future__ import annotations

import argparse
import contextlib
import time
import warnings

import numpy as np

from _common import header, table, write_section
from _results import RESULTS, load, save
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.core.threads import run_threads
from seds_casadi.data.lasa import load_lasa, protocol_p1
from seds_casadi.data.synthetic import synthetic_linear
from seds_casadi.fit.initial import feasible_start, fit_em, start_headroom_for
from seds_casadi.fit.solve import solve
from seds_casadi.nlp import lagrangian
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.settings import DEFAULT_MARGIN

K = 6
ITERATIONS = 10
PATH = RESULTS / "bench_scaling.json"
SAMPLES = (1_000, 10_000, 100_000)
DIMS = (2, 3, 4, 6)


def resampled_angle(T: int, seed: int = 0):
    demos = protocol_p1(load_lasa("Angle"))
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, demos.X.shape[0], T)
    jitter = 0.01 * demos.X.std(axis=0)
    X = demos.X[idx] + jitter * rng.standard_normal((T, 2))
    Xd = demos.Xd[idx] + 0.01 * demos.Xd.std(axis=0) * rng.standard_normal((T, 2))
    return X, Xd, demos.target


def linear_demos(d: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    S = rng.standard_normal((d, d))
    A = -np.eye(d) + 0.5 * (S - S.T)
    starts = rng.uniform(-1.0, 1.0, (5, d)) + 2.0
    demos = synthetic_linear(A, np.zeros(d), starts, n_steps=200, noise=0.05)
    return demos.X, demos.Xd, demos.target


def loop_3d(n_steps: int = 201, height: float = 0.05):
    """The synthetic loop with a third coordinate ``height sin^2(pi t / duration)``: a 3-D motion
    from rest to rest at the origin whose path leaves the loop's plane and comes back."""
    from seds_casadi.data.demos import Demo, Demos
    from seds_casadi.data.synthetic import synthetic_loop

    planar = synthetic_loop(n_steps=n_steps)
    demos = []
    for demo in planar.demos:
        t = demo.times
        z = height * np.sin(np.pi * (t - t[0]) / (t[-1] - t[0])) ** 2
        demos.append(Demo.from_positions(np.column_stack([demo.positions, z]), t))
    return Demos(tuple(demos), np.zeros(3), "synthetic_loop_3d")


TODAY = {}
BEFORE = {"SAMPLE_BLOCK": 10**9, "BLAS_MIN_DIMS": 10**9}
VARIANTS = (("likelihood", "today", TODAY), ("likelihood", "before", BEFORE), ("mse", "today", TODAY),
            ("mse", "before", BEFORE))
"""The solves of a case: the likelihood as today (sums in blocks of
``nlp.lagrangian.SAMPLE_BLOCK`` samples) and the Hessians' products over the samples on BLAS
from ``BLAS_MIN_DIMS`` on, and before (one block of all T, CasADi's reference product)."""


@contextlib.contextmanager
def lagrangian_settings(settings: dict):
    """``nlp.lagrangian``'s module settings replaced while a problem is built."""
    old = {k: getattr(lagrangian, k) for k in settings}
    for k, v in settings.items():
        setattr(lagrangian, k, v)
    try:
        yield
    finally:
        for k, v in old.items():
            setattr(lagrangian, k, v)


def capped_solves(X, Xd, target, case: dict, variants=VARIANTS) -> list[dict]:
    """One capped solve per variant: build time and the solver's time per iteration."""
    em = fit_em(X, Xd, K, attractor=target, random_state=0)
    identity = np.eye(X.shape[1])
    guess = feasible_start(em, X, Xd, target, DEFAULT_MARGIN, identity,
                           start_headroom_for(X, Xd, target, identity))
    rows = []
    for objective, label, settings in variants:
        t0 = time.perf_counter()
        with lagrangian_settings(settings):
            problem = build_problem(K, X.shape[1], X.shape[0], objective=objective)
        problem.solver("ipopt", {"max_iter": ITERATIONS})
        build_s = time.perf_counter() - t0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SolverWarning)
            r = solve(X, Xd, target, guess, objective=objective, problem=problem,
                      solver_options={"max_iter": ITERATIONS})
        iters = max(int(r.iterations), 1)
        rows.append(dict(case, objective=objective, variant=label, build_s=build_s, iters=iters,
                         objective_value=float(r.objective_value),
                         ms_per_iter=1e3 * float(r.timings["solve_s"]) / iters,
                         hess_ms=1e3 * float(r.timings.get("nlp_hess_l", 0.0))
                         / max(int(r.timings.get("n_call_nlp_hess_l", 1)), 1)))
        print(rows[-1], flush=True)
    return rows


def order2_row(label: str, settings: dict, demos=None, objective: str = "likelihood") -> dict:
    """One default second-order fit (K = 7): the 4-D synthetic loop, or ``demos``."""
    from seds_casadi.data.preprocess import preprocess
    from seds_casadi.data.synthetic import synthetic_loop
    from seds_casadi.fit.config import FitConfig
    from seds_casadi.fit.multistart import problem_for
    from seds_casadi.fit.second_order import fit_states

    states = preprocess(synthetic_loop() if demos is None else demos, motion_order=2)
    problem_for.cache_clear()  # the variants build their own problems
    t0 = time.perf_counter()
    with warnings.catch_warnings(), lagrangian_settings(settings):
        warnings.simplefilter("ignore")
        outcome = fit_states(states.X, states.Xd, states.target,
                             FitConfig(n_components=7, objective=objective))
    wall = time.perf_counter() - t0
    r = outcome.result
    iters = max(int(r.iterations), 1)
    return {"kind": "order2" if demos is None else "order2-6d", "variant": label,
            "objective": objective, "T": int(states.X.shape[0]), "d": int(states.X.shape[1]),
            "status": r.status, "iters": iters, "solve_s": float(r.timings["solve_s"]),
            "ms_per_iter": 1e3 * float(r.timings["solve_s"]) / iters, "wall_s": wall}


def measure(parts: list[str]) -> list[dict]:
    """The rows of the parts asked for."""
    rows = []
    with run_threads():
        capped_solves(*resampled_angle(SAMPLES[0]), {"kind": "warm-up"})  # first solves run slower
        if "T" in parts:
            for T in SAMPLES:
                rows += capped_solves(*resampled_angle(T), {"kind": "T", "T": T, "d": 2})
        if "d" in parts:
            for d in DIMS:
                rows += capped_solves(*linear_demos(d), {"kind": "d", "T": 1000, "d": d})
        if "order2" in parts:
            for _, label, settings in VARIANTS[:2]:
                rows.append(order2_row(label, settings))
                print(rows[-1], flush=True)
        if "order2-6d" in parts:
            for objective in ("mse", "likelihood"):
                rows.append(order2_row("today", TODAY, loop_3d(), objective))
                print(rows[-1], flush=True)
    return rows


def render(stored) -> str:
    rows = stored.rows
    t_rows = [r for r in rows if r["kind"] == "T"]
    d_rows = [r for r in rows if r["kind"] == "d"]
    runs = stored.runs_of()
    out = ["## Scaling in T and d (bench_scaling.py)", header(runs),
           f"One solve of at most {ITERATIONS} iterations per case (K = 6, P = I, the default "
           "start); `ms / iteration` is the solver's time over its iterations, `Hessian ms` one "
           "evaluation of the Hessian of the Lagrangian. T: LASA Angle resampled to T samples; "
           "d: a linear field in d dimensions, T = 1000. Graph `today`: the likelihood's sums "
           "over the samples in blocks of 1000, the Hessians' products over the samples on BLAS "
           "from d = 3 on; `before`: one block of all T samples and CasADi's reference "
           "products. Both in the same run, with today's package otherwise (the data's "
           "features as NLP parameters, compiled weight kernels)."]
    out.append(table(["objective", "graph", "T", "build s", "ms / iteration",
                      "ms / iteration / 1000 samples", "Hessian ms", "objective after the cap"],
                     [[r["objective"], r.get("variant", "-"), r["T"], r["build_s"], r["ms_per_iter"],
                       r["ms_per_iter"] / (r["T"] / 1000), r["hess_ms"],
                       f"{r['objective_value']:.10g}" if "objective_value" in r else "-"]
                      for r in t_rows]))
    out.append(table(["objective", "graph", "d", "build s", "ms / iteration", "Hessian ms",
                      "objective after the cap"],
                     [[r["objective"], r.get("variant", "-"), r["d"], r["build_s"], r["ms_per_iter"],
                       r["hess_ms"], f"{r['objective_value']:.10g}" if "objective_value" in r
                       else "-"] for r in d_rows]))
    o2 = [r for r in rows if r["kind"] == "order2"]
    if o2:
        out.append("The 4-D second-order task (synthetic loop at full rate, K = 7, "
                   "SEDS-Likelihood, default settings, one fit):")
        out.append(table(["graph", "T", "state d", "status", "iterations", "ms / iteration",
                          "solve s", "fit wall s"],
                         [[r.get("variant", "-"), r["T"], r["d"], r["status"], r["iters"],
                           r["ms_per_iter"], r["solve_s"], r["wall_s"]] for r in o2]))
    o6 = [r for r in rows if r["kind"] == "order2-6d"]
    if o6:
        out.append("A 3-D motion at order 2 (the synthetic loop lifted out of its plane, "
                   "`loop_3d`: 5 demos of 201 samples, 6-D state, K = 7, default settings, one "
                   "fit per objective):")
        out.append(table(["objective", "T", "state d", "status", "iterations", "ms / iteration",
                          "solve s", "fit wall s"],
                         [[r["objective"], r["T"], r["d"], r["status"], r["iters"],
                           r["ms_per_iter"], r["solve_s"], r["wall_s"]] for r in o6]))
    return "\n\n".join(out)


PARTS = ("T", "d", "order2", "order2-6d")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", nargs="+", choices=PARTS, default=["T", "d"])
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="")
    args = ap.parse_args()
    if not args.render_only:
        rows = measure(args.parts)
        kept = load(PATH)  # the parts not run keep their stored rows, with their runs
        rows += [r for r in kept.rows if r["kind"] not in args.parts]
        save(PATH, rows, runs=kept.runs, note=args.note)
    text = render(load(PATH))
    print(text)
    if not args.no_write:
        write_section("bench_scaling", text)


if __name__ == "__main__":
    main()
