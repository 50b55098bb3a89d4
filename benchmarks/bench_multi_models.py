"""One model, several ways of doing a task: the four LASA Multi_Models shapes (paper Fig. 15).

Each Multi_Models shape has demos that reach one target by different routes (e.g. from the
left and from above), all pooled into one model. Per shape and configuration: K, eq. 23, the
verification verdict (certificate and sampled evidence), the demo-start rollouts that reach
the target, the random-start rollouts that do, and the training wall time. Configurations:
SEDS-Likelihood with K by SEDS BIC over 1..10, SEDS-MSE with K from the EM BIC over 1..10,
each with P = I and with a learned Lyapunov metric (lyapunov="learned", joint).

Usage: python benchmarks/bench_multi_models.py [--shapes Multi_Models_1 ...]
       [--configs likelihood_identity ...] [--render-only] [--no-write]

The SEDS fits use the settings the published tables were measured with
(``_common.published_setup``: the paper's Algorithm 1 start and minors encoding, eq. 21 alone
for MSE); bench_convergence.py measures today's defaults.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from _common import header, published_setup, run_notes, summary, table, write_section
from _results import RESULTS, load, store
from seds_casadi.core.exceptions import SolverWarning
from seds_casadi.data.lasa import load_lasa, protocol_p1
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.selection import fit_seds
from seds_casadi.nlp.settings import DEFAULT_MARGIN
from seds_casadi.verification.measures import eq23
from seds_casadi.verification.verify import verify

SHAPES = [f"Multi_Models_{i}" for i in range(1, 5)]
PATH = RESULTS / "bench_multi_models.json"
CONFIGS = {
    "likelihood_identity": ("SEDS-Likelihood, K by SEDS BIC, P = I",
                            dict(objective="likelihood", lyapunov="identity")),
    "likelihood_learned": ("SEDS-Likelihood, K by SEDS BIC, learned P",
                           dict(objective="likelihood", lyapunov="learned")),
    "mse_identity": ("SEDS-MSE, K by EM BIC, P = I", dict(objective="mse", lyapunov="identity")),
    "mse_learned": ("SEDS-MSE, K by EM BIC, learned P", dict(objective="mse", lyapunov="learned")),
}


def one(demos, **kwargs) -> dict:
    """Fit with K by BIC over 1..10, verify with rollouts; the table's numbers."""
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        setup = published_setup(kwargs.get("objective", "likelihood"))
        out = fit_seds(demos.X, demos.Xd, demos.target, FitConfig(k_range=(1, 10), **setup, **kwargs))
    wall = time.perf_counter() - t0
    model = out.result.model
    rep = verify(model, demos, margin=DEFAULT_MARGIN)
    r = rep.rollouts
    return {"K": model.n_components, "k_edge": out.k_at_range_edge,
            "e": eq23(demos.Xd, model.velocity(demos.X)), "status": out.result.status,
            "wall_s": wall, "certified": bool(rep.certified), "statement": rep.statement,
            "demo_converged": r["demo_converged"], "n_demo": r["n_demo"],
            "random_converged": r["random_converged"], "n_random": r["n_random"],
            "spurious": len(rep.spurious_equilibria)}


def run(shapes, configs, note) -> None:
    for i, name in enumerate(shapes):
        demos = protocol_p1(load_lasa(name))
        for key in configs:
            res = one(demos, **CONFIGS[key][1])
            store(PATH, {"name": name}, {key: res}, note)
            print(f"[{i + 1}/{len(shapes)}] {name} {key}: K={res['K']} e={res['e']:.3f} "
                  f"{'certified' if res['certified'] else 'NOT certified'} demo starts "
                  f"{res['demo_converged']}/{res['n_demo']} in {res['wall_s']:.1f} s", flush=True)


def render() -> str:
    stored = load(PATH)
    rows = stored.ordered("name", SHAPES)
    out = ["## One model, several ways of doing a task: LASA Multi_Models "
           "(`benchmarks/bench_multi_models.py`)",
           "", header(stored.runs_of(rows)), "",
           "Each shape's 7 demos reach one target by two or three different routes and are pooled "
           "into one model (protocol P1). e = eq. 23 on the training points; verdict = the "
           "verification module's (Theorem 1 with the model's own P, plus sampled evidence); "
           "demo starts / random starts = rollouts from the 7 demo starts / 64 Sobol starts in the "
           "sample box that reach the target (within 1% of the data extent); spurious = equilibria "
           "other than the target found by the root finder; wall = training time (the whole K "
           "sweep for the likelihood, EM BIC plus one solve for MSE), in seconds.", ""]
    body = []
    for key, (label, _) in CONFIGS.items():
        for r in rows:
            if key not in r:
                continue
            c = r[key]
            body.append([r["name"], label, f"{c['K']}{' (edge)' if c['k_edge'] else ''}",
                         f"{c['e']:.3f}", "certified" if c["certified"] else "NOT certified",
                         f"{c['demo_converged']}/{c['n_demo']}",
                         f"{c['random_converged']}/{c['n_random']}", c["spurious"], c["status"],
                         f"{c['wall_s']:.1f}"])
    out += [table(["shape", "model", "K", "e", "verdict", "demo starts", "random starts",
                   "spurious", "status", "wall [s]"], body), ""]
    for key, (label, _) in CONFIGS.items():
        have = [r[key] for r in rows if key in r]
        if not have:
            continue
        e = summary(c["e"] for c in have)
        n_ok = sum(c["demo_converged"] == c["n_demo"] for c in have)
        out.append(f"- {label}: {len(have)} shapes, e mean {e['mean']:.3f}, median {e['median']:.3f}; "
                   f"certified {sum(c['certified'] for c in have)}/{len(have)}; every demo start "
                   f"reaches the target on {n_ok}/{len(have)}; median wall "
                   f"{summary(c['wall_s'] for c in have)['median']:.1f} s.")
    return "\n".join(out + run_notes(stored.runs_of(rows)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", nargs="+", default=SHAPES, choices=SHAPES)
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="", help="a sentence on how the run was made, kept with it")
    args = ap.parse_args()
    if args.render_only and args.note:
        ap.error("--note describes a measurement: give it with the run, not with --render-only")
    if not args.render_only:
        run(args.shapes, args.configs, args.note)
    text = render()
    print(text)
    if not args.no_write:
        write_section("bench_multi_models", text)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
