"""Obstacle avoidance on the 30 LASA shapes: obstacles on each demo's path, the field modulated.

Per shape, one quick SEDS-Likelihood fit (protocol P1, K = 4, P = I, Ipopt at most 150
iterations; a quick model, not the published one of bench_seds.py).  Per demo of the shape, two
scenarios, each rolled out (explicit Euler, automatic settings) from that demo's start:

- **one obstacle**: a circle of radius ``RADIUS`` times the demos' largest extent, centred at
  half the demo's arc length;
- **two obstacles**: a rotated ellipse (semi-axes 1.4 and 0.8 times that, angle 0.8 rad) at a
  third of the arc length and a rounded square (power 2) at two thirds.

Measured: the fraction of rollouts that reach the target, the smallest ``Gamma`` (< 1 would
mean an obstacle was entered), how many of the same rollouts without modulation enter an
obstacle (the obstacle was in the way), and the extra path length against the unmodulated
rollout from the same start.  Then the time per query of the modulated field with 1 and 10
obstacles: Python (``modulated(model, obstacles)``, one point per call and batched) and the
generated C ``NAME_velocity_avoid`` (-O2, compiled with a timing harness), at K = 6, d = 2
(``model.zoo.random_certified(6, 2, seed=0)``, as bench_retrieval.py).

Usage: python benchmarks/bench_obstacles.py [--shapes Angle Sine] [--repeats N] [--render-only]
       [--no-write] [--note TEXT]

All 30 shapes is the published run (benchmarks/results/bench_obstacles.json, written into
docs/benchmarks.md); a few shapes are a check, printed only.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from _common import header, run_notes, table, write_section
from _results import RESULTS, Results, load, save, unsaved
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.selection import fit_seds
from seds_casadi.io.codegen import c_compiler, compile_c, generate_c
from seds_casadi.io.codegen_avoid import generate_avoid_c, pack_obstacles
from seds_casadi.model.zoo import random_certified
from seds_casadi.simulate.obstacles import Obstacle, min_gamma, modulated
from seds_casadi.simulate.rollout import rollout

PATH = RESULTS / "bench_obstacles.json"
RADIUS = 0.1  # obstacle size, relative to the demos' largest extent
QUICK = {"n_components": 4, "lyapunov": "identity", "solver_options": {"max_iter": 150}}
COUNTS = (1, 10)  # obstacles per timed query
N_SINGLE = 5000  # Python one-point calls per repeat
N_BATCH = 10**5  # points of one batched Python call
N_C = 500_000  # C calls per repeat
POOL = 1024


def point_on(path: np.ndarray, fraction: float) -> np.ndarray:
    """The point at ``fraction`` of ``path``'s arc length (n, d)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    return path[min(int(np.searchsorted(s, fraction * s[-1])), len(path) - 1)]


def length(path: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def obstacle_sets(demo_path: np.ndarray, r: float) -> dict:
    return {"one": [Obstacle(point_on(demo_path, 0.5), [r, r])],
            "two": [Obstacle(point_on(demo_path, 1 / 3), [1.4 * r, 0.8 * r], angle=0.8),
                    Obstacle(point_on(demo_path, 2 / 3), [r, r], power=2)]}


def _outside(x, obstacles) -> bool:
    return all(ob.gamma(x)[0] > 1 for ob in obstacles)


def shape_rows(name: str) -> list[dict]:
    """One row per (scenario, demo) of shape ``name``."""
    demos = protocol_p1(load_lasa(name))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = fit_seds(demos.X, demos.Xd, demos.target, FitConfig(**QUICK)).result.model
    r = RADIUS * float(np.ptp(demos.X, axis=0).max())
    rows = []
    for i, demo in enumerate(demos.demos):
        start = demo.positions[:1]
        for scenario, obstacles in obstacle_sets(demo.positions, r).items():
            row = {"shape": name, "demo": i, "scenario": scenario}
            if not (_outside(start, obstacles) and _outside(demos.target[None], obstacles)):
                rows.append({**row, "skipped": "start or target inside an obstacle"})
                continue
            rows.append({**row, **_case(model, start, demos.target, obstacles)})
    return rows


def _case(model, start, target, obstacles) -> dict:
    """One rollout with and without modulation; a rollout that enters an obstacle is run again
    at a quarter of the step (is it the integrator?)."""
    field = modulated(model, obstacles)
    res = rollout(field, start, attractor=target)
    # the same Euler step without modulation, so that the lengths compare the paths
    plain = rollout(model, start, attractor=target, dt=res.dt, max_time=res.max_time)
    path = res.trajectories[0]
    out = {"reached": bool(res.converged[0]), "plain_reached": bool(plain.converged[0]),
           "min_gamma": min_gamma(path, obstacles),
           "end_gamma": min_gamma(path[-1:], obstacles),
           "plain_min_gamma": min_gamma(plain.trajectories[0], obstacles),
           "extra_length": length(path) / length(plain.trajectories[0]) - 1,
           "intersect": _intersect(obstacles)}
    if out["min_gamma"] < 1:
        fine = rollout(field, start, attractor=target, dt=res.dt / 4, max_time=res.max_time)
        out["min_gamma_quarter_step"] = min_gamma(fine.trajectories[0], obstacles)
    return out


def _intersect(obstacles) -> bool:
    """Do two of ``obstacles`` overlap (a boundary point of one inside another)?"""
    return any(np.any(b.gamma(a.boundary(400)) <= 1) for a in obstacles for b in obstacles
               if a is not b)


HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "bench.h"
#include "bench_avoid.h"

int main(int argc, char **argv) {
  long n = atol(argv[1]);
  int repeats = atoi(argv[2]), count = atoi(argv[3]), d = bench_N_DIMS, r, i;
  double pool[POOL * bench_N_DIMS], obs[COUNT_MAX * bench_AVOID_STRIDE], xdot[bench_N_DIMS];
  double acc = 0.0;
  FILE *fh = fopen(argv[4], "rb");
  if (!fh || fread(pool, sizeof(double), POOL * d, fh) != (size_t) POOL * d) return 2;
  if (fread(obs, sizeof(double), (size_t) count * bench_AVOID_STRIDE, fh)
      != (size_t) count * bench_AVOID_STRIDE) return 2;
  fclose(fh);
  for (r = 0; r < repeats; r++) {
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long k = 0; k < n; k++) {
      i = bench_velocity_avoid(pool + (k % POOL) * d, obs, count, xdot);
      acc += xdot[0] + i;
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%.6f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / n);
  }
  fprintf(stderr, "checksum %g\n", acc);
  return 0;
}
"""


def timing_obstacles(count: int) -> list:
    """``count`` obstacles spread over [-10, 10]^2, away from the origin (the attractor)."""
    rng = np.random.default_rng(count)
    centres = rng.uniform(-9, 9, (count, 2))
    centres[np.linalg.norm(centres, axis=1) < 3] += 4.0
    return [Obstacle(c, rng.uniform(0.3, 1.0, 2), angle=float(rng.uniform(0, np.pi)),
                     velocity=rng.normal(size=2) * 0.1) for c in centres]


def time_c(model, X, repeats: int, compiler: str) -> dict:
    """ns per ``bench_velocity_avoid`` call for 0 and each of ``COUNTS`` obstacles."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        generate_c(model, tmp, "bench")
        generate_avoid_c(model, tmp, "bench")
        (tmp / "harness.c").write_text(f"#define POOL {POOL}\n#define COUNT_MAX {max(COUNTS)}\n"
                                       + HARNESS)
        exe = compile_c([tmp / "bench.c", tmp / "bench_avoid.c", tmp / "harness.c"],
                        tmp / "harness", ("-O2", f"-I{tmp}"), compiler)
        for count in (0, *COUNTS):
            obstacles = timing_obstacles(count) if count else []
            np.concatenate([X.ravel(), pack_obstacles(obstacles)]).tofile(tmp / "in.bin")
            proc = subprocess.run([str(exe), str(N_C), str(repeats), str(count),
                                   str(tmp / "in.bin")], capture_output=True, text=True,
                                  check=True)
            out[count] = [float(v) for v in proc.stdout.split()]
    return out


def time_python(model, X, repeats: int, obstacles) -> tuple[float, float]:
    """Median us per one-point call, and us per point of one batched call."""
    field = modulated(model, obstacles)
    rows = [X[i % len(X)][None].copy() for i in range(N_SINGLE)]
    big = np.random.default_rng(1).uniform(-10, 10, (N_BATCH, 2))
    single, batched = [], []
    field(rows[0])
    for _ in range(repeats):
        t0 = time.perf_counter()
        for x in rows:
            field(x)
        single.append((time.perf_counter() - t0) / N_SINGLE * 1e6)
        t0 = time.perf_counter()
        field(big)
        batched.append((time.perf_counter() - t0) / N_BATCH * 1e6)
    return statistics.median(single), statistics.median(batched)


def timing_rows(repeats: int) -> list[dict]:
    model = random_certified(6, 2, seed=0)
    X = np.random.default_rng(0).uniform(-10, 10, (POOL, 2))
    compiler = c_compiler()
    c_ns = time_c(model, X, repeats, compiler) if compiler else {}
    rows = []
    for count in (0, *COUNTS):
        single, batched = time_python(model, X, repeats, timing_obstacles(count) if count else [])
        row = {"timing": count, "repeats": repeats, "python_single_us": single,
               "python_batched_us": batched}
        if count in c_ns:
            row["c_us"] = statistics.median(c_ns[count]) / 1e3
        rows.append(row)
        print(row, flush=True)
    return rows


def run(shapes, repeats: int) -> list[dict]:
    rows = []
    for k, name in enumerate(shapes):
        t0 = time.perf_counter()
        part = shape_rows(name)
        done = [r for r in part if "reached" in r]
        print(f"[{k + 1}/{len(shapes)}] {name}: reached {sum(r['reached'] for r in done)}/"
              f"{len(done)}, smallest Gamma {min(r['min_gamma'] for r in done):.4g} "
              f"({time.perf_counter() - t0:.1f} s)", flush=True)
        rows += part
    return rows + timing_rows(repeats)


STUCK_GAMMA = 1.01  # a rollout that ends short of the target this close to a boundary is stuck
ENTER_TOL = 1e-9  # Gamma < 1 - this is inside; a rollout stuck on a boundary sits at 1 +- 1e-13


def _scenario_cells(rows: list[dict], label: str) -> list:
    done = [r for r in rows if "reached" in r]
    both = [r for r in done if r["reached"] and r["plain_reached"]]
    extra = [r["extra_length"] for r in both]
    blocked = [r["extra_length"] for r in both if r["plain_min_gamma"] < 1]
    entered = [r for r in done if r["min_gamma"] < 1 - ENTER_TOL]
    fine = sum(r["min_gamma_quarter_step"] < 1 - ENTER_TOL for r in entered)
    stuck = sum(not r["reached"] and r["end_gamma"] < STUCK_GAMMA for r in done)

    def pct(values):
        return f"{100 * statistics.median(values):.1f}%" if values else "-"

    return [label, len(done), f"{sum(r['reached'] for r in done)}/{len(done)}",
            f"{sum(r['plain_reached'] for r in done)}/{len(done)}",
            f"{sum(r['plain_min_gamma'] < 1 for r in done)}/{len(done)}",
            f"{min(r['min_gamma'] for r in done):.4f}", f"{len(entered)} ({fine})", stuck,
            pct(extra), pct(blocked), f"{100 * max(extra):.1f}%" if extra else "-"]


def _failures(cases: list[dict]) -> str:
    """``shape: demo (scenario[, also without modulation]), ...`` per shape, ``; `` between."""
    by_shape: dict = {}
    for r in cases:
        if "reached" in r and not r["reached"]:
            also = ", also without modulation" if not r["plain_reached"] else ""
            by_shape.setdefault(r["shape"], []).append(f"{r['demo']} ({r['scenario']}{also})")
    return "; ".join(f"{shape}: {', '.join(items)}" for shape, items in sorted(by_shape.items()))


def render(stored: Results) -> str:
    cases = [r for r in stored.rows if "scenario" in r]
    timing = sorted((r for r in stored.rows if "timing" in r), key=lambda r: r["timing"])
    shapes = sorted({r["shape"] for r in cases})
    groups = [("one obstacle", [r for r in cases if r["scenario"] == "one"]),
              ("two obstacles, apart", [r for r in cases if r["scenario"] == "two"
                                        and not r.get("intersect", False)]),
              ("two obstacles, overlapping", [r for r in cases if r["scenario"] == "two"
                                              and r.get("intersect", False)])]
    body = [_scenario_cells(rows, label) for label, rows in groups
            if any("reached" in r for r in rows)]
    skipped = sum("reached" not in r for r in cases)
    failed = _failures(cases)
    t_rows = [[r["timing"], f"{r['python_single_us']:.1f}", f"{r['python_batched_us']:.3f}",
               f"{r['c_us']:.3f}" if "c_us" in r else "no C compiler"] for r in timing]
    repeats = timing[0]["repeats"] if timing else 0
    out = ["## Obstacle avoidance (`benchmarks/bench_obstacles.py`)", "",
           header(stored.runs_of()), *run_notes(stored.runs_of()), "",
           f"{len(shapes)} LASA shapes, one quick SEDS-Likelihood fit each (protocol P1, K = 4, "
           "P = I, Ipopt at most 150 iterations). Per demo, rolled out from its start: one "
           f"circular obstacle (radius {RADIUS:g} of the demos' largest extent) at half the "
           "demo's arc length; two obstacles (a rotated ellipse at a third, a rounded square, "
           "power 2, at two thirds). Safety 1, reactivity 1, explicit Euler with automatic "
           "settings. *Blocked without modulation*: the same rollout without modulation (same "
           "Euler step) enters an obstacle. *Entered*: the modulated rollout's smallest Gamma "
           f"is below 1 - {ENTER_TOL:g} (in brackets: still so when run again at a quarter of "
           "the step). "
           f"*Stuck*: it ends short of the target with Gamma < {STUCK_GAMMA:g}, on a boundary. "
           "Extra path length against the unmodulated rollout, over the rollouts that reach the "
           "target both ways, all of them and the blocked ones only (negative: the modulated "
           "path is shorter). The two obstacles overlap where a demo is short or turns tightly; "
           "the weights assume they do not, so those cases are a row of their own. "
           f"{skipped} cases were skipped because the start or the target was inside an "
           "obstacle.", "",
           table(["scenario", "rollouts", "reach the target", "reach it without modulation",
                  "blocked without modulation", "smallest Gamma",
                  "entered (at a quarter step)", "stuck on a boundary", "extra length, median",
                  "extra length, median when blocked", "extra length, max"], body), ""]
    out.append("A rollout stuck on a boundary is the trap of docs/theory.md section 9: the "
               "field points straight into the boundary and contracts onto its streamline faster "
               "than it moves, relative to the boundary's curvature there, so the point where "
               "the modulated velocity vanishes attracts instead of being a saddle. The flatter the "
               "face, the less contraction that takes: the ellipse's long side and the rounded "
               "square are flatter than the circle. One case was checked by hand (Sine, demo 1, "
               "two obstacles): it stops on the ellipse, its velocity exactly against the "
               "normal, and the field's tangential flow on both sides points back to the point.")
    out.append("")
    out.append("Rollouts that did not reach the target, by shape (demo numbers from 0; "
               "*also without modulation*: the quick model's own rollout from that start does not "
               "reach it either): " + (failed or "none") + ".")
    out += ["", "Time per query of the modulated field at K = 6, d = 2 "
            "(`model.zoo.random_certified(6, 2, seed=0)`, query points uniform in [-10, 10]^2, "
            "obstacles random in that square); 0 obstacles is the plain field through the same "
            f"call. Python: `modulated(model, obstacles)`, one point per call ({N_SINGLE} calls) "
            f"and one call on {N_BATCH:.0e} points (per point). C: `NAME_velocity_avoid`, "
            f"`-O2`, {N_C:.0e} calls cycling over {POOL} points. Median of {repeats} repeats.",
            "", table(["obstacles", "Python, one query [us]", "Python, batched [us per point]",
                       "C, one query [us]"], t_rows)]
    return "\n".join(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", nargs="*", default=None)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--render-only", action="store_true",
                        help="re-render the table from benchmarks/results/ without measuring")
    parser.add_argument("--no-write", action="store_true", help="print only")
    parser.add_argument("--note", default="", help="recorded with the run (e.g. the load)")
    args = parser.parse_args()
    if args.render_only:
        stored = load(PATH)
    elif args.shapes:  # a subset is a check, not the published table
        stored = unsaved(run(args.shapes, args.repeats))
    else:
        save(PATH, run(lasa_names(), args.repeats), note=args.note)
        stored = load(PATH)
    text = render(stored)
    print(text)
    if not args.no_write and not args.shapes:
        write_section("obstacles", text)


if __name__ == "__main__":
    main()
