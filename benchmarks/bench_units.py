"""Unit invariance: the same LASA demos in four unit systems give the same model.

For each shape (protocol P1) the demos are rescaled (``Demos.rescaled``) into mm/s, m/s,
micrometres per hour and km/ms and fitted by each configuration: ``K`` by BIC with ``P = I``,
and ``SEDS()`` (the recommended configuration: ``K`` and ``P`` by validation, refined by
rollouts); the table gives the chosen ``K``, eq. 23 and its largest difference from the mm/s
fit, and the verdict.

Usage: python benchmarks/bench_units.py [--configs bic default] [--shapes Angle Sine CShape]
       [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import warnings

from _common import DOC, header, table, write_section
from _results import RESULTS, load, store
from seds_casadi import SEDS
from seds_casadi.data.lasa import load_lasa, protocol_p1
from seds_casadi.verification.measures import eq23

PATH = RESULTS / "bench_units.json"
UNITS = {"mm/s": (1.0, 1.0), "m/s": (1e-3, 1.0), "um/h": (1e3, 1 / 3600), "km/ms": (1e-6, 1e3)}
"""From the data's mm and s: the length and time factors."""
K_RANGE = (1, 8)
CONFIGS = {"bic": ("`SEDS(n_components=\"bic\", k_range=(1, 8), lyapunov=\"identity\")`",
                   {"n_components": "bic", "k_range": K_RANGE, "lyapunov": "identity"}),
           "default": ("`SEDS()`", {})}
"""Configurations by name: a label and the ``SEDS`` parameters."""


def measure(shapes, configs) -> list[dict]:
    rows = []
    for config in configs:
        for name in shapes:
            rows += [dict(config=config, **row) for row in _measure_shape(name, config)]
    return rows


def _measure_shape(name: str, config: str) -> list[dict]:
    rows = []
    base = protocol_p1(load_lasa(name))
    for unit, (length, time) in UNITS.items():
        demos = base.rescaled(length, time)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            est = SEDS(**CONFIGS[config][1], require_certified=False).fit(demos)
        rows.append({"name": name, "unit": unit, "K": int(est.n_components_),
                     "eq23": eq23(demos.Xd, est.predict(demos.X)),
                     "margin": float(est.solve_result_.margin),
                     "certified": bool(est.verification_.certified)})
        print(f"{config} {name} {unit}: K={rows[-1]['K']} eq23 {rows[-1]['eq23']:.6f}", flush=True)
    return rows


def render(stored) -> str:
    lines = ["## Unit invariance (`benchmarks/bench_units.py`)", "", header(stored.runs_of()), "",
             "LASA, protocol P1, with the default (relative) margin; the demos rescaled into each "
             "unit system."]
    for config, (label, _) in CONFIGS.items():
        rows = [r for r in stored.rows if r.get("config", "bic") == config]
        if rows:
            lines += ["", f"**{label}**", "", _config_table(rows)]
    return "\n".join(lines)


def _config_table(rows) -> str:
    body = []
    for row in rows:
        ref = next(r for r in rows if r["name"] == row["name"] and r["unit"] == "mm/s")
        body.append([row["name"], row["unit"], row["K"], f"{row['eq23']:.6f}",
                     f"{abs(row['eq23'] - ref['eq23']):.1e}", f"{row['margin']:.3g}",
                     "yes" if row["certified"] else "no"])
    worst = max(float(b[4]) for b in body)
    same_k = all(b[2] == next(r for r in rows if r["name"] == b[0] and r["unit"] == "mm/s")["K"]
                 for b in body)
    return "\n".join([f"Largest |eq. 23 - eq. 23 in mm/s|: {worst:.1e}; the same K in every unit "
                      f"system: {'yes' if same_k else 'no'}.", "",
                      table(["shape", "units", "K", "eq. 23", "|diff| to mm/s",
                             "margin (1/time)", "certified"], body)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", nargs="+", default=["Angle", "Sine", "CShape"])
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="", help="a sentence on how the run was made, kept with it")
    args = ap.parse_args()
    if not args.render_only:
        for row in measure(args.shapes, args.configs):  # other configurations' rows are kept
            store(PATH, {k: row[k] for k in ("config", "name", "unit")}, row, args.note)
    text = render(load(PATH))
    print(text)
    if not args.no_write:
        write_section("bench_units", text)
        print(f"wrote section into {DOC}")


if __name__ == "__main__":
    main()
