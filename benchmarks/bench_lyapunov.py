"""SEDS with a learned Lyapunov metric P on the 30 LASA shapes (protocol P1), beside P = I.

Per shape and objective: learned P at K = 6 (joint and two-stage) and at K by BIC (joint;
likelihood: SEDS BIC over K = 1..10, MSE: K from the EM BIC), each from two starts per EM
seed (the data's metric and P = I), and the P = I models of the same configurations, run by
the same code in the same run.  Reports eq. 23, the fraction of training samples with
e^T P xd > 0 for the learned P and for P = I, the start that won, iterations, status, wall time
and the verification verdict (which checks the model with its own P).

Usage: python benchmarks/bench_lyapunov.py [--objectives likelihood mse] [--shapes Angle Sine]
       [--configs k6 k6_two_stage bic] [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from _common import header, published_setup, summary, table, write_section
from _results import RESULTS, combine, load, store
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.selection import fit_seds
from seds_casadi.model.lyapunov import condition_number, fraction_away
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.verification.measures import eq23
from seds_casadi.verification.verify import verify

CONFIGS = {"k6": ("K = 6, P learned jointly", dict(n_components=6, lyapunov_solve="joint")),
           "k6_two_stage": ("K = 6, P fixed from the data (two-stage)",
                            dict(n_components=6, lyapunov_solve="two-stage")),
           "bic": ("K by BIC over 1..10, P learned jointly",
                   dict(k_range=(1, 10), lyapunov_solve="joint")),
           "k6_identity": ("K = 6, P = I", dict(n_components=6, lyapunov="identity")),
           "bic_identity": ("K by BIC over 1..10, P = I", dict(k_range=(1, 10), lyapunov="identity"))}
IDENTITY_OF = {"k6": "k6_identity", "k6_two_stage": "k6_identity", "bic": "bic_identity"}


def one(demos, objective, **kwargs):
    t0 = time.perf_counter()
    kwargs = {"lyapunov": "learned", **kwargs}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        config = FitConfig(objective=objective, **published_setup(objective), **kwargs)
        out = fit_seds(demos.X, demos.Xd, demos.target, config)
    wall = time.perf_counter() - t0
    model = out.result.model
    rep = verify(model, demos, margin=DEFAULT_MARGIN, rollouts=False)
    chosen = [s for s in out.starts if s.n_components == model.n_components]
    winner = min((s for s in chosen if s.certified), key=lambda s: s.objective_value)
    E = demos.X - demos.target
    return {"K": model.n_components, "e": eq23(demos.Xd, model.velocity(demos.X)),
            "iters": int(out.result.iterations), "status": out.result.status, "wall_s": wall,
            "certified": bool(rep.certified), "winner": winner.metric_start,
            "iters_by_start": {s.metric_start: s.iterations for s in chosen},
            "status_by_start": {s.metric_start: s.status for s in chosen},
            "away_learned": fraction_away(E, demos.Xd, model.metric),
            "cond_P": 1.0 if model.metric_is_identity else condition_number(model.metric),
            "away_identity": fraction_away(E, demos.Xd, np.eye(E.shape[1]))}


def identity_e(row: dict, key: str) -> float | None:
    """eq. 23 of the P = I model for the same configuration, measured in the same run."""
    ident = row.get(IDENTITY_OF[key])
    return None if ident is None else ident["e"]


def run(shapes, objectives, configs):
    for obj in objectives:
        path = RESULTS / f"bench_lyapunov_{obj}.json"
        for i, name in enumerate(shapes):
            demos = protocol_p1(load_lasa(name))
            results = {key: one(demos, obj, **CONFIGS[key][1]) for key in configs}
            msg = ", ".join(f"{k} e={v['e']:.3f} ({v['winner']})" for k, v in results.items())
            print(f"[{obj} {i + 1}/{len(shapes)}] {name}: {msg}", flush=True)
            store(path, {"name": name}, results)


def render(objectives) -> str:
    files = {obj: load(RESULTS / f"bench_lyapunov_{obj}.json") for obj in objectives}
    out = ["## Learned Lyapunov metric on LASA, protocol P1 (`benchmarks/bench_lyapunov.py`)", "",
           header(combine(list(files.values())).runs_of()), "",
           "Learned P: every EM seed is solved from two starts, the data's metric (constrained "
           "regression of each A_k, `fit.initial.project`) and P = I (Algorithm 1); the best certified "
           "objective wins. e = eq. 23 on the training points; the P = I columns are the P = I "
           "models of the same configuration, measured in the same run. away = fraction of "
           "training samples with e^T P xd > 0, which no model certified by V = e^T P e can "
           "follow. verdict = the verification module's certificate with the model's own P.", ""]
    for obj in objectives:
        rows = files[obj].rows
        if not rows:
            continue
        label = "SEDS-Likelihood" if obj == "likelihood" else "SEDS-MSE"
        for key in IDENTITY_OF:
            text = CONFIGS[key][0]
            have = [r for r in rows if key in r]
            if not have:
                continue
            body, diffs = [], []
            for r in have:
                c = r[key]
                e_i = identity_e(r, key)
                diffs.append(None if e_i is None else c["e"] - e_i)
                body.append([r["name"], c["K"], f"{c['e']:.3f}", "-" if e_i is None else f"{e_i:.3f}",
                             f"{100 * c['away_learned']:.1f}%", f"{100 * c['away_identity']:.1f}%",
                             f"{c['cond_P']:.3g}", c["winner"], c["iters"], c["status"],
                             f"{c['wall_s']:.1f}", "certified" if c["certified"] else "NOT certified"])
            out += [f"### {label}, {text}", "",
                    table(["shape", "K", "e learned P", "e P = I", "away (P)", "away (I)", "cond P",
                           "winning start", "iters", "status", "wall [s]", "verdict"], body), ""]
            e = summary(r[key]["e"] for r in have)
            w = summary(r[key]["wall_s"] for r in have)
            d = [x for x in diffs if x is not None]
            n_opt = sum(r[key]["status"] == "optimal" for r in have)
            wins_i = sum(r[key]["winner"] == "identity" for r in have)
            line = (f"- {len(have)} shapes: e mean {e['mean']:.3f}, median {e['median']:.3f}, range "
                    f"[{e['min']:.3f}, {e['max']:.3f}]; certified {sum(r[key]['certified'] for r in have)}"
                    f"/{len(have)}; status optimal {n_opt}/{len(have)}; the P = I start won on "
                    f"{wins_i}; median wall {w['median']:.1f} s")
            if d:
                ie = summary(identity_e(r, key) for r in have if identity_e(r, key) is not None)
                line += (f". P = I on the same shapes: mean {ie['mean']:.3f}, median {ie['median']:.3f}; "
                         f"largest increase over P = I {max(d):+.3f} ({sum(x > 0.01 for x in d)} shapes "
                         "worse by more than 0.01)")
            away = summary(r[key]["away_learned"] for r in have)
            away_i = summary(r[key]["away_identity"] for r in have)
            its = {start: summary(r[key]["iters_by_start"][start] for r in have)["median"]
                   for start in ("data", "identity")}
            limits = {start: sum(r[key]["status_by_start"][start] != "optimal" for r in have)
                      for start in ("data", "identity")}
            out += [line + ".", f"- away: mean {100 * away['mean']:.1f}% with the learned P, "
                    f"{100 * away_i['mean']:.1f}% with P = I.",
                    f"- iterations to the optimum from each start at the chosen K (median): data's "
                    f"metric {its['data']:.0f}, P = I {its['identity']:.0f}; not optimal: "
                    f"{limits['data']} and {limits['identity']} shapes.", ""]
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objectives", nargs="+", default=["likelihood", "mse"])
    ap.add_argument("--shapes", nargs="+", default=None)
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    if not args.render_only:
        run(args.shapes or lasa_names(), args.objectives, args.configs)
    text = render(["likelihood", "mse"])
    print(text)
    if not args.no_write:
        write_section("bench_lyapunov", text)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
