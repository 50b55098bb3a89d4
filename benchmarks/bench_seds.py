"""SEDS-Likelihood and SEDS-MSE on the 30 LASA shapes under protocol P1.

Per shape and objective: K = 6 (one solve, and the best of ``--starts`` EM seeds) and K by BIC
(likelihood: SEDS BIC over K = 1..10; MSE: K from the EM BIC); eq. 23, iterations, parameter
count, wall time including the symbolic build, and the verification verdict of every model.
Unconstrained GMR at the same K is in the same table.

Usage: python benchmarks/bench_seds.py [--objectives likelihood mse] [--shapes Angle Sine]
       [--starts 3] [--no-sweep] [--no-write]

MSE is run at K = 6 and at the EM-BIC K, one start each (its exact-Hessian solve is ~10x
slower than the likelihood's); the restarts apply to the likelihood.  Every fit uses the
settings the published tables were measured with (``_common.published_setup``: the paper's
Algorithm 1 start and minors encoding, eq. 21 alone for MSE), as in the paper's own
comparison; today's defaults are measured by bench_convergence.py.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _common import header, published_setup, summary, table, write_section
from _results import RESULTS, Results, current_run, load, save
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.initial import fit_em
from seds_casadi.fit.selection import fit_seds
from seds_casadi.model.gmm import parameter_count
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.verification.measures import eq23
from seds_casadi.verification.verify import verify


def one(demos, objective, **kwargs):
    t0 = time.perf_counter()
    config = FitConfig(objective=objective, **published_setup(objective), **kwargs)
    out = fit_seds(demos.X, demos.Xd, demos.target, config)
    wall = time.perf_counter() - t0
    model = out.result.model
    rep = verify(model, demos, margin=kwargs.get("margin", DEFAULT_MARGIN), rollouts=False)
    return {"K": model.n_components, "e": eq23(demos.Xd, model.velocity(demos.X)),
            "iters": int(out.result.iterations), "status": out.result.status, "wall_s": wall,
            "build_s": float(sum(out.build_s.values())),
            "n_p": parameter_count(model.n_components, model.n_dims, objective),
            "certified": bool(rep.certified), "k_edge": out.k_at_range_edge}


def gmr(demos, K):
    m = fit_em(demos.X, demos.Xd, K, random_state=0)
    return {"e": eq23(demos.Xd, m.velocity(demos.X)),
            "certified": bool(verify(m, demos, rollouts=False).certified)}


def away_fraction(demos) -> float:
    """Fraction of samples moving away from the target, ``(x - xi*) . xd > 0``.

    Theorem 1 makes ``|xi - xi*|`` decrease everywhere, so these samples cannot be matched.
    """
    return float(np.mean(np.sum((demos.X - demos.target) * demos.Xd, axis=1) > 0))


def run(shapes, objectives, starts, sweep):
    rows = []
    for i, name in enumerate(shapes):
        demos = protocol_p1(load_lasa(name))
        row = {"name": name, "n": demos.n_samples, "away": away_fraction(demos)}
        for obj in objectives:
            row[f"{obj}_k6"] = one(demos, obj, n_components=6)
            if starts > 1 and obj == "likelihood":
                row[f"{obj}_k6_starts"] = dict(one(demos, obj, n_components=6, n_starts=starts),
                                               starts=starts)
            if sweep:
                row[f"{obj}_bic"] = one(demos, obj, k_range=(1, 10))
                row[f"gmr_{obj}_bic"] = gmr(demos, row[f"{obj}_bic"]["K"])
        row["gmr_k6"] = gmr(demos, 6)
        rows.append(row)
        msg = ", ".join(f"{k} e={v['e']:.3f}" for k, v in row.items() if isinstance(v, dict))
        print(f"[{i + 1}/{len(shapes)}] {name}: {msg}", flush=True)
    return rows


def verdict(c):
    return "certified" if c else "NOT certified"


def render(stored: Results, objectives, starts) -> str:
    rows = stored.rows
    out = [f"## SEDS ({', '.join(objectives)}) on LASA, protocol P1", "", header(stored.runs_of()), "",
           "e = eq. 23 averaged over the training points; wall = training wall time per shape in "
           "seconds including the symbolic build (and, for the sweep, all ten K); iters = solver "
           "iterations of the chosen solve; n_p = free parameters (docs/design.md section 3); verdict = "
           "the verification module's Theorem 1 certificate. GMR = unconstrained EM at the same K. "
           "away = fraction of the shape's samples that move away from the target "
           "((x - xi*) . xd > 0), which no model meeting Theorem 1 can follow (docs/theory.md "
           "section 6).",
           ""]
    stored_starts = {r[f"{o}_k6_starts"].get("starts", starts) for r in rows for o in objectives
                     if f"{o}_k6_starts" in r}  # rows measured before the count was kept: --starts
    starts = "/".join(map(str, sorted(stored_starts))) or starts
    configs = [("k6", "K = 6, one solve"), ("k6_starts", f"K = 6, best of {starts} EM seeds"),
               ("bic", "K by BIC over 1..10")]
    for key, label in configs:
        for obj in objectives:
            col = f"{obj}_{key}"
            if col not in rows[0]:
                continue
            gkey = "gmr_k6" if key != "bic" else f"gmr_{obj}_bic"
            body = [[r["name"], r["away"], r[col]["K"], r[col]["n_p"], r[col]["e"], r[gkey]["e"],
                     r[col]["iters"], r[col]["status"], f"{r[col]['build_s']:.2f}",
                     f"{r[col]['wall_s']:.2f}", verdict(r[col]["certified"]),
                     verdict(r[gkey]["certified"])] for r in rows]
            out += [f"### SEDS-{'Likelihood' if obj == 'likelihood' else 'MSE'}, {label}", "",
                    table(["shape", "away", "K", "n_p", "e SEDS", "e GMR", "iters", "status", "build [s]",
                           "wall [s]", "SEDS verdict", "GMR verdict"], body), ""]
            for subset_label, subset in (
                    ("all 30 shapes", rows),
                    ("26 single motions", [r for r in rows if not r["name"].startswith("Multi")])):
                if not subset:
                    continue
                e = summary(r[col]["e"] for r in subset)
                g = summary(r[gkey]["e"] for r in subset)
                w = summary(r[col]["wall_s"] for r in subset)
                n_cert = sum(r[col]["certified"] for r in subset)
                out.append(
                    f"- {subset_label}: SEDS e mean {e['mean']:.3f}, median {e['median']:.3f}, "
                    f"range [{e['min']:.3f}, {e['max']:.3f}]; GMR e mean {g['mean']:.3f}, median "
                    f"{g['median']:.3f}; wall median {w['median']:.2f} s (max {w['max']:.2f} s); "
                    f"certified {n_cert}/{len(subset)}.")
            if key == "bic":
                n_edge = sum(r[col]["k_edge"] for r in rows)
                out.append(f"- K at the top of the range (10) for {n_edge} shapes.")
            out.append("")
    return "\n".join(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", nargs="*", default=None)
    parser.add_argument("--starts", type=int, default=3, help="EM seeds (likelihood only)")
    parser.add_argument("--objectives", nargs="*", default=["likelihood", "mse"])
    parser.add_argument("--no-sweep", action="store_true")
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--render-only", action="store_true",
                        help="re-render the tables from benchmarks/results/ without solving")
    args = parser.parse_args()
    tag = "_".join(args.objectives)
    path = RESULTS / f"bench_seds_{tag}.json"
    if args.render_only:
        if not path.exists():
            parser.error(f"no stored rows in {path.relative_to(RESULTS.parent.parent)}: "
                         "measure them first (without --render-only)")
        stored = load(path)
        for r in stored.rows:
            r.setdefault("away", away_fraction(protocol_p1(load_lasa(r["name"]))))
    else:
        rows = run(args.shapes or lasa_names(), args.objectives, args.starts, not args.no_sweep)
        run_id, record = current_run()
        stored = Results(rows=[{**r, "runs": [run_id]} for r in rows], runs={run_id: record})
    text = render(stored, args.objectives, args.starts)
    print(text)
    if args.shapes:  # a subset is a check, not the published table
        return
    if not args.render_only:  # the raw rows are kept whether or not the docs are written
        save(path, stored.rows, stored.runs)
    if not args.no_write:
        write_section(f"bench_seds_{tag}", text)

if __name__ == "__main__":
    main()
