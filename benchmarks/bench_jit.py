"""Compiled Hessian kernels and worker processes: what they buy, measured in one run.

1. The MSE Hessian of the Lagrangian at K = 6 on LASA Angle (T = 696): milliseconds per
   evaluation in today's natural-parameter form and in the per-sample form it replaced, each
   interpreted and compiled, with the one-time compile and the two forms' difference.
2. One SEDS-MSE solve (K = 6, Angle) and one SEDS-Likelihood solve, JIT off and on.
3. The SEDS-Likelihood K sweep (1..10) on a few shapes, serial and with ``n_jobs = 2``.

Usage: python benchmarks/bench_jit.py [--shapes Angle CShape Sine | --shapes all] [--render-only]
       [--no-write]

``--shapes all`` is the published run: its table cells are kept in
benchmarks/results/bench_jit.json and written into docs/benchmarks.md; a few shapes (the
default) are a check, printed only.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
import warnings

import numpy as np

from _common import header, median_time, table, write_section
from _results import RESULTS, Results, load, save, unsaved
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.data.lasa import load_lasa, protocol_p1
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.initial import fit_em, stabilize
from seds_casadi.fit.selection import fit_seds
from seds_casadi.fit.solve import solve
from seds_casadi.nlp.problem import build_problem
from seds_casadi.nlp.scaling import Scaling
from seds_casadi.nlp.settings import DEFAULT_MARGIN

PATH = RESULTS / "bench_jit.json"


def terms_hessian(pb, T: int):
    """The MSE Hessian in the form it had before the natural parameters: one mapped per-sample
    SX Hessian in the packed component terms (lagrangian.structured_hessian)."""
    import casadi as ca

    from seds_casadi.nlp.lagrangian import stability_symbols, structured_hessian
    from seds_casadi.nlp.objectives import component_terms

    layout, p = pb.layout, pb.nlp["p"]
    pv = pb.parameter_vector
    X, Xd, xs, _, margin = pv.split(p)
    theta_sx, stab_sx = ca.SX.sym("theta", layout.size), stability_symbols(layout)
    terms, g = component_terms(theta_sx, layout, pb.cov_floor, stab_sx[0], pb.delta, stab_sx[1])
    return structured_hessian(layout, T, pb.nlp["x"], p, X, Xd, xs, theta_sx, stab_sx,
                              (margin, pv.metric_part(p)[0]), terms, g, pb.density_weight)[0]


def hessian_times(demos) -> list:
    """Rows (form, kernel, build s, one Hessian ms, max relative difference to the other form)."""
    rows = []
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as cache:
        os.environ["SEDS_CASADI_CACHE_DIR"] = cache  # a cold cache: the compile is measured
        for label, flag in (("interpreted (SEDS_CASADI_JIT=0)", "0"),
                            ("compiled, cold cache (includes the C compile)", "1")):
            os.environ["SEDS_CASADI_JIT"] = flag
            t0 = time.perf_counter()
            pb = build_problem(6, 2, demos.n_samples, objective="mse")
            build_natural = time.perf_counter() - t0
            t0 = time.perf_counter()
            old = terms_hessian(pb, demos.n_samples)
            build_terms = time.perf_counter() - t0
            scaling = Scaling.from_data(demos.X, demos.Xd, demos.target)
            p = pb.parameters(demos.X, demos.Xd, scaling, np.eye(2))
            theta = 0.1 * rng.standard_normal(pb.layout.size)
            lam = rng.standard_normal(pb.lbg.size)
            H_new = np.asarray(pb.hess_lag(theta, p, 1.0, lam))
            H_old = np.asarray(old(theta, p, 1.0, lam))
            gap = float(np.abs(H_new - H_old).max() / np.abs(H_old).max())
            for form, fn, build in (("per-sample, in the packed terms (before)", old, build_terms),
                                    ("natural parameters (today)", pb.hess_lag, build_natural)):
                ms = 1e3 * median_time(lambda fn=fn, p=p, t=theta, lam=lam: fn(t, p, 1.0, lam), 7)
                rows.append([form, label, f"{build:.2f}", f"{ms:.1f}", f"{gap:.1e}"])
    os.environ.pop("SEDS_CASADI_CACHE_DIR")
    return rows


def solve_times(demos) -> list:
    em = fit_em(demos.X, demos.Xd, 6, attractor=demos.target, random_state=0)
    guess = stabilize(em, demos.target, margin=DEFAULT_MARGIN)
    rows = []
    for objective in ("mse", "likelihood"):
        for flag in ("0", "1"):
            os.environ["SEDS_CASADI_JIT"] = flag
            pb = build_problem(6, 2, demos.n_samples, objective=objective)
            pb.solver()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SolverWarning)
                t0 = time.perf_counter()
                res = solve(demos.X, demos.Xd, demos.target, guess, objective=objective, problem=pb)
            rows.append([objective, "on" if flag == "1" else "off", res.status, res.iterations,
                         f"{time.perf_counter() - t0:.2f}", f"{res.objective_value:.6g}"])
    os.environ.pop("SEDS_CASADI_JIT")
    return rows


def sweep_times(shapes) -> list:
    rows = []
    for name in shapes:
        demos = protocol_p1(load_lasa(name))
        row = [name]
        results = []
        for n_jobs in (1, 2):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", SolverWarning)
                t0 = time.perf_counter()
                out = fit_seds(demos.X, demos.Xd, demos.target, FitConfig(k_range=(1, 10), n_jobs=n_jobs))
            row.append(f"{time.perf_counter() - t0:.1f}")
            results.append(out)
        same = all(abs(results[0].bic[k] - results[1].bic[k]) <= 1e-10 * abs(results[0].bic[k])
                   for k in results[0].bic if results[0].bic[k] is not None)
        row += [f"{float(row[1]) / float(row[2]):.2f}", results[0].n_components,
                "yes" if same and results[0].n_components == results[1].n_components else "NO"]
        rows.append(row)
        print(row, flush=True)
    if len(rows) > 1:
        serial, parallel = (sum(float(r[i]) for r in rows) for i in (1, 2))
        rows.append([f"all {len(rows)} shapes", f"{serial:.1f}", f"{parallel:.1f}",
                     f"{serial / parallel:.2f}", "-",
                     "yes" if all(r[-1] == "yes" for r in rows) else "NO"])
    return rows


def _ratio(rows: list, i: int, j: int) -> str:
    return f"{float(rows[i][3]) / float(rows[j][3]):.2f}"


def render(stored: Results) -> str:
    h, s, w = ([r["cells"] for r in stored.rows if r["table"] == name]
               for name in ("hessian", "solve", "sweep"))
    return "\n".join([
        "## Compiled kernels and worker processes (`benchmarks/bench_jit.py`)", "",
        header(stored.runs_of()), "",
        "MSE Hessian of the Lagrangian, K = 6, LASA Angle (T = 696), median of 7 evaluations, "
        "the form it had before its natural parameters and today's, each interpreted and "
        "compiled, in one run:", "",
        table(["form", "kernel", "build [s]", "one Hessian [ms]", "max rel. difference"], h), "",
        f"- today's / the earlier form's Hessian time: {_ratio(h, 1, 0)} interpreted, "
        f"{_ratio(h, 3, 2)} compiled; compiled / interpreted (today's): {_ratio(h, 3, 1)}. "
        "A warm cache loads a kernel in milliseconds.", "",
        "One solve, K = 6, Angle, Algorithm 1 start (the solver built beforehand):", "",
        table(["objective", "JIT", "status", "iterations", "solve [s]", "objective value"], s), "",
        "SEDS-Likelihood K sweep 1..10 (one start per K), serial and in 2 worker processes:", "",
        table(["shape", "serial [s]", "n_jobs = 2 [s]", "speed-up", "K chosen", "same BIC curve (1e-10)"],
              w), ""])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", nargs="+", default=["Angle", "CShape", "Sine"],
                    help="shapes of the K sweep, or 'all' for the 30 LASA shapes")
    ap.add_argument("--render-only", action="store_true",
                    help="re-render the tables from benchmarks/results/ without measuring")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    published = args.shapes == ["all"]  # the docs' table; a few shapes are a check
    if published:
        from seds_casadi.data.lasa import lasa_names

        args.shapes = lasa_names()
    stored = load(PATH)
    if not args.render_only:
        demos = protocol_p1(load_lasa("Angle"))
        h = hessian_times(demos)
        print(h, flush=True)
        s = solve_times(demos)
        print(s, flush=True)
        w = sweep_times(args.shapes)
        rows = [{"table": name, "cells": cells}
                for name, part in (("hessian", h), ("solve", s), ("sweep", w)) for cells in part]
        if published:
            save(PATH, rows)
        stored = load(PATH) if published else unsaved(rows)
    text = render(stored)
    print(text)
    if not args.no_write and (published or args.render_only):
        write_section("bench_jit", text)

if __name__ == "__main__":
    main()
