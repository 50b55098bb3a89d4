"""Unit invariance: the same LASA demos in four unit systems give the same model.

For each shape (protocol P1) the demos are rescaled (``Demos.rescaled``) into mm/s, m/s,
micrometres per hour and km/ms and fitted with the estimator's defaults for ``K`` chosen by BIC
over ``k_range``; the table gives the chosen ``K``, eq. 23 and its largest difference from the
mm/s fit, and the verdict.

Usage: python benchmarks/bench_units.py [--shapes Angle Sine CShape] [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import warnings

from _common import DOC, header, table, write_section
from _results import RESULTS, load, save
from seds_casadi import SEDS
from seds_casadi.data.lasa import load_lasa, protocol_p1
from seds_casadi.verification.measures import eq23

PATH = RESULTS / "bench_units.json"
UNITS = {"mm/s": (1.0, 1.0), "m/s": (1e-3, 1.0), "um/h": (1e3, 1 / 3600), "km/ms": (1e-6, 1e3)}
"""From the data's mm and s: the length and time factors."""
K_RANGE = (1, 8)


def measure(shapes) -> list[dict]:
    rows = []
    for name in shapes:
        base = protocol_p1(load_lasa(name))
        for unit, (length, time) in UNITS.items():
            demos = base.rescaled(length, time)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                est = SEDS(n_components="bic", k_range=K_RANGE, lyapunov="identity",
                           require_certified=False).fit(demos)
            rows.append({"name": name, "unit": unit, "K": int(est.n_components_),
                         "eq23": eq23(demos.Xd, est.predict(demos.X)),
                         "margin": float(est.solve_result_.margin),
                         "certified": bool(est.verification_.certified)})
            print(f"{name} {unit}: K={rows[-1]['K']} eq23 {rows[-1]['eq23']:.6f}", flush=True)
    return rows


def render(stored) -> str:
    body = []
    for row in stored.rows:
        ref = next(r for r in stored.rows if r["name"] == row["name"] and r["unit"] == "mm/s")
        body.append([row["name"], row["unit"], row["K"], f"{row['eq23']:.6f}",
                     f"{abs(row['eq23'] - ref['eq23']):.1e}", f"{row['margin']:.3g}",
                     "yes" if row["certified"] else "no"])
    worst = max(float(b[4]) for b in body) if body else float("nan")
    return "\n".join([
        "## Unit invariance (`benchmarks/bench_units.py`)", "", header(stored.runs_of()), "",
        f"LASA, protocol P1, `SEDS(n_components=\"bic\", k_range={K_RANGE}, lyapunov=\"identity\")` "
        "with the default "
        "(relative) margin; the demos rescaled into each unit system. Largest |eq. 23 - eq. 23 "
        f"in mm/s|: {worst:.1e}.", "",
        table(["shape", "units", "K (BIC)", "eq. 23", "|diff| to mm/s", "margin (1/time)",
               "certified"], body)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", nargs="+", default=["Angle", "Sine", "CShape"])
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    if not args.render_only:
        save(PATH, measure(args.shapes))
    text = render(load(PATH))
    print(text)
    if not args.no_write:
        write_section("bench_units", text)
        print(f"wrote section into {DOC}")


if __name__ == "__main__":
    main()
