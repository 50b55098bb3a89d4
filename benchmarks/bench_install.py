"""Install time and size: `pip install .` into a fresh virtual environment, for two commits.

Each configuration is a commit of this repository (exported with `git archive`, so the working
tree does not matter) and a pip requirement on it (`.`, `.[dask]`, ...). It is installed once to
fill pip's cache, then `--repeats` times into a new venv each, timed; the table gives the median
time (wheels from pip's cache: this measures unpacking and installing, not downloading), the
size of the venv and of its site-packages, and the number of distributions installed besides
pip itself.

Usage: python benchmarks/bench_install.py [--before REF] [--after REF] [--repeats 2]
       [--render-only] [--no-write]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import tarfile
import tempfile
import time
from pathlib import Path

from _common import DOC, ROOT, header, table, write_section
from _results import RESULTS, load, save

PATH = RESULTS / "bench_install.json"
BEFORE = "00522e5"
"""The last commit with Dask's distributed scheduler among the core dependencies."""
CONFIGS = (("before", "."), ("after", "."), ("after", ".[dask]"), ("after", ".[rosbag]"))
BASE = {"pip", "setuptools", "wheel"}


def _export(ref: str, folder: Path) -> str:
    """The tree of ``ref`` in ``folder``; returns its short commit."""
    commit = subprocess.run(["git", "rev-parse", "--short", ref], cwd=ROOT, capture_output=True,
                            text=True, check=True).stdout.strip()
    archive = folder / "tree.tar"
    subprocess.run(["git", "archive", "--format=tar", "-o", str(archive), commit], cwd=ROOT, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(folder / "tree", filter="data")
    return commit


def _size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file() and not p.is_symlink())


def _install(tree: Path, requirement: str, venv: Path) -> tuple[float, dict]:
    """Time ``pip install`` into a fresh venv; returns the seconds and what it left."""
    subprocess.run(["python3", "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip"]
    target = str(tree) + requirement[1:]  # ".[dask]" -> "<exported tree>[dask]"
    t0 = time.perf_counter()
    subprocess.run([*pip, "install", "--quiet", "--disable-pip-version-check", target], check=True,
                   capture_output=True)
    seconds = time.perf_counter() - t0
    listed = subprocess.run([*pip, "list", "--format=json"], check=True, capture_output=True, text=True)
    names = sorted(d["name"].lower() for d in json.loads(listed.stdout)) if listed.stdout else []
    site = next((venv / "lib").glob("python*/site-packages"))
    return seconds, {"venv_mb": _size(venv) / 2**20, "site_packages_mb": _size(site) / 2**20,
                     "distributions": [n for n in names if n not in BASE]}


def measure(refs: dict, repeats: int) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-install-") as tmp:
        trees = {}
        for label, ref in refs.items():
            (Path(tmp) / label).mkdir()
            trees[label] = (_export(ref, Path(tmp) / label), Path(tmp) / label / "tree")
        for label, requirement in CONFIGS:
            commit, tree = trees[label]
            _install(tree, requirement, Path(tmp) / "warm")  # fills pip's cache (wheels built once)
            times, found = [], {}
            for i in range(repeats):
                seconds, found = _install(tree, requirement, Path(tmp) / f"venv{i}")
                times.append(seconds)
            for folder in [Path(tmp) / "warm", *(Path(tmp) / f"venv{i}" for i in range(repeats))]:
                subprocess.run(["rm", "-rf", str(folder)], check=True)
            rows.append({"label": label, "commit": commit, "requirement": requirement,
                         "seconds": statistics.median(times), "times": times, **found})
            print(f"{label} {commit} pip install {requirement}: {rows[-1]['seconds']:.1f} s, "
                  f"{found['venv_mb']:.0f} MB, {len(found['distributions'])} distributions", flush=True)
    return rows


def render(stored) -> str:
    rows = stored.rows
    body = [[f"{r['label']} ({r['commit']})", f"`pip install {r['requirement']}`", f"{r['seconds']:.1f}",
             f"{r['venv_mb']:.0f}", f"{r['site_packages_mb']:.0f}", len(r["distributions"])] for r in rows]
    core = {r["label"]: r for r in rows if r["requirement"] == "."}
    text = ["## Install time and size (`benchmarks/bench_install.py`)", "", header(stored.runs_of()), "",
            "A fresh virtual environment per install (`python3 -m venv`, its own pip), the wheels from "
            "pip's cache (filled by one unmeasured install of the same configuration): the time is "
            "unpacking and installing, not downloading. Median of the repeats; sizes of the whole "
            "venv and of its site-packages; distributions besides pip and setuptools. The times "
            "depend on the machine's load (the cores are shared): load average when the run "
            f"started {', '.join(str(run.get('load_average')) for run in stored.runs_of())}; "
            "compare them within one run.", "",
            table(["commit", "install", "time (s)", "venv (MB)", "site-packages (MB)", "distributions"],
                  body)]
    if {"before", "after"} <= set(core):
        gone = sorted(set(core["before"]["distributions"]) - set(core["after"]["distributions"]))
        saved = core["before"]["venv_mb"] - core["after"]["venv_mb"]
        text += ["", f"The core install no longer brings {len(gone)} distributions ({', '.join(gone)}): "
                 f"{saved:.0f} MB less, {core['before']['seconds'] - core['after']['seconds']:.1f} s "
                 "less to install."]
    return "\n".join(text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default=BEFORE, help=f"the commit measured as before (default {BEFORE})")
    ap.add_argument("--after", default="HEAD", help="the commit measured as after (default HEAD)")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--render-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    if not args.render_only:
        os.environ.pop("PYTHONPATH", None)  # each venv sees its own install only
        save(PATH, measure({"before": args.before, "after": args.after}, args.repeats))
    text = render(load(PATH))
    print(text)
    if not args.no_write:
        write_section("bench_install", text)
        print(f"wrote section into {DOC}")


if __name__ == "__main__":
    main()
