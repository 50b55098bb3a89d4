"""Where the user waits: whole ``seds-casadi`` processes, timed from outside.

Each command runs as a new process (``benchmarks/_wall_probe.py``, the console entry plus a
record of its stages), in turn with the yardstick ``python -c "import casadi, numpy,
scipy.linalg"``: the ratio to the yardstick is taken pair by pair, so it holds on a shared,
drifting machine.  Each process is split into start-up and import (interpreter and
``seds_casadi.app.cli``), data, EM, start (the feasible initial guess), build, solve, the rest of
the fit (the metric search, the certificates of the starts), verification (with the accuracy
table), report and the rest, from ``solve.json``'s stage timings (``seds_casadi.core.timing``).
A second table gives the import time of each command: a new interpreter importing the entry and
the libraries the command loaded.

``--baseline DIR`` runs the same command lines with ``PYTHONPATH=DIR`` (an earlier tree, e.g.
``git archive COMMIT | tar -x -C DIR``) in the same turns: the before/after ratio per command.

Usage: python benchmarks/bench_wall.py [--repeats 5] [--baseline DIR] [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import ROOT, header, table, write_section
from _results import RESULTS, load, save

PATH = RESULTS / "bench_wall.json"
PROBE = ROOT / "benchmarks" / "_wall_probe.py"
YARDSTICK = [sys.executable, "-c", "import casadi, numpy, scipy.linalg"]
FIRST = "problems/lasa_angle_default.toml"
STAGES = ("data", "em", "start", "build", "solve", "fit_other", "verify", "report", "other")


def command_lines(model: Path) -> dict[str, list[str]]:
    """Each measured command, by name, with ``{out}`` for a new output folder."""
    return {
        "solve (README's first command)": ["solve", FIRST, "--out", "{out}"],
        "solve --no-report": ["solve", FIRST, "--out", "{out}", "--no-report"],
        "verify --data lasa:Angle": ["verify", str(model), "--data", "lasa:Angle", "--out", "{out}"],
        "simulate --start -30 20": ["simulate", str(model), "--start", "-30", "20", "--out", "{out}"],
        "export --format c": ["export", str(model), "--format", "c", "--out", "{out}"],
        "--help": ["--help"],
        "--version": ["--version"],
    }


def _env(tree: Path) -> dict:
    return dict(os.environ, PYTHONPATH=str(tree))


def run_probe(argv: list[str], tree: Path, tmp: Path) -> dict:
    """One process of ``argv`` in ``tree``: its wall time and the probe's record."""
    out = Path(tempfile.mkdtemp(dir=tmp))
    shutil.rmtree(out)
    record_file = tmp / "probe.json"
    argv = [a.replace("{out}", str(out)) for a in argv]
    env = dict(_env(tree), WALL_PROBE_OUT=str(record_file))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, str(PROBE), "--quiet", *argv], cwd=ROOT, env=env,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"{argv}: exit {proc.returncode}\n{proc.stderr}")
    record = json.loads(record_file.read_text())
    record["wall_s"] = wall
    return record


def wall_of(argv: list[str], env=None) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, check=True)
    return time.perf_counter() - t0


def split(record: dict) -> dict[str, float]:
    """The process's seconds by :data:`STAGES`, plus ``startup_import``."""
    s = record["stages"]
    fit_parts = sum(s.get(k, 0.0) for k in ("em", "start", "build", "solve"))
    parts = {"startup_import": record["wall_s"] - record["run_s"]}
    parts.update({k: s.get(k, 0.0) for k in ("data", "em", "start", "build", "solve")})
    parts["fit_other"] = max(s.get("fit", fit_parts) - fit_parts, 0.0)
    parts["verify"] = s.get("verify", 0.0) + s.get("accuracy", 0.0)
    parts["report"] = s.get("report", 0.0)
    parts["other"] = record["run_s"] - sum(parts[k] for k in STAGES[:-1])
    return parts


def measure(repeats: int, baseline: Path | None) -> list[dict]:
    """Every command ``repeats`` times, each turn with the yardstick (and the baseline)."""
    tmp = Path(tempfile.mkdtemp(prefix="bench-wall-"))
    try:
        model_dir = tmp / "model"
        run_probe(["solve", FIRST, "--out", str(model_dir)], ROOT, tmp)
        lines = command_lines(model_dir / "model.json")
        runs = {name: [] for name in lines}
        for turn in range(repeats):
            for name, argv in lines.items():
                yard = wall_of(YARDSTICK)
                rec = run_probe(argv, ROOT, tmp)
                rec["yardstick_s"] = yard
                if baseline is not None and "--no-report" not in argv:
                    rec["baseline_s"] = run_probe(argv, baseline, tmp)["wall_s"]
                runs[name].append(rec)
                print(f"turn {turn + 1}/{repeats} {name}: {rec['wall_s']:.2f} s "
                      f"(yardstick {yard:.2f} s)", flush=True)
        return [_row(name, recs, import_time(recs[-1]["loaded"], repeats))
                for name, recs in runs.items()]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def import_time(loaded: list[str], repeats: int) -> float:
    """Median wall time of a new interpreter importing the entry and ``loaded``."""
    mods = ["seds_casadi.app.cli", *("sklearn.mixture" if m == "sklearn" else
                                     "matplotlib.backends.backend_agg" if m == "matplotlib" else m
                                     for m in loaded)]
    argv = [sys.executable, "-c", "import " + ", ".join(mods)]
    return statistics.median(wall_of(argv, _env(ROOT)) for _ in range(repeats))


def _row(name: str, recs: list[dict], imports_s: float) -> dict:
    parts = [split(r) for r in recs]
    row = {"command": name, "n": len(recs),
           "wall_s": statistics.median(r["wall_s"] for r in recs),
           "yardstick_s": statistics.median(r["yardstick_s"] for r in recs),
           "ratio": statistics.median(r["wall_s"] / r["yardstick_s"] for r in recs),
           "parts": {k: statistics.median(p[k] for p in parts) for k in parts[0]},
           "loaded": recs[-1]["loaded"], "imports_s": imports_s}
    if all("baseline_s" in r for r in recs):
        row["baseline_s"] = statistics.median(r["baseline_s"] for r in recs)
        row["vs_baseline"] = statistics.median(r["wall_s"] / r["baseline_s"] for r in recs)
    return row


def render(rows: list[dict], runs: list[dict], baseline: str | None) -> str:
    cols = ["command", "wall s", "x yardstick", "start-up + import", "data", "EM", "start",
            "build", "solve", "fit, rest", "verification", "report", "rest"]
    has_base = any("vs_baseline" in r for r in rows)
    if has_base:
        cols += ["before s", "after / before"]
    body = []
    for r in rows:
        p = r["parts"]
        cells = [r["command"], r["wall_s"], f"{r['ratio']:.1f}", p["startup_import"],
                 *(p[k] for k in STAGES)]
        if has_base:
            cells += [r.get("baseline_s", "-"), f"{r['vs_baseline']:.2f}" if "vs_baseline" in r
                      else "-"]
        body.append(cells)
    yard = statistics.median(r["yardstick_s"] for r in rows)
    imports = table(["command", "libraries it loads", "import s", "x yardstick"],
                    [[r["command"], ", ".join(r["loaded"]) or "-", r["imports_s"],
                      f"{r['imports_s'] / yard:.1f}"] for r in rows])
    before = f" Before: the tree at {baseline}, in the same turns." if baseline else ""
    return "\n\n".join([
        "## Wall time of whole commands (bench_wall.py)",
        header(runs),
        f"Each command is a new process, timed from outside, median of {rows[0]['n']} turns; "
        "each turn also runs the yardstick `python -c \"import casadi, numpy, scipy.linalg\"` "
        f"(median {yard:.2f} s) and `x yardstick` is the median of the per-turn ratios. Seconds "
        "by stage are the process's own records (`solve.json`'s `stage_s`), medians; "
        "`fit, rest` is the learned metric's search and the starts' certificates, `rest` "
        "writing the run folder and what no stage names." + before,
        table(cols, body),
        "Import time of each command: a new interpreter importing the entry and the libraries "
        "the command had loaded at its end (the rest load inside the stage that uses them).",
        imports])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline", type=Path, help="an earlier tree, run in the same turns")
    ap.add_argument("--baseline-label", help="how the tables name it (default: the folder)")
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--note", default="")
    args = ap.parse_args()
    if not args.render_only:
        rows = measure(args.repeats, args.baseline)
        for row in rows:
            row["baseline"] = (args.baseline_label or str(args.baseline)) if args.baseline else None
        save(PATH, rows, note=args.note)
    stored = load(PATH)
    text = render(stored.rows, stored.runs_of(), stored.rows[0].get("baseline"))
    print(text)
    if not args.no_write:
        write_section("wall", text)


if __name__ == "__main__":
    main()
