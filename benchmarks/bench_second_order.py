"""Second-order SEDS on a synthetic self-intersecting loop (paper Section V.C, Fig. 14).

Five demos of a one-loop path over 3 s (``data.synthetic.synthetic_loop``), state ``[x; v]`` with
data ``[v; a]`` (finite differences, or a Savitzky-Golay fit), every ``SUBSAMPLE``-th sample.
Each trial fits a 4-D SEDS (``fit.second_order.fit_states``) and rolls it out from the demos'
starts at rest (``v0 = 0``) for ``ROLLOUT_TIME`` s.  Per trial: the verification verdict
(``verify`` on the 4-D field in user units), solver status, iterations, fit time, the mean DTW
per point between the rollouts' positions (read at the demos' times) and the demos, how many
of the 5 rollouts cross themselves (make the loop), and the largest final distance to the
target.  A first-order SEDS on the positions is the baseline row.

Usage: python benchmarks/bench_second_order.py [--trials NAME ...] [--render-only] [--no-write]

The SEDS fits use the paper's Algorithm 1 start (``initial_guess="algorithm1"``), the
default when the published tables were measured (in 4-D the default encoding was and is
Cholesky); bench_convergence.py measures the default start.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np

from _common import header, run_notes, table, write_section
from _results import RESULTS, Results, current_run, load, save
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.data.preprocess import preprocess
from seds_casadi.data.states import positions
from seds_casadi.data.synthetic import synthetic_loop
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.estimator import SEDS
from seds_casadi.fit.second_order import BlockScaling, fit_states
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.simulate.rollout import rollout
from seds_casadi.simulate.states import rollout_states
from seds_casadi.verification.measures import reproduction_scores
from seds_casadi.verification.verify import verify

PATH = RESULTS / "bench_second_order.json"
SUBSAMPLE = 6  # 51 samples per demo, 255 in all
ROLLOUT_TIME = 15.0  # s (5 times the demos' duration)
ROLLOUT_DT = 0.005  # s, Euler
MAX_ITER = 500  # Ipopt iterations unless a trial says otherwise
# name: (description, SEDS options (K = 7 unless given), savgol window or None)
TRIALS = {
    "first_order": ("first order, K = 7, P = I (baseline)", dict(order=1), None),
    "blocks_learned": ("per-block scaling, learned P", dict(lyapunov="learned"), None),
    "joint_identity": ("one scalar for the state, P = I (the simplest scaling)",
                       dict(scaling="joint", lyapunov="identity"), None),
    "blocks_identity": ("per-block scaling, P = I", dict(lyapunov="identity"), None),
    "blocks_learned_150": ("per-block scaling, learned P, at most 150 iterations",
                           dict(lyapunov="learned", max_iter=150), None),
    "blocks_learned_savgol": ("per-block scaling, learned P, Savitzky-Golay v and a (window 21)",
                              dict(lyapunov="learned"), 21),
    "blocks_mse_learned": ("per-block scaling, MSE, learned P, at most 150 iterations",
                           dict(lyapunov="learned", objective="mse", max_iter=150), None),
    "blocks_mse_identity": ("per-block scaling, MSE, P = I, at most 150 iterations",
                            dict(lyapunov="identity", objective="mse", max_iter=150), None),
    "joint_learned": ("one scalar for the state, learned P", dict(scaling="joint", lyapunov="learned"),
                      None),
}


def loop_data(window=None):
    """``(position demos, state demos, full-rate position demos)`` of the loop."""
    raw = synthetic_loop()
    method = None if window is None else "savgol"
    states = preprocess(raw, velocity=method, window=window, subsample=SUBSAMPLE, motion_order=2)
    return preprocess(raw, subsample=SUBSAMPLE), states, raw


def away_table() -> str:
    """Fraction of the state samples moving away from the target in V, per metric."""
    from seds_casadi.fit.metric import metric_from_data
    from seds_casadi.model.lyapunov import condition_number, fraction_away

    _, states, _ = loop_data()
    sc = BlockScaling.from_data(states.X, states.target)
    Z, Zd = sc.data(states.X, states.Xd)
    P = metric_from_data(Z, Zd, np.zeros(Z.shape[1]))
    identity = np.eye(Z.shape[1])
    rows = [["P = I, user units (one scalar)",
             fraction_away(states.X - states.target, states.Xd, identity), 1.0],
            ["P = I, per-block scaled", fraction_away(Z, Zd, identity), 1.0],
            ["the data's metric (`fit.metric.metric_from_data`), per-block scaled", fraction_away(Z, Zd, P),
             condition_number(P)]]
    return (f"Scales: s_x = {sc.scale[0]:.3g} m, s_v = {sc.scale[-1]:.3g} m/s. Samples of the "
            "state demos with `e^T P xidot > 0` (no model certified with that `P` can follow "
            "them):\n\n" + table(["metric", "fraction of samples moving away", "cond P"],
                                   [[r[0], f"{100 * r[1]:.1f}%", r[2]] for r in rows]))


def run_trial(name: str) -> dict:
    _, options, window = TRIALS[name]
    pos_demos, state_demos, raw = loop_data(window)
    options = dict({"n_components": 7}, **options)
    order, scaling = options.pop("order", 2), options.pop("scaling", "blocks")
    solver_options = {"max_iter": options.pop("max_iter", MAX_ITER)}
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        if order == 2:
            # as published: s_v the RMS speed (velocity scale 1), the scaling of this section
            config = FitConfig(solver_options=solver_options, initial_guess="algorithm1",
                               velocity_scales=(1.0,), **options)
            outcome = fit_states(state_demos.X, state_demos.Xd, state_demos.target, config,
                                 scaling=scaling)
            model = outcome.result.model
        else:
            est = SEDS(require_certified=False, solver_options=solver_options,
                       initial_guess="algorithm1", **options)
            outcome, model = est.fit(pos_demos).fit_outcome_, est.model_
    wall = time.perf_counter() - t0
    report = verify(model, state_demos if order == 2 else pos_demos, margin=DEFAULT_MARGIN)
    x0 = np.array([demo.positions[0] for demo in raw.demos])
    if order == 2:
        result = rollout_states(model, x0, dt=ROLLOUT_DT, max_time=ROLLOUT_TIME)
        paths = [positions(tr) for tr in result.trajectories]
    else:
        result = rollout(model, x0, attractor=model.attractor, dt=ROLLOUT_DT, max_time=ROLLOUT_TIME)
        paths = result.trajectories
    row = {"trial": name, "max_iter": solver_options["max_iter"], "verdict": report.statement,
           "certified": report.certified,
           "status": outcome.result.status, "iterations": outcome.result.iterations,
           "fit_s": wall, **reproduction_scores(paths, result.times, raw)}
    row["paths"] = [p[::20].tolist() for p in paths]
    return row


def scaling_gap(rows: list[dict]) -> str:
    """The joint-against-per-block sentence, from the rows (empty if either trial is missing)."""
    by = {r["trial"]: r for r in rows}
    if not {"joint_learned", "blocks_learned"} <= set(by):
        return ""
    _, states, _ = loop_data()
    scale = BlockScaling.from_data(states.X, states.target).scale
    return (f"; joint against per-block scaling with a learned P "
            f"({1e3 * by['joint_learned']['dtw_per_point']:.1f} against "
            f"{1e3 * by['blocks_learned']['dtw_per_point']:.1f} mm) differ by scales of "
            f"{scale[0]:.3g} against {scale[-1]:.3g}, so that gap shows how sensitive this "
            "nonconvex fit is, not a merit of either")


def render(stored: Results) -> str:
    rows = stored.rows
    cols = ["trial", "what", "certified", "status", "iterations", "fit s", "DTW / point (m)",
            "max DTW / point", "rollouts with a loop", "max final distance (m)"]
    body = [[r["trial"], TRIALS[r["trial"]][0], "yes" if r["certified"] else "no", r["status"],
             r["iterations"], r["fit_s"], r["dtw_per_point"], r["dtw_max"], f"{r['loops']} / 5",
             r["final_distance"]] for r in rows]
    return "\n\n".join([
        "## Second-order SEDS on a synthetic loop (`benchmarks/bench_second_order.py`)",
        header(stored.runs_of()),
        f"Five demos of `synthetic_loop()` (one self-intersecting loop over 3 s, 0.4 m wide), "
        f"every {SUBSAMPLE}th sample; SEDS-Likelihood with K = 7 unless said otherwise, at most "
        f"{MAX_ITER} Ipopt iterations unless said otherwise; rollouts of the learned field from "
        f"the demos' starts at rest for "
        f"{ROLLOUT_TIME:g} s (Euler, dt {ROLLOUT_DT:g} s). DTW / point is the DTW distance "
        "(`verification.measures.dtw_distance`) between a rollout's positions read at the "
        "demo's times and the demo, divided by its number of points, averaged over the 5 demos; "
        "a rollout makes the loop when its path crosses itself "
        "(`verification.measures.self_crossings`). `certified` is the "
        "verification of the 4-D field in user units with the model's own P. Every trial is "
        "one start (EM seed 0)" + scaling_gap(rows) + ".",
        *(["\n".join(run_notes(stored.runs_of()))] if run_notes(stored.runs_of()) else []),
        table(cols, body), away_table()])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", nargs="+", default=list(TRIALS), choices=list(TRIALS))
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    stored = load(PATH)
    if not args.render_only:
        done = {r["trial"]: r for r in stored.rows}
        run_id, record = current_run()
        stored.runs[run_id] = record
        for name in args.trials:
            row = run_trial(name)
            print(json.dumps({k: v for k, v in row.items() if k != "paths"}), flush=True)
            done[name] = {**row, "runs": [run_id]}
            stored.rows = [done[n] for n in TRIALS if n in done]
            if not args.no_write:
                save(PATH, stored.rows, stored.runs)
    text = render(stored)
    print(text)
    if not args.no_write:
        write_section("bench_second_order", text)


if __name__ == "__main__":
    main()
