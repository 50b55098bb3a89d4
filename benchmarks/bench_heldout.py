"""Held-out accuracy on LASA (protocol P2, LPV-DS / ds-opt): fit on demos 1-4, score on 5-7.

The project's headline accuracy table. For each configuration and each of the 26 single-pattern
shapes (every 2nd sample, the dataset's velocities): the model is fitted on demos 1-4 with the
public estimator (``SEDS``) and scored on demos 5-7 (:func:`seds_casadi.verification.heldout.
heldout_scores`): Vrmse (mm/s), the direction error e_dot, and the DTW distance of an explicit-Euler
rollout (dt 0.01 s, at most 3000 steps, stopped below 0.1 mm/s) from each test demo's 20th point.
Each row also has the verification's verdict on the training demos, the fit time, whether every
test rollout ended within 1% of the data extent of the target, and eq. 23 of the same
configuration fitted under protocol P1 (all 7 demos, every 10th sample, the paper's setting).

Usage: python benchmarks/bench_heldout.py [--configs NAME ...] [--shapes Angle ...] [--jobs 2]
       [--no-p1] [--render-only] [--no-write] [--note TEXT]

A run with ``--shapes`` prints its rows and keeps nothing: the published table covers all 26.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from _common import DOC, header, run_notes, table, write_section
from _results import RESULTS, load, store, unsaved
from seds_casadi import SEDS
from seds_casadi.data.lasa import lasa_single_names, load_lasa, protocol_p1, protocol_p2
from seds_casadi.verification.heldout import heldout_scores
from seds_casadi.verification.measures import eq23

PATH = RESULTS / "bench_heldout.json"
REACH_FRACTION = 0.01
"""A test rollout reaches the target when it ends within this fraction of the data extent."""

CONFIGS = {
    "likelihood-k6-identity": ("SEDS-Likelihood, K = 6, P = I",
                               dict(n_components=6, objective="likelihood", lyapunov="identity")),
    "likelihood-k6-learned": ("SEDS-Likelihood, K = 6, learned P",
                              dict(n_components=6, objective="likelihood", lyapunov="learned")),
    "likelihood-bic-learned": ("SEDS-Likelihood, K by BIC over 1..10, learned P",
                               dict(n_components="bic", objective="likelihood", lyapunov="learned")),
    "mse-bic-learned": ("SEDS-MSE, K by BIC (EM), learned P",
                        dict(n_components="bic", objective="mse", lyapunov="learned")),
    "mse-k6-identity": ("SEDS-MSE, K = 6, P = I", dict(n_components=6, objective="mse",
                                                       lyapunov="identity")),
    "mse-k6-learned": ("SEDS-MSE, K = 6, learned P", dict(n_components=6, objective="mse",
                                                         lyapunov="learned")),
    "mse-k6-learned-rate1e3": ("SEDS-MSE, K = 6, learned P, rate bound 1e3 (the earlier bound)",
                               dict(n_components=6, objective="mse", lyapunov="learned",
                                    rate_bound=1e3)),
    "rollout-k6-learned": ("SEDS-Likelihood, K = 6, learned P, refined by rollouts",
                           dict(n_components=6, objective="rollout", lyapunov="learned")),
    "likelihood-k6-auto-validation": ("SEDS-Likelihood, K = 6, P by validation",
                                      dict(n_components=6, lyapunov="auto", select="validation")),
    "rollout-k6-auto-validation": ("SEDS-Likelihood, K = 6, P by validation, refined by rollouts "
                                   "(`SEDS()`)",
                                   dict(n_components=6, objective="rollout", lyapunov="auto",
                                        select="validation")),
    "rollout-kauto-validation": ("SEDS-Likelihood, K in 4, 6, 8 and P by validation, refined by "
                                 "rollouts",
                                 dict(n_components="auto", k_range=(4, 8), objective="rollout",
                                      lyapunov="auto", select="validation")),
}
"""Configurations by name: a label and the ``SEDS`` parameters."""

PUBLISHED = [("SEDS (published, LPV-DS paper's code)", 6.34, 0.099, 3954),
             ("PC-GMM + LPV-DS (published)", 5.19, 0.062, 1749)]
"""Means over the 26 shapes, test demos, 10 repetitions, as published for this protocol."""
TARGETS = (4.7, 0.056, 1575)
"""The issue's targets: 10% ahead of PC-GMM + LPV-DS on each mean."""


def _fit(params: dict, demos):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        est = SEDS(**params, require_certified=False).fit(demos)
        return est, time.perf_counter() - t0


def _extent(demos) -> float:
    X = demos.X
    return float(np.linalg.norm(X.max(axis=0) - X.min(axis=0)))


def _verification_fields(report) -> dict:
    """What the row keeps of the verification report."""
    repro, speed = report.reproduction, report.stiffness
    return {"certified": bool(report.certified), "statement": report.statement,
            "reproduction_ok": None if repro is None else bool(repro["ok"]),
            "poor_demos": None if repro is None else repro["poor"],
            "peak_speed_ratio": None if speed is None else speed["peak_ratio"],
            "spectral_radius": None if speed is None else speed["spectral_radius"]}


def measure(config: str, name: str, p1: bool) -> dict:
    """One configuration on one shape: held-out scores, verdict, fit time, P1 eq. 23."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    params = CONFIGS[config][1]
    demos = load_lasa(name)
    train, test = protocol_p2(demos)
    est, fit_s = _fit(params, train)
    scores = heldout_scores(est.model_, test)
    reach = REACH_FRACTION * _extent(test)
    row = {"K": int(est.n_components_), "fit_s": fit_s,
           "vrmse": scores["vrmse_mean"], "e_dot": scores["e_dot_mean"], "dtwd": scores["dtwd_mean"],
           "dtwd_worst_demo": max(scores["dtwd"]),
           "reached": sum(dist <= reach for dist in scores["final_distance"]),
           "n_test": len(scores["final_distance"]), **_verification_fields(est.verification_)}
    if p1:
        p1_demos = protocol_p1(demos)
        est1, _ = _fit(params, p1_demos)
        row["p1_eq23"] = eq23(p1_demos.Xd, est1.predict(p1_demos.X))
        row["p1_certified"] = bool(est1.verification_.certified)
    return row


def run(configs, shapes, jobs: int, p1: bool, keep: bool, note: str, path=PATH) -> list[dict]:
    tasks = [(c, n) for c in configs for n in shapes]
    rows = []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(measure, c, n, p1): (c, n) for c, n in tasks}
        for i, (future, (config, name)) in enumerate(futures.items()):
            row = {"config": config, "name": name, **future.result()}
            rows.append(row)
            if keep:
                store(path, {"config": config, "name": name}, row, note)
            print(f"[{i + 1}/{len(tasks)}] {config} {name}: K={row['K']} Vrmse {row['vrmse']:.2f} "
                  f"e_dot {row['e_dot']:.3f} DTWD {row['dtwd']:.0f} fit {row['fit_s']:.1f} s "
                  f"{'certified' if row['certified'] else 'NOT CERTIFIED'}", flush=True)
    return rows


# ------------------------------------------------------------------- rendering
def _worst(rows, key) -> str:
    r = max(rows, key=lambda r: r[key])
    return f"{r['name']} {r[key]:.3g}"


def _mean(rows, key) -> float | None:
    vals = [r[key] for r in rows if r.get(key) is not None]
    return statistics.fmean(vals) if vals else None


def _big(x: float) -> str:
    """A DTWD: whole numbers, or 3 digits once a diverging rollout has made it astronomical."""
    return f"{x:.0f}" if x < 1e7 else f"{x:.3g}"


def _fmt(x, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def summary_rows(rows_by_config: dict) -> list[list]:
    body = [[label, "-", f"{v:.2f}", f"{e:.3f}", f"{w:.0f}", "-", "-", "-", "-", "-", "-", "-", "-"]
            for label, v, e, w in PUBLISHED]
    for config, rows in rows_by_config.items():
        n = len(rows)
        body.append([CONFIGS[config][0] if config in CONFIGS else config, n,
                     f"{_mean(rows, 'vrmse'):.2f}", f"{_mean(rows, 'e_dot'):.3f}",
                     _big(_mean(rows, 'dtwd')), _big(statistics.median(r['dtwd'] for r in rows)),
                     " / ".join(_worst(rows, k) for k in ("vrmse", "e_dot", "dtwd")),
                     f"{sum(r['reached'] == r['n_test'] for r in rows)}/{n}",
                     f"{sum(r['certified'] for r in rows)}/{n}",
                     _fmt(_mean(rows, "p1_eq23"), ".3f"),
                     f"{_mean(rows, 'fit_s'):.1f} / {max(r['fit_s'] for r in rows):.1f}",
                     _repro_cell(rows), _stiff_cell(rows)])
    return body


def _stiff_cell(rows) -> str:
    known = [r for r in rows if r.get("peak_speed_ratio") is not None]
    if not known:
        return "-"
    return (f"{max(r['peak_speed_ratio'] for r in known):.3g} / "
            f"{max(r['spectral_radius'] for r in known):.3g}")


def _repro_cell(rows) -> str:
    known = [r for r in rows if r.get("reproduction_ok") is not None]
    return f"{sum(r['reproduction_ok'] for r in known)}/{len(known)}" if known else "-"


def per_shape(rows_by_config: dict) -> str:
    body = []
    for config, rows in rows_by_config.items():
        for r in rows:
            body.append([config, r["name"], r["K"], f"{r['vrmse']:.2f}", f"{r['e_dot']:.3f}",
                         _big(r["dtwd"]), f"{r['reached']}/{r['n_test']}",
                         "yes" if r["certified"] else "no",
                         {None: "-", True: "good", False: "poor"}[r.get("reproduction_ok")],
                         _fmt(r.get("peak_speed_ratio"), ".3g"), _fmt(r.get("spectral_radius"), ".3g"),
                         _fmt(r.get("p1_eq23"), ".3f"), f"{r['fit_s']:.1f}"])
    return table(["config", "shape", "K", "Vrmse", "e_dot", "DTWD", "test rollouts reach", "certified",
                  "reproduction (train)", "peak speed / demos'", "spectral radius [1/s]",
                  "P1 eq. 23", "fit [s]"], body)


def render(stored, tag: str = "") -> str:
    order = {n: i for i, n in enumerate(lasa_single_names())}
    by_config: dict = {}
    for config in list(CONFIGS) + sorted({r["config"] for r in stored.rows} - set(CONFIGS)):
        rows = [r for r in stored.rows if r["config"] == config]
        if rows:
            by_config[config] = sorted(rows, key=lambda r: order.get(r["name"], len(order)))
    title = "Held-out accuracy on LASA, protocol P2" + (f" ({tag})" if tag else "")
    out = [f"## {title} (`benchmarks/bench_heldout.py{' --tag ' + tag if tag else ''}`)", "",
           header(stored.runs_of()), "",
           "The headline accuracy table. 26 single-pattern shapes (the four Multi_Models excluded), "
           "every 2nd sample with the dataset's velocities; fitted on demos 1-4 with `SEDS(...)`, "
           "scored on demos 5-7. Vrmse: mean over test points of sqrt(|v_hat - v|^2 / d), mm/s. "
           "e_dot: mean of |1 - cos(v_hat, v)|. DTWD: classic DTW (Euclidean point cost, not "
           "normalised) between the 500-point test demo and an explicit-Euler rollout (dt 0.01 s, "
           "at most 3000 steps, stopped below 0.1 mm/s) from its 20th point. Means over the shapes; "
           "worst = the shape with the largest value of each column. Reach: shapes whose three "
           "test rollouts all end within 1% of the data extent of the target. Certified: the "
           "verification module on the training demos. P1 eq. 23: the same configuration fitted on "
           "all 7 demos, every 10th sample (the paper's protocol). Fit: mean / largest wall time "
           "of one fit on the 4 training demos, one process, one thread. Reproduction good: shapes "
           "whose model the verification finds reproduces all 4 training demos. Peak speed ratio: "
           "the largest speed over the data box against the demos' peak; spectral radius: the "
           "largest of the Jacobian over the data box (explicit Euler is stable up to 2 / rho). "
           "`SEDS()` and a problem file that names only its data fit the configuration of the "
           "row marked `SEDS()` (pooled arrays, which cannot be rolled out: the learned-P row's). "
           "Fit times were measured beside other benchmarks (the runs' notes), so compare them "
           "within a row's run. The published rows are "
           "the LPV-DS paper's means (10 repetitions of its code); targets of this project: Vrmse "
           f"<= {TARGETS[0]}, e_dot <= {TARGETS[1]}, DTWD <= {TARGETS[2]}.", "",
           table(["configuration", "shapes", "Vrmse", "e_dot", "DTWD", "DTWD median",
                  "worst Vrmse / e_dot / DTWD", "reach", "certified", "P1 eq. 23", "fit [s] mean / max",
                  "reproduction good (train)", "largest peak speed ratio / spectral radius [1/s]"],
                 summary_rows(by_config)), "",
           "<details><summary>Per shape</summary>", "", per_shape(by_config), "", "</details>"]
    notes = run_notes(stored.runs_of())
    return "\n".join(out + ([""] + notes if notes else []))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--shapes", nargs="+", default=None, choices=lasa_single_names())
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-p1", action="store_true", help="skip the P1 eq. 23 fits")
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="", help="a sentence on how the run was made, kept with it")
    ap.add_argument("--tag", default="", help="keep the rows apart, in bench_heldout_TAG.json "
                    "(e.g. a run before a change)")
    args = ap.parse_args()
    path = RESULTS / f"bench_heldout_{args.tag}.json" if args.tag else PATH
    if args.render_only and args.note:
        ap.error("--note describes a measurement: give it with the run, not with --render-only")
    keep = args.shapes is None
    if not args.render_only:
        rows = run(args.configs, args.shapes or lasa_single_names(), args.jobs, not args.no_p1, keep,
                   args.note, path)
        if not keep:
            print(render(unsaved(rows)))
            return
    text = render(load(path), args.tag)
    print(text)
    if not args.no_write:
        write_section("bench_heldout" + (f"_{args.tag}" if args.tag else ""), text)
        print(f"wrote section into {DOC}", file=sys.stderr)


if __name__ == "__main__":
    main()
