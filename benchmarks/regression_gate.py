"""CI regression gate: the shipped Angle and Sine problem files against stored references.

Each problem file is solved by ``seds-casadi solve`` (``app.pipeline.run_problem``) into a
temporary folder.  The gate fails when

- the pooled eq. 23 on the training demos is worse than the reference by more than
  ``EQ23_SLACK``, or
- the status is not "optimal", except for a case whose reference records a known non-optimal
  status: then the status must be exactly that one, so that a change either way (say, the case
  starting to converge) is reported and the reference refreshed.

Usage: python benchmarks/regression_gate.py [--update]   (``--update`` rewrites the references
from this run; review the diff before committing it)
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

from _common import ROOT
from seds_casadi.app.pipeline import run_problem

REFERENCE = ROOT / "benchmarks" / "results" / "regression_reference.json"
PROBLEMS = ("problems/lasa_angle.toml", "problems/lasa_sine_mse.toml")
EQ23_SLACK = 0.01


def run(problem: str) -> dict:
    with tempfile.TemporaryDirectory(prefix="seds-gate-") as tmp:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = run_problem(ROOT / problem, Path(tmp) / "run")
        return {"status": out["status"], "eq23": float(out["accuracy"]["all"]["eq23"]),
                "certified": bool(out["certified"]), "wall_s": time.perf_counter() - t0}


def judge(problem: str, got: dict, ref: dict) -> list[str]:
    """The gate's failures for one problem (pure: tested without a solver)."""
    failures = []
    known = ref.get("known_status")
    if known is None and got["status"] != "optimal":
        failures.append(f"{problem}: status {got['status']!r}, expected 'optimal'")
    if known is not None and got["status"] != known:
        failures.append(f"{problem}: status {got['status']!r}, the reference records the known "
                        f"status {known!r} ({ref.get('known_issue', '')}): refresh the reference")
    if got["eq23"] > ref["eq23"] + EQ23_SLACK:
        failures.append(f"{problem}: eq. 23 {got['eq23']:.4f} is worse than the reference "
                        f"{ref['eq23']:.4f} by more than {EQ23_SLACK}")
    if not got["certified"]:
        failures.append(f"{problem}: the model is not certified")
    return failures


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--update", action="store_true")
    args = ap.parse_args()
    refs = json.loads(REFERENCE.read_text()) if REFERENCE.exists() else {}
    failures = []
    for problem in PROBLEMS:
        got = run(problem)
        print(f"{problem}: status {got['status']}, eq. 23 {got['eq23']:.4f}, certified "
              f"{got['certified']}, {got['wall_s']:.1f} s", flush=True)
        if args.update:
            entry = {"eq23": got["eq23"]}
            if got["status"] != "optimal":
                entry.update(known_status=got["status"],
                             known_issue=refs.get(problem, {}).get("known_issue", "TODO"))
            refs[problem] = entry
        elif problem not in refs:
            failures.append(f"{problem}: no reference in {REFERENCE.name}")
        else:
            failures += judge(problem, got, refs[problem])
    if args.update:
        REFERENCE.write_text(json.dumps(refs, indent=1) + "\n")
        print(f"wrote {REFERENCE}")
    for line in failures:
        print("FAIL " + line, file=sys.stderr)
    print("regression gate: " + ("FAILED" if failures else "passed"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
