"""Unconstrained GMR (EM only) on the 30 LASA shapes under protocol P1.

K = 6 and K by BIC over 1..10; eq. 23 (mean and median over the points) per shape,
aggregates over the shapes, the time per shape and the verification verdict.

Usage: python benchmarks/bench_gmr.py [--shapes Angle Sine ...] [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _common import header, summary, table, write_section
from _results import RESULTS, Results, load, save
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.fit.initial import fit_em, select_k_bic
from seds_casadi.verification.measures import eq23_pointwise
from seds_casadi.verification.verify import verify

PATH = RESULTS / "bench_gmr.json"


def run(shapes):
    rows = []
    for i, name in enumerate(shapes):
        demos = protocol_p1(load_lasa(name))
        t0 = time.perf_counter()
        m6 = fit_em(demos.X, demos.Xd, 6, random_state=0)
        t6 = time.perf_counter() - t0
        t0 = time.perf_counter()
        k_bic, _, fits = select_k_bic(demos.X, demos.Xd, range(1, 11), random_state=0)
        t_bic = time.perf_counter() - t0
        e6 = eq23_pointwise(demos.Xd, m6.velocity(demos.X))
        eb = eq23_pointwise(demos.Xd, fits[k_bic].velocity(demos.X))
        v6 = verify(m6, demos, rollouts=False)
        vb = verify(fits[k_bic], demos, rollouts=False)
        rows.append(dict(name=name, n=demos.n_samples, e6=e6.mean(), med6=np.median(e6), t6=t6,
                         cert6=bool(v6.certified), k=k_bic, eb=float(eb.mean()),
                         medb=float(np.median(eb)), tb=t_bic, certb=bool(vb.certified)))
        print(f"[{i + 1}/{len(shapes)}] {name}: e(K=6)={e6.mean():.3f}, K_bic={k_bic}, "
              f"e(K_bic)={eb.mean():.3f}", flush=True)
    return rows


def render(stored: Results) -> str:
    rows = stored.rows

    def verdict(c):
        return "certified" if c else "not certified"
    body = [[r["name"], r["n"], r["e6"], r["med6"], f"{r['t6']:.2f}", verdict(r["cert6"]), r["k"],
             r["eb"], r["medb"], f"{r['tb']:.2f}", verdict(r["certb"])] for r in rows]
    out = ["## Unconstrained GMR (EM only), protocol P1", "", header(stored.runs_of()), "",
           "e = eq. 23 averaged over the training points (median over points beside it). "
           "Time: EM fit (K = 6) and the whole BIC sweep over K = 1..10, in seconds. "
           "Verdict: the verification module's Theorem 1 certificate.", "",
           table(["shape", "points", "e K=6", "median K=6", "t K=6 [s]", "K=6 verdict", "K BIC",
                  "e K BIC", "median K BIC", "t sweep [s]", "BIC verdict"], body), ""]
    for label, subset in (("all 30 shapes", rows),
                          ("26 single motions", [r for r in rows if not r["name"].startswith("Multi")])):
        if not subset:
            continue
        s6, sb = summary(r["e6"] for r in subset), summary(r["eb"] for r in subset)
        out.append(f"- {label}: K = 6: mean {s6['mean']:.3f}, median {s6['median']:.3f}, range "
                   f"[{s6['min']:.3f}, {s6['max']:.3f}]; K by BIC: mean {sb['mean']:.3f}, median "
                   f"{sb['median']:.3f}, range [{sb['min']:.3f}, {sb['max']:.3f}], "
                   f"K from {min(r['k'] for r in subset)} to {max(r['k'] for r in subset)}; "
                   f"certified {sum(r['cert6'] for r in subset)}/{len(subset)} (K = 6), "
                   f"{sum(r['certb'] for r in subset)}/{len(subset)} (BIC).")
    out.append("- The paper's GMR figure is 0.13 on its own 20 motions (Table II), not on LASA.")
    return "\n".join(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", nargs="*", default=None)
    parser.add_argument("--render-only", action="store_true",
                        help="re-render the table from benchmarks/results/ without fitting")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args()
    if args.render_only:
        stored = load(PATH)
    else:
        rows = run(args.shapes or lasa_names())
        if not args.shapes:  # a subset is a check, not the published table
            save(PATH, rows)
        stored = load(PATH) if not args.shapes else Results(rows=rows)
    text = render(stored)
    print(text)
    if not args.no_write and not args.shapes:
        write_section("bench_gmr", text)


if __name__ == "__main__":
    main()
