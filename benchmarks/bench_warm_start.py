"""Incremental retraining (Fig. 8): warm start from the previous model against a fresh fit.

For each LASA shape (protocol P1): SEDS-Likelihood at K = 5 learns from demos 1-4 (the
previous model); then demos 5-7 are added and the model is fitted on all 7 twice: fresh (EM,
Algorithm 1, one solve) and warm (one solve from the previous model,
``fit_seds(..., init_model=previous)``).  Times exclude the NLP's symbolic build (paid once per
problem size; the fresh fit pays it, the warm fit reuses it).  Accuracy: eq. 23 on the old
demos (1-4) and the new ones (5-7).

Usage: python benchmarks/bench_warm_start.py [--shapes A B ..] [--render-only] [--no-write]

The table cells are kept in benchmarks/results/bench_warm_start.json.

The SEDS fits use the settings the published tables were measured with
(``_common.published_setup``: the paper's Algorithm 1 start and minors encoding, eq. 21 alone
for MSE); bench_convergence.py measures today's defaults.
"""

from __future__ import annotations

import argparse

from _common import header, published_setup, table, write_section
from _results import RESULTS, Results, load, save, unsaved
from seds_casadi import Demos, load_lasa, protocol_p1
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.selection import fit_seds
from seds_casadi.verification.measures import eq23

PATH = RESULTS / "bench_warm_start.json"
SHAPES = ("Angle", "CShape", "Sine", "GShape")
K = 5
N_OLD = 4


def one_shape(shape: str) -> list:
    demos = protocol_p1(load_lasa(shape))
    old = Demos(demos.demos[:N_OLD], demos.target, "old")
    new = Demos(demos.demos[N_OLD:], demos.target, "new")
    config = FitConfig(n_components=K, **published_setup())
    previous = fit_seds(old.X, old.Xd, old.target, config).result.model
    fresh = fit_seds(demos.X, demos.Xd, demos.target, config)
    setup = published_setup()
    warm_config = FitConfig(**{key: setup[key] for key in ("encoding", "margin", "rate_bound")})
    warm = fit_seds(demos.X, demos.Xd, demos.target, warm_config, init_model=previous)

    def score(model, part):
        return eq23(part.Xd, model.velocity(part.X))

    def wall(outcome):
        return outcome.wall_s - sum(outcome.build_s.values())

    note = warm.result.info["warm_start"]
    return [shape,
            score(previous, old), score(previous, new),
            f"{wall(fresh):.2f}", fresh.result.iterations, score(fresh.result.model, old),
            score(fresh.result.model, new), "yes" if fresh.certified else "NO",
            f"{wall(warm):.2f}", f"{wall(fresh) / wall(warm):.1f}", warm.result.iterations,
            score(warm.result.model, old),
            score(warm.result.model, new), "yes" if warm.certified else "NO",
            len(note["projected_components"])]


COLUMNS = ["shape", "previous: old", "previous: new",
           "fresh [s]", "fresh iters", "fresh: old", "fresh: new", "fresh certified",
           "warm [s]", "fresh / warm time", "warm iters", "warm: old", "warm: new", "warm certified",
           "components projected at the start"]


def render(stored: Results) -> str:
    runs = stored.runs_of()
    load_text = " and ".join(f"{run['load_average']:.2f}" for run in runs if "load_average" in run)
    return "\n\n".join([
        "## Incremental retraining, warm start vs fresh (`benchmarks/bench_warm_start.py`)",
        header(runs),
        f"LASA, protocol P1, SEDS-Likelihood K = {K}, margin 1e-3, Ipopt. The previous model is "
        f"fitted on demos 1-{N_OLD}; demos {N_OLD + 1}-7 are then added and all 7 are fitted "
        "fresh (EM seed 0, Algorithm 1, one solve) and warm (one solve from the previous model; "
        "components that missed the margin plus the solver's headroom are projected onto it "
        "first). Times are wall seconds of the fit without the NLP's symbolic build. 'old' and "
        f"'new' are eq. 23 on demos 1-{N_OLD} and {N_OLD + 1}-7 (lower is better). The machine's "
        f"load average was {load_text or 'not recorded'} when the run started (other jobs share "
        "its cores). A warm start stays near the previous model's local optimum: on the new demos "
        "it may end worse or better than a fresh fit, which starts from EM on all the data.",
        table(COLUMNS, [r["cells"] for r in stored.rows])])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", nargs="+", default=list(SHAPES))
    parser.add_argument("--render-only", action="store_true",
                        help="re-render the table from benchmarks/results/ without fitting")
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    published = args.shapes == list(SHAPES)  # other shapes are a check, printed only
    stored = load(PATH)
    if not args.render_only:
        rows = [{"shape": shape, "cells": one_shape(shape)} for shape in args.shapes]
        if published:
            save(PATH, rows)
        stored = load(PATH) if published else unsaved(rows)
    text = render(stored)
    print(text)
    if not args.no_write and (published or args.render_only):
        write_section("bench_warm_start", text)

if __name__ == "__main__":
    main()
