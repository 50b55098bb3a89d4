"""The convergence matrix: how often the default settings end "optimal".

Cases: the 30 LASA shapes (protocol P1) and the synthetic 3-D and 4-D curl-field problems
(:func:`synthetic_problems`), at every ``K`` of ``--k``, for each objective, one EM seed, the
package's default settings (``fit_seds`` at fixed ``K``).  A documented refusal (``K`` above
the number of samples) counts as handled.  Every case that does not end "optimal" is listed
with its status and the solver's own reason.  ``--encodings`` runs one column per encoding
("auto" is the default: the encoding :func:`seds_casadi.model.encodings.resolve_encoding` picks);
``--previous`` adds a column with the package's earlier defaults, those of the published
paper-reproduction tables (``_common.published_setup``: Algorithm 1 start, minors encoding, at
most 500 Ipopt iterations, eq. 21 alone for MSE), run by the same code in the same run.

Usage: python benchmarks/bench_convergence.py [--objectives likelihood mse] [--shapes Angle ...]
       [--synthetic-only | --lasa-only] [--k 1 10] [--encodings auto minors cholesky]
       [--previous] [--n-jobs 2] [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
import warnings

import numpy as np

from _common import header, published_setup, table, write_section
from _results import RESULTS, Results, load, save
from seds_casadi.core.exceptions import InputError
from seds_casadi.data.lasa import lasa_names, load_lasa, protocol_p1
from seds_casadi.data.synthetic import synthetic_nonlinear
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.multistart import StartsFailed
from seds_casadi.fit.parallel import run_tasks
from seds_casadi.fit.selection import fit_seds
from seds_casadi.verification.measures import eq23

SYNTHETIC_STARTS = {
    3: [[2.0, 1.0, 0.5], [-1.5, 2.0, -1.0], [0.5, -2.0, 1.5], [1.0, 1.5, -2.0]],
    4: [[2.0, 1.0, 0.5, -1.0], [-1.5, 2.0, -1.0, 0.5], [0.5, -2.0, 1.5, 1.0],
        [1.0, 1.5, -2.0, -0.5]],
}


def synthetic_problems() -> dict:
    """The named synthetic set: curl-field demos in 3-D and 4-D, clean and with noise."""
    out = {}
    for d, starts in SYNTHETIC_STARTS.items():
        for noise in (0.0, 0.02):
            out[f"synthetic_{d}d_noise{noise:g}"] = synthetic_nonlinear(
                np.array(starts), dt=0.02, n_steps=100, noise=noise, random_state=1)
    return out


def one_case(args) -> dict:
    name, demos, objective, K, encoding, guess, setting = args
    t0 = time.perf_counter()
    row = {"case": name, "objective": objective, "K": K, "encoding": encoding,
           "initial_guess": guess, "setting": setting}
    if setting == "previous":
        kwargs = published_setup(objective)
    else:
        kwargs = {} if encoding == "auto" else {"encoding": encoding}
        if guess != "regression":
            kwargs["initial_guess"] = guess
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            config = FitConfig(n_components=K, objective=objective, **kwargs)
            out = fit_seds(demos.X, demos.Xd, demos.target, config)
    except InputError as exc:  # a documented refusal, e.g. K > n_samples
        row.update(status="refused", reason=str(exc), wall_s=time.perf_counter() - t0)
        return row
    except StartsFailed as exc:
        row.update(status="start_failed", reason=str(exc), wall_s=time.perf_counter() - t0)
        return row
    res = out.result
    row["eq23"] = float(eq23(demos.Xd, res.model.velocity(demos.X)))
    row.update(status=res.status, raw=res.raw_status, iters=int(res.iterations),
               wall_s=time.perf_counter() - t0, certified=bool(out.certified),
               solve_s=float(res.timings.get("solve_s", float("nan"))),
               encoding_used=res.info.get("encoding", encoding))
    return row


def cases(args) -> list:
    problems = {}
    if not args.synthetic_only:
        for name in args.shapes or lasa_names():
            problems[name] = protocol_p1(load_lasa(name))
    if not args.lasa_only:
        problems.update(synthetic_problems())
    settings = [(enc, guess, "") for enc in args.encodings for guess in args.initial_guesses]
    if args.previous:
        settings.append(("minors", "algorithm1", "previous"))
    return [(name, demos, obj, K, *setting) for obj in args.objectives
            for name, demos in problems.items() for K in range(args.k[0], args.k[1] + 1)
            for setting in settings]


def label(row: dict) -> str:
    """A row's settings: encoding / initial guess, or the previous defaults."""
    if row.get("setting") == "previous":
        return "previous defaults"
    return f"{row.get('encoding_used', row['encoding'])} / {row.get('initial_guess', 'algorithm1')}"


def render(stored: Results) -> str:
    rows = stored.rows
    parts = [header(stored.runs_of()), "",
             "Default settings, one EM seed (0), fixed K. \"optimal\" is Ipopt's "
             "Solve_Succeeded; \"refused\" is a documented refusal (K above the number of "
             "samples); anything else is listed below with its cause.", ""]
    groups = {}
    n_lasa = len({r["case"] for r in rows if not r["case"].startswith("synthetic")})
    for r in rows:
        kind = f"LASA ({n_lasa} shapes)" if not r["case"].startswith("synthetic") else "synthetic 3-D/4-D"
        groups.setdefault((r["objective"], kind, label(r)), []).append(r)
    summary_rows = []
    for (obj, kind, settings), rs in sorted(groups.items()):
        n_opt = sum(r["status"] == "optimal" for r in rs)
        n_ref = sum(r["status"] == "refused" for r in rs)
        ks = sorted({r["K"] for r in rs})
        its = [r["iters"] for r in rs if "iters" in r]
        times = [r["solve_s"] for r in rs if "solve_s" in r]
        eqs = [r["eq23"] for r in rs if "eq23" in r]
        summary_rows.append([obj, kind, settings, f"{ks[0]}..{ks[-1]}", len(rs),
                             f"{n_opt} ({100 * n_opt / max(len(rs) - n_ref, 1):.0f}%)", n_ref,
                             len(rs) - n_opt - n_ref,
                             f"{statistics.median(its):.0f}" if its else "-",
                             f"{statistics.median(times):.2f}" if times else "-",
                             f"{statistics.mean(eqs):.4f}" if eqs else "-"])
    parts.append(table(["objective", "cases", "encoding / initial guess", "K", "n", "optimal",
                        "refused", "other", "median iterations", "median solve (s)",
                        "mean eq. 23"], summary_rows))
    labels = sorted({label(r) for r in rows})
    if len({r["K"] for r in rows}) == 1 and len(labels) > 1:
        parts += ["", "Per case, side by side (status / iterations / solve s / eq. 23):", "",
                  per_case(rows, labels)]
    others = [r for r in rows if r["status"] not in ("optimal", "refused")]
    parts += ["", f"Cases that did not end \"optimal\" ({len(others)}):", ""]
    if others:
        parts.append(table(["objective", "case", "K", "encoding / initial guess", "status",
                            "solver's reason", "iterations", "certified"],
                           [[r["objective"], r["case"], r["K"], label(r), r["status"],
                             r.get("raw", r.get("reason", ""))[:80], r.get("iters", "-"),
                             r.get("certified", "-")] for r in others]))
    return "\n".join(parts)


def per_case(rows: list, labels: list) -> str:
    """One row per (case, objective), one column per setting (:func:`label`)."""
    by = {}
    for r in rows:
        by.setdefault((r["case"], r["objective"]), {})[label(r)] = r

    def cell(r):
        if r is None or "iters" not in r:
            return "-" if r is None else r["status"]
        return f"{r['status']} / {r['iters']} / {r['solve_s']:.2f} / {r['eq23']:.3f}"
    return table(["case", "objective", *labels],
                 [[c, o, *(cell(g.get(x)) for x in labels)] for (c, o), g in sorted(by.items())])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objectives", nargs="+", default=["likelihood", "mse"])
    ap.add_argument("--shapes", nargs="+")
    ap.add_argument("--synthetic-only", action="store_true")
    ap.add_argument("--lasa-only", action="store_true")
    ap.add_argument("--k", nargs=2, type=int, default=[1, 10])
    ap.add_argument("--encodings", nargs="+", default=["auto"])
    ap.add_argument("--initial-guesses", nargs="+", default=["regression"],
                    help="regression (the default) and/or algorithm1 (the paper's, the previous default)")
    ap.add_argument("--previous", action="store_true",
                    help="add a column with the previous defaults (published_setup)")
    ap.add_argument("--n-jobs", type=int, default=1)
    ap.add_argument("--tag", default="default", help="results file suffix and docs section")
    ap.add_argument("--note", default="", help="a sentence on how the run was made, for the docs")
    ap.add_argument("--resume", action="store_true", help="keep the cases already in the results file")
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    path = RESULTS / f"bench_convergence_{args.tag}.json"
    if args.render_only and args.note:
        ap.error("--note describes a measurement: give it with the run, not with --render-only")
    if args.shapes and path.exists() and not (args.resume or args.render_only):
        ap.error(f"--shapes would replace {path.name} with a subset: give a new --tag, or --resume")
    if not args.render_only:
        measure(args, path)
    stored = load(path)
    body = render(stored)
    print(body)
    if not args.no_write:
        write_section(f"bench_convergence_{args.tag}",
                      f"## Convergence matrix ({args.tag}; benchmarks/bench_convergence.py)\n\n"
                      + runs_text(stored.runs_of()) + body)


def measure(args, path) -> None:
    """Run the cases not yet stored (all of them without ``--resume``), saving as it goes."""
    stored = load(path) if args.resume else Results()
    done = {_key(r) for r in stored.rows}
    todo = [c for c in cases(args) if _key({"case": c[0], "objective": c[2], "K": c[3],
                                           "encoding": c[4], "initial_guess": c[5],
                                           "setting": c[6]}) not in done]
    print(f"{len(todo)} cases to run", flush=True)
    rows = stored.rows
    for start in range(0, len(todo), args.n_jobs):  # saved as it goes: a long run can be cut
        rows += run_tasks(one_case, todo[start:start + args.n_jobs], args.n_jobs)
        print(json.dumps({k: v for k, v in rows[-1].items() if k != "reason"}), flush=True)
        save(path, rows, stored.runs, note=args.note)


def runs_text(runs: list) -> str:
    """Each run's command and note, as they were recorded."""
    return "".join(f"`{run['command']}`\n\n" + (f"{run['note']}\n\n" if run.get("note") else "")
                   for run in runs)


def _key(row: dict) -> tuple:
    return (row["case"], row["objective"], row["K"], row["encoding"],
            row.get("initial_guess", "algorithm1"), row.get("setting", ""))

if __name__ == "__main__":
    main()
