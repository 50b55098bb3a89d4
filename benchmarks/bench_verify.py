"""Verification benchmark: timings, and unconstrained GMR on the 30 LASA shapes.

Usage: python benchmarks/bench_verify.py [--repeats 5] [--render-only] [--no-write]

Keeps the measured rows in benchmarks/results/bench_verify.json, prints the tables and writes
them into docs/benchmarks.md between the markers ``<!-- bench_verify:start -->`` and
``<!-- bench_verify:end -->`` (only that section).
"""

import argparse
import time

from _common import DOC, header, median_time, write_section
from _results import RESULTS, Results, load, save
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.fit.initial import fit_em
from seds_casadi.model.zoo import random_certified
from seds_casadi.verification.verify import verify

PATH = RESULTS / "bench_verify.json"


def timing_rows(repeats: int) -> list[dict]:
    angle = protocol_p1(load_lasa("Angle"))
    gmr_angle = fit_em(angle.X, angle.Xd, 6, random_state=0)
    cases = [
        ("random certified K=6, d=2", random_certified(6, 2, seed=0), None),
        ("random certified K=6, d=4", random_certified(6, 4, seed=0), None),
        ("LASA Angle GMR (EM) K=6, d=2, with demos", gmr_angle, angle),
    ]
    rows = []
    for name, model, demos in cases:
        t_samp = median_time(lambda m=model, dm=demos: verify(m, dm, rollouts=False), repeats)
        t_full = median_time(lambda m=model, dm=demos: verify(m, dm), repeats)
        rows.append({"kind": "timing", "model": name, "sampled_s": t_samp, "full_s": t_full,
                     "repeats": repeats, "verdict": verify(model, demos).verdict})
        print(rows[-1], flush=True)
    return rows


def shape_rows() -> list[dict]:
    rows = []
    for name in lasa_names():
        demos = protocol_p1(load_lasa(name))
        model = fit_em(demos.X, demos.Xd, 6, random_state=0)
        t = time.perf_counter()
        rep = verify(model, demos)
        rows.append({"kind": "shape", "name": name, "certified": bool(rep.certified),
                     "n_positive": int(rep.vdot["box"]["n_positive"]),
                     "fraction_positive": float(rep.vdot["box"]["fraction_positive"]),
                     "demo_converged": int(rep.rollouts["demo_converged"]),
                     "n_demo": int(rep.rollouts["n_demo"]),
                     "spurious": len(rep.spurious_equilibria), "verify_s": time.perf_counter() - t})
        print(rows[-1], flush=True)
    return rows


def render(stored: Results) -> str:
    timing = [r for r in stored.rows if r["kind"] == "timing"]
    shapes = [r for r in stored.rows if r["kind"] == "shape"]
    repeats = timing[0]["repeats"] if timing else 0
    timing_table = ["| model | certificate + 1e5 Vdot samples [s] | full, with rollouts [s] | verdict |",
                    "|---|---|---|---|"]
    timing_table += [f"| {r['model']} | {r['sampled_s']:.3f} | {r['full_s']:.3f} | {r['verdict']} |"
                     for r in timing]
    per_shape = ["| shape | certificate | Vdot>0 (box) | demo starts converged | spurious eq. | "
                 "verify time [s] |", "|---|---|---|---|---|---|"]
    per_shape += [f"| {r['name']} | {'pass' if r['certified'] else 'FAIL'} | "
                  f"{100 * r['fraction_positive']:.1f}% | {r['demo_converged']}/{r['n_demo']} | "
                  f"{r['spurious']} | {r['verify_s']:.2f} |" for r in shapes]
    summary = ["| over 30 shapes | count |", "|---|---|",
               f"| fail the Theorem 1 certificate | {sum(not r['certified'] for r in shapes)} |",
               f"| have Vdot > 0 samples in the box | {sum(r['n_positive'] > 0 for r in shapes)} |",
               "| have non-converging rollouts from demo starts | "
               f"{sum(r['demo_converged'] < r['n_demo'] for r in shapes)} |",
               "| spurious equilibria found (total; shapes with any) | "
               f"{sum(r['spurious'] for r in shapes)}; {sum(r['spurious'] > 0 for r in shapes)} |"]
    return "\n".join([
        "## Verification (`benchmarks/bench_verify.py`)", "", header(stored.runs_of()), "",
        f"Verification time, median of {repeats} runs after one warm-up; default settings "
        "(1e5 box samples, 2 far spheres of 1e4, 64 random rollout starts plus the demo starts).",
        "", *timing_table, "",
        "Unconstrained GMR (`fit_em(demos.X, demos.Xd, 6, random_state=0)` on "
        "`protocol_p1(load_lasa(name))`), verified with default settings:", "", *summary, "",
        "<details><summary>Per shape</summary>", "", *per_shape, "", "</details>",
    ])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--render-only", action="store_true",
                        help="re-render the tables from benchmarks/results/ without measuring")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    if not args.render_only:
        save(PATH, timing_rows(args.repeats) + shape_rows())
    text = render(load(PATH))
    print(text)
    if not args.no_write:
        write_section("bench_verify", text)
        print(f"wrote section into {DOC}")


if __name__ == "__main__":
    main()
