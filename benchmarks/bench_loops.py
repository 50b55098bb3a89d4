"""Second-order SEDS on random loop tasks (``data.loop_tasks``): does the learned field make the
loop and arrive in time, on loops nobody tuned it on?

Each task is ``random_loop_task(seed)`` (3 to 6 demos of a path that crosses itself once, 1 cm
to 1 m across, 0.5 to 10 s long, minimum-jerk or trapezoidal timing, from rest to rest,
measurement noise), preprocessed one fixed way (:func:`prepare`: Savitzky-Golay velocities and
accelerations from the full-rate positions, about :data:`SAMPLES_PER_DEMO` samples per demo)
and fitted by ``SEDS(order=2, ...)`` with each configuration of :data:`CONFIGS`.  From every
demo's start (its first position and velocity) the learned field is rolled out
(``simulate.states.rollout_states``, Radau, to :data:`HORIZON` times the demo's duration).  A
rollout succeeds when its positions reach, and stay within, :data:`REACH_TOL` of the demo's
path length from the target by :data:`REACH_BY` times the demo's duration, and its path up to
then crosses itself (``verification.measures.self_crossings`` in the loop's plane); a task
succeeds when every rollout does.

The seeds are ``FIRST_SEED, FIRST_SEED + 1, ...`` (:data:`FIRST_SEED` = 1000): the defaults
were studied on seeds below 100, so these tasks are held out.

Usage: python benchmarks/bench_loops.py [--tasks 40] [--first-seed 1000]
       [--configs default rollout likelihood mse_one mse_unit_scale] [--render-only]
       [--no-write] [--note TEXT]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
import warnings

import numpy as np

from _common import header, run_notes, table, write_section
from _results import RESULTS, load, store
from seds_casadi.data.loop_tasks import random_loop_task
from seds_casadi.data.preprocess import preprocess
from seds_casadi.data.states import positions
from seds_casadi.fit.estimator import SEDS
from seds_casadi.simulate.states import rollout_states
from seds_casadi.verification.measures import at_demo_times, dtw_distance, self_crossings, settling_time

PATH = RESULTS / "bench_loops.json"
FIRST_SEED = 1000
SAMPLES_PER_DEMO = 60
SAVGOL_SHARE = 1 / 25  # Savitzky-Golay window, as a share of a demo's samples
REACH_TOL = 0.01  # of the demo's path length
REACH_BY = 1.5  # times the demo's duration
HORIZON = 4.0  # rollouts run this many demo durations at most
# name: (description, SEDS(order=2, **options))
CONFIGS = {
    "default": ("`SEDS(order=2)`: the recommended configuration (SEDS-MSE, P = I in the scaled "
                "state, one fit per velocity scale 8, 4, 16, 2, 1, the candidate whose rollouts "
                "reproduce the demos best, timing included, kept)", {}),
    "rollout": ("`SEDS(order=2, objective=\"rollout\")`: the default's chosen candidate refined "
                "by its state rollouts (single shooting, the A_k only)", {"objective": "rollout"}),
    "three": ("SEDS-MSE, P = I, one fit per velocity scale 8, 4, 16, the best rollouts kept",
              {"velocity_scales": (8.0, 4.0, 16.0)}),
    "likelihood": ("SEDS-Likelihood, learned P (the order-1 recommendation)",
                   {"objective": "likelihood", "lyapunov": "learned"}),
    "mse_one": ("SEDS-MSE, P = I, one fit at velocity scale 8", {"velocity_scales": (8.0,)}),
    "mse_unit_scale": ("SEDS-MSE, P = I, one fit at velocity scale 1 (the RMS speed, the "
                       "previous scaling)", {"velocity_scales": (1.0,)}),
}
DEFAULT_CONFIGS = ["default", "rollout", "three", "mse_one", "mse_unit_scale", "likelihood"]


# ------------------------------------------------------------------------ one task
def prepare(demos):
    """State demos ``[x; v]`` with data ``[v; a]``: Savitzky-Golay derivatives of the full-rate
    positions, then about :data:`SAMPLES_PER_DEMO` samples per demo."""
    n = min(len(d.times) for d in demos.demos)
    window = max(7, int(n * SAVGOL_SHARE) | 1)
    return preprocess(demos, velocity="savgol", window=window,
                      subsample=max(1, n // SAMPLES_PER_DEMO), motion_order=2)


def fit(states, config: str):
    """The configuration's model of the state demos; ``(model, certified, fit seconds, info)``."""
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # solver and quality warnings: judged below instead
        est = SEDS(order=2, require_certified=False, **CONFIGS[config][1]).fit(states)
    result = est.solve_result_
    info = {"status": result.status, "iterations": result.iterations,
            "chosen": (result.info or {}).get("start_selection", {}).get("chosen")}
    return est.model_, bool(est.verification_.certified), time.perf_counter() - t0, info


def rollout_one(model, demos, states, i: int) -> dict:
    """Demo ``i``'s rollout: time to reach (s, inf if not within the horizon), crossings, DTW."""
    d = demos.n_dims
    raw, start = demos.demos[i], states.demos[i].positions[0]
    T = float(raw.times[-1] - raw.times[0])
    length = demos.meta["path_lengths"][i]
    res = rollout_states(model, start[None, :d], start[None, d:], dt=T / 5000,
                         max_time=HORIZON * T, method="solve_ivp", ivp_method="Radau")
    path, t = positions(res.trajectories[0]), res.times[0]
    reach = settling_time(t, path, demos.target, REACH_TOL * length)
    upto = path if not np.isfinite(reach) else path[: int(np.searchsorted(t, reach)) + 1]
    plane = np.array(demos.meta["plane"])
    crossings = self_crossings((upto - demos.target) @ plane.T)
    dtw = dtw_distance(at_demo_times(path, t, raw.times), raw.positions) / len(raw.times)
    return {"duration": T, "reach_s": reach, "crossings": crossings, "dtw_rel": dtw / length,
            "ok": bool(reach <= REACH_BY * T and crossings >= 1)}


def run_task(seed: int, config: str) -> dict:
    demos = random_loop_task(seed)
    states = prepare(demos)
    model, certified, fit_s, info = fit(states, config)
    rollouts = [rollout_one(model, demos, states, i) for i in range(len(demos.demos))]
    m = demos.meta
    return {"certified": certified, "fit_s": fit_s, **info, "rollouts": rollouts,
            "success": all(r["ok"] for r in rollouts), "size": m["size"],
            "duration": m["duration"], "path_length": m["path_length"], "timing": m["timing"],
            "n_demos": len(demos.demos), "n_samples": states.n_samples}


# ------------------------------------------------------------------------ table
def _median(values) -> float:
    values = list(values)
    return statistics.median(values) if values else float("nan")


def summary_row(config: str, rows: list[dict]) -> list:
    rollouts = [r for row in rows for r in row["rollouts"]]
    ratio = [r["reach_s"] / r["duration"] for r in rollouts]
    return [config, CONFIGS[config][0], len(rows),
            f"{sum(r['success'] for r in rows)} / {len(rows)}",
            f"{100 * sum(r['success'] for r in rows) / len(rows):.0f}%",
            f"{sum(r['ok'] for r in rollouts)} / {len(rollouts)}",
            _cell(_median(ratio)), _cell(_median(r["reach_s"] for r in rollouts)),
            f"{sum(r['crossings'] >= 1 for r in rollouts)} / {len(rollouts)}",
            _median(row["fit_s"] for row in rows), f"{sum(r['certified'] for r in rows)} / {len(rows)}"]


def _cell(x: float):
    return "> horizon" if not np.isfinite(x) else float(x)


def failures(config: str, rows: list[dict]) -> str:
    """One line per failed task: seed, size, duration, and each rollout's reach time / crossings."""
    lines = []
    for row in rows:
        if row["success"]:
            continue
        per = ", ".join(f"{_ratio(r)}/{r['crossings']}" for r in row["rollouts"])
        lines.append(f"- seed {row['seed']} ({row['size']:.3g} m, {row['duration']:.2f} s, "
                     f"{row['timing']}): reach / duration and crossings per rollout {per}")
    return "\n".join(lines) if lines else "- none"


def _ratio(r: dict) -> str:
    x = r["reach_s"] / r["duration"]
    return f">{HORIZON:g}" if not np.isfinite(x) else f"{x:.2f}"


def render(stored, configs: list[str]) -> str:
    by = {c: sorted((r for r in stored.rows if r["config"] == c), key=lambda r: r["seed"])
          for c in configs}
    by = {c: rows for c, rows in by.items() if rows}
    runs = stored.runs_of([r for rows in by.values() for r in rows])
    cols = ["config", "what", "tasks", "tasks succeeded", "success rate", "rollouts succeeded",
            "median reach / duration", "median reach [s]", "rollouts with a loop",
            "median fit [s]", "certified"]
    body = [summary_row(c, rows) for c, rows in by.items()]
    seeds = sorted({r["seed"] for rows in by.values() for r in rows})
    parts = ["## Second-order SEDS on random loop tasks (`benchmarks/bench_loops.py`)",
             header(runs),
             f"{len(seeds)} tasks `data.loop_tasks.random_loop_task(seed)`, seeds "
             f"{seeds[0] if seeds else '-'} to {seeds[-1] if seeds else '-'} (held out: the "
             "defaults were studied on seeds below 100). Each is 3 to 6 demos of a planar path "
             "that crosses itself once, 1 cm to 1 m across, 0.5 to 10 s, minimum-jerk or "
             "trapezoidal timing from rest to rest, with position noise; Savitzky-Golay "
             f"derivatives, about {SAMPLES_PER_DEMO} samples per demo. K = 6. Rollouts start at each "
             "demo's first position and velocity (Radau). A rollout succeeds when it reaches "
             f"and stays within {100 * REACH_TOL:g}% of the path length of the target by "
             f"{REACH_BY:g} times the demo's duration and its path crosses itself on the way; a "
             "task succeeds when all its rollouts do. Reach times beyond "
             f"{HORIZON:g} durations count as infinite. One EM seed; fit time includes the "
             "candidates' rollouts and the verification.",
             *(["\n".join(run_notes(runs))] if run_notes(runs) else []),
             table(cols, body)]
    parts.append(WHY)
    for c, rows in by.items():
        parts.append(f"Failed tasks, `{c}`:\n\n{failures(c, rows)}")
    return "\n\n".join(parts)


WHY = (
    "Why SEDS-Likelihood crawls at order 2 (`fit.second_order.BlockScaling`): with P = I in "
    "the per-block scaled state, a component whose x-rows are exactly `xdot = v` satisfies "
    "condition (b) only with `vdot = -rho^2 (x - x*) + A_vv v`, rho = s_v / s_x: a spring toward "
    "the target whose stiffness the scaling fixes, only the damping free. The likelihood keeps "
    "`xdot = v` (those rows are exact in the data and their conditional variance sits at the "
    "covariance floor), so its components are such springs: on dev tasks 1-2% error on the "
    "x-rows against 18-29% on the v-rows (a loop's acceleration points at the loop's centre, "
    "not at the target), and the target approached at the damping's rate, 0.04-1.8 per "
    "duration. SEDS-MSE gives up `xdot = v` on the x-rows (10-23%) to bend the v-rows; the "
    "velocity scale sets rho for it (`FitConfig.velocity_scales`), and which scale "
    "makes the loop varies from task to task, hence the default's candidates scored by their "
    "rollouts (`fit.state_candidates`).")


# ------------------------------------------------------------------------ main
def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=40)
    ap.add_argument("--first-seed", type=int, default=FIRST_SEED)
    ap.add_argument("--configs", nargs="+", default=DEFAULT_CONFIGS, choices=list(CONFIGS))
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="", help="a sentence on how the run was made, kept with it")
    args = ap.parse_args()
    configs = args.configs
    if not args.render_only:
        for seed in range(args.first_seed, args.first_seed + args.tasks):
            for config in configs:
                row = run_task(seed, config)
                if not args.no_write:
                    store(PATH, {"seed": seed, "config": config}, row, args.note)
                print(json.dumps({"seed": seed, "config": config, "success": row["success"],
                                  "fit_s": round(row["fit_s"], 1), "certified": row["certified"],
                                  "reach": [_ratio(r) for r in row["rollouts"]]}), flush=True)
    text = render(load(PATH), configs)
    print(text)
    if not args.no_write:
        write_section("loops", text)


if __name__ == "__main__":
    main()
