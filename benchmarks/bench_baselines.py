"""SEDS against the baselines on the 30 LASA shapes under protocol P1 (paper Table II, Fig. 3).

Per shape: SEDS-Likelihood (and, with ``--objectives likelihood mse``, SEDS-MSE), unconstrained
GMR (EM only) at the same K, and GPR (scikit-learn, one GaussianProcessRegressor per output
dimension, :class:`seds_casadi.fit.baselines.GPRBaseline`). Each gets eq. 23 on the training
points, its number of stored parameters, its training time, its retrieval time (one query
point) and the verification module's verdict with the same default settings: the Theorem 1
certificate for the GMMs, and for all of them the sampled evidence (f(xi*) = 0?, Vdot > 0
samples, rollouts from the demo starts and 64 random starts, spurious equilibria). GPR has no
certificate to check: its verdict is the sampled evidence only.

K is 6 by default; ``--k bic`` takes K from the SEDS BIC over 1..10 (likelihood; MSE: the EM
BIC) and gives GMR the same K, as the paper's Table II does.

Usage: python benchmarks/bench_baselines.py [--shapes Angle Sine] [--k 6|bic]
       [--objectives likelihood mse] [--gpr-max-points 1000] [--render-only] [--no-write]

The SEDS fits use the settings the published tables were measured with
(``_common.published_setup``: the paper's Algorithm 1 start and minors encoding, eq. 21 alone
for MSE); bench_convergence.py measures today's defaults.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from _common import header, median_time, published_setup, run_notes, summary, table, write_section
from _results import RESULTS, load, store
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.fit.baselines import DEFAULT_MAX_POINTS, GPRBaseline
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.initial import fit_em
from seds_casadi.fit.selection import fit_seds
from seds_casadi.model.gmm import parameter_count
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.verification.measures import eq23
from seds_casadi.verification.verify import verify

RETRIEVAL_REPEATS = 200


def evidence(model, demos, train_s: float, n_p: int) -> dict:
    """eq. 23, retrieval time and the verification's verdict and evidence for one model."""
    f = model.velocity if hasattr(model, "velocity") else model.predict
    x = demos.X[demos.n_samples // 2][None]
    retrieval = median_time(lambda: f(x), RETRIEVAL_REPEATS)
    rep = verify(model, demos, attractor=demos.target, margin=DEFAULT_MARGIN)
    r, box = rep.rollouts, rep.vdot["box"]
    att = next(c for c in rep.checks if c.name == "attractor_equilibrium")
    return {"e": eq23(demos.Xd, f(demos.X)), "n_p": n_p, "train_s": train_s,
            "retrieval_s": retrieval, "certified": bool(rep.certified), "is_gmm": rep.is_gmm,
            "statement": rep.statement, "attractor_equilibrium": bool(att.passed),
            "vdot_positive": float(box["fraction_positive"]),
            "demo_converged": r["demo_converged"], "n_demo": r["n_demo"],
            "random_converged": r["random_converged"], "n_random": r["n_random"],
            "stalled": r["stalled"], "diverged": r["diverged"],
            "spurious": len(rep.spurious_equilibria), "verify_s": rep.timings["total"]}


def seds(demos, objective: str, k) -> tuple[dict, int]:
    kwargs = dict(n_components=6) if k == "6" else dict(k_range=(1, 10))
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        config = FitConfig(objective=objective, **published_setup(objective), **kwargs)
        out = fit_seds(demos.X, demos.Xd, demos.target, config)
    train = time.perf_counter() - t0
    model = out.result.model
    res = evidence(model, demos, train, parameter_count(model.n_components, 2, objective))
    return {**res, "K": model.n_components, "status": out.result.status}, model.n_components


def gmr(demos, K: int) -> dict:
    t0 = time.perf_counter()
    model = fit_em(demos.X, demos.Xd, K, random_state=0)
    train = time.perf_counter() - t0
    return {**evidence(model, demos, train, parameter_count(K, 2, "em")), "K": K}


def gpr(demos, max_points: int) -> dict:
    t0 = time.perf_counter()
    model = GPRBaseline(max_points=max_points).fit(demos)
    train = time.perf_counter() - t0
    return {**evidence(model, demos, train, model.parameter_count), "n_train": model.n_train_}


def run(shapes, objectives, k, max_points, path, note) -> None:
    for i, name in enumerate(shapes):
        demos = protocol_p1(load_lasa(name))
        res = {}
        for obj in objectives:
            res[f"seds_{obj}"], K = seds(demos, obj, k)
            res[f"gmr_{obj}"] = gmr(demos, K)
        res["gpr"] = gpr(demos, max_points)
        store(path, {"name": name}, {**res, "n": demos.n_samples}, note)
        msg = ", ".join(f"{key} e={v['e']:.3f} {'certified' if v['certified'] else 'not certified'}"
                        for key, v in res.items())
        print(f"[{i + 1}/{len(shapes)}] {name}: {msg}", flush=True)


def label(key: str) -> str:
    return {"gpr": "GPR", "seds_likelihood": "SEDS-Likelihood", "seds_mse": "SEDS-MSE",
            "gmr_likelihood": "GMR (EM only)", "gmr_mse": "GMR (EM only), MSE's K"}[key]


def verdict_cell(c: dict) -> str:
    if not c["is_gmm"]:
        return "no certificate (sampled evidence only)"
    return "certified" if c["certified"] else "not certified"


def per_shape(rows, keys) -> str:
    body = []
    for r in rows:
        for key in keys:
            if key not in r:
                continue
            c = r[key]
            body.append([r["name"], label(key), c.get("K", "-"), c["n_p"], f"{c['e']:.3f}",
                         f"{c['train_s']:.2f}", f"{1e3 * c['retrieval_s']:.3f}", verdict_cell(c),
                         "yes" if c["attractor_equilibrium"] else "no",
                         f"{100 * c['vdot_positive']:.1f}%", f"{c['demo_converged']}/{c['n_demo']}",
                         f"{c['random_converged']}/{c['n_random']}", c["stalled"], c["spurious"]])
    return table(["shape", "model", "K", "n_p", "e", "train [s]", "retrieval [ms]", "verdict",
                  "f(xi*) = 0", "Vdot > 0 (box)", "demo starts", "random starts", "stalled",
                  "spurious"], body)


def aggregate(rows, keys) -> str:
    body = []
    for key in keys:
        have = [r[key] for r in rows if key in r]
        if not have:
            continue
        e, t, q = (summary(c[f] for c in have) for f in ("e", "train_s", "retrieval_s"))
        npar = summary(c["n_p"] for c in have)
        body.append([label(key), len(have), f"{e['mean']:.3f}", f"{e['median']:.3f}",
                     f"[{e['min']:.3f}, {e['max']:.3f}]", f"{npar['mean']:.0f}",
                     f"{t['mean']:.2f}", f"{t['median']:.2f}", f"{1e3 * q['median']:.3f}",
                     f"{sum(c['certified'] for c in have)}/{len(have)}"
                     if have[0]["is_gmm"] else "no certificate",
                     sum(c["demo_converged"] == c["n_demo"] for c in have),
                     sum(c["spurious"] > 0 for c in have), sum(c["vdot_positive"] > 0 for c in have)])
    return table(["model", "shapes", "e mean", "e median", "e range", "n_p mean", "train mean [s]",
                  "train median [s]", "retrieval median [ms]", "certified",
                  "shapes: all demo starts reach xi*", "shapes: spurious equilibria",
                  "shapes: Vdot > 0 samples"], body)


def render(path, objectives, k, max_points) -> str:
    keys = [f"seds_{o}" for o in objectives] + [f"gmr_{o}" for o in objectives] + ["gpr"]
    stored = load(path)
    rows = stored.ordered("name", lasa_names())
    n_sub = sum(r["gpr"]["n_train"] < r["n"] for r in rows if "gpr" in r)
    kdesc = "K = 6" if k == "6" else "K by BIC over 1..10 (SEDS BIC; MSE: EM BIC), GMR at the same K"
    out = [f"## SEDS against GMR and GPR on LASA, protocol P1 (`benchmarks/bench_baselines.py`, {kdesc})",
           "", header(stored.runs_of(rows)), "",
           f"{len(rows)} shapes. e = eq. 23 on the training points; n_p = numbers stored to predict "
           "(GMMs: free parameters, docs/design.md section 3; GPR: kernel hyperparameters plus the "
           "training inputs and one weight per point and output, as in the paper's Table II note); "
           "train = training wall time (SEDS: EM, build and solve; GMR: EM; GPR: hyperparameter "
           "fit); retrieval = median time of one velocity query at one point through the Python "
           f"API ({RETRIEVAL_REPEATS} calls). Verdict: the verification module with default settings. "
           "GPR has no Theorem 1 certificate to check, so its verdict is the sampled evidence "
           "only: whether f(xi*) = 0, the share of Vdot > 0 samples of V = |xi - xi*|^2 in the "
           "sample box (counter-evidence for that V, not proof of instability), rollouts from "
           "the 7 demo starts and 64 random starts that reach the target, stalled rollouts, and "
           "equilibria other than the target. GPR: zero prior mean, C * RBF + White kernel per "
           f"output dimension, at most {max_points} training points "
           f"({n_sub} of {len(rows)} shapes subsampled). LWPR and BM (the paper's other two "
           "baselines) have no maintained Python package and are not run.", "",
           "### Over the shapes", "", aggregate(rows, keys), "",
           "<details><summary>Per shape</summary>", "", per_shape(rows, keys), "", "</details>"]
    notes = run_notes(stored.runs_of(rows))
    return "\n".join(out + ([""] + notes if notes else []))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", nargs="+", default=None)
    ap.add_argument("--objectives", nargs="+", default=["likelihood"], choices=["likelihood", "mse"])
    ap.add_argument("--k", default="6", choices=["6", "bic"])
    ap.add_argument("--gpr-max-points", type=int, default=DEFAULT_MAX_POINTS)
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="", help="a sentence on how the run was made, kept with it")
    args = ap.parse_args()
    tag = "_".join(args.objectives) + ("" if args.k == "6" else "_bic")
    path = RESULTS / f"bench_baselines_{tag}.json"
    if args.render_only and args.note:
        ap.error("--note describes a measurement: give it with the run, not with --render-only")
    if not args.render_only:
        run(args.shapes or lasa_names(), args.objectives, args.k, args.gpr_max_points, path, args.note)
    text = render(path, args.objectives, args.k, args.gpr_max_points)
    print(text)
    if not args.no_write:
        write_section(f"bench_baselines_{tag}", text)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
