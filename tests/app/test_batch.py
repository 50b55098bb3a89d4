"""``seds-casadi batch``: local worker processes and a Dask LocalCluster, failures in the table."""

import csv
import json
from pathlib import Path

import pytest

from seds_casadi.app import batch
from seds_casadi.app.cli import main
from seds_casadi.data.lasa import lasa_names
from seds_casadi.io.problem_file import parse_problem
from tests.io.test_problem_file import GOOD, write

LASA_PROBLEMS = Path(__file__).resolve().parents[2] / "problems" / "lasa"
BAD = GOOD.replace('shape = "Sine"', 'shape = "Nope"')


def _problems(tmp_path) -> list[str]:
    return [str(write(tmp_path, GOOD, "sine.toml")), str(write(tmp_path, BAD, "bad.toml"))]


def _check_batch_folder(out: Path, expected: dict) -> list:
    """The summary agrees with batch.json and every run folder; returns the csv rows."""
    with (out / "summary.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["run"] for r in rows] == list(expected)  # in the order given
    data = json.loads((out / "batch.json").read_text())
    assert data["exit_code"] == max(expected.values())
    for row, record in zip(rows, data["rows"], strict=True):
        assert int(row["exit_code"]) == record["exit_code"] == expected[row["run"]]
        solve = json.loads((out / row["run"] / "solve.json").read_text())
        assert solve["exit_code"] == record["exit_code"]
        assert solve["error"] == record["error"]
        if record["error"] is None:
            assert row["verdict"] in ("certified", "not certified") and float(row["eq23"]) > 0
            assert (out / row["run"] / "model.json").is_file()
        else:
            assert row["error"] == f"{record['error']['stage']}: {record['error']['message']}"
    md = (out / "summary.md").read_text()
    assert all(f"| {run} |" in md for run in expected)
    return rows


def test_local_processes_run_every_problem_and_report_failures(tmp_path, monkeypatch):
    monkeypatch.setattr(batch, "available_cores", lambda: 1)
    lines = []
    result = batch.run_batch(_problems(tmp_path), tmp_path / "out", jobs=8, log=lines.append)
    assert "note: --jobs 8 is more than the 1 cores; using 1" in lines
    assert result["exit_code"] == 3
    rows = _check_batch_folder(tmp_path / "out", {"sine": result["rows"][0]["exit_code"], "bad": 3})
    assert rows[0]["exit_code"] in ("0", "1") and rows[0]["status"] == "optimal"
    bad = json.loads((tmp_path / "out" / "bad" / "solve.json").read_text())["error"]
    assert bad["code"] == 3 and bad["stage"] == "input" and "did you mean 'NShape'" in bad["message"]
    assert json.loads((tmp_path / "out" / "batch.json").read_text())["engine"] == {"local_processes": 1}


def test_dask_local_cluster_runs_the_batch(tmp_path, monkeypatch, capsys):
    from distributed import LocalCluster

    from seds_casadi.app import pipeline

    fit = pipeline.fit_em_problem

    def crashes_on_worm(spec, demos, log, **options):
        if spec["data"]["shape"] == "Worm":
            raise ZeroDivisionError("a bug")
        return fit(spec, demos, log, **options)

    monkeypatch.setattr(pipeline, "fit_em_problem", crashes_on_worm)  # threads share the patch
    problems = [*_problems(tmp_path), str(write(tmp_path, GOOD.replace("Sine", "Worm"), "worm.toml"))]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster:
        code = main(["batch", *problems, "--out", str(tmp_path / "out"),
                     "--scheduler", cluster.scheduler_address])
    assert code == 4
    err = capsys.readouterr().err
    assert "on the Dask cluster at inproc://" in err and "Traceback" not in err
    with (tmp_path / "out" / "summary.csv").open() as fh:
        rows = {r["run"]: r for r in csv.DictReader(fh)}
    expected = {"sine": int(rows["sine"]["exit_code"]), "bad": 3, "worm": 4}
    assert expected["sine"] in (0, 1)
    _check_batch_folder(tmp_path / "out", expected)
    worm = json.loads((tmp_path / "out" / "worm" / "solve.json").read_text())["error"]
    assert worm["stage"] == "solve" and worm["type"] == "ZeroDivisionError"
    assert worm["message"].endswith("traceback written to worm/error.log")
    assert "ZeroDivisionError: a bug" in (tmp_path / "out" / "worm" / "error.log").read_text()


def test_batch_folder_rules(tmp_path, capsys):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "solve.json").write_text("{}")  # a solve run folder is not a batch folder
    assert main(["batch", str(write(tmp_path, BAD)), "--out", str(tmp_path / "run"), "--force"]) == 3
    assert "holds no batch.json" in capsys.readouterr().err
    assert batch.run_names(["a/x.toml", "b/x.toml", "x.toml", "y.toml"]) == ["x", "x-2", "x-3", "y"]
    assert batch.batch_exit_code([{"exit_code": 0}, {"exit_code": 1}, {"exit_code": 0}]) == 1
    assert batch.batch_exit_code([{"exit_code": 0}]) == 0


def test_one_problem_file_per_lasa_shape():
    files = sorted(LASA_PROBLEMS.glob("*.toml"))
    assert [f.stem for f in files] == lasa_names()
    for path in files:
        spec = parse_problem(path)
        assert spec["data"]["shape"] == path.stem
        assert spec["objective"]["kind"] == "likelihood" and spec["model"]["n_components"] == 6
        assert spec["data.preprocess"]["subsample"] == 10 and spec["data.preprocess"]["trim_speed"] == 1.0


@pytest.mark.slow
def test_batch_reruns_lasa_shapes_from_the_shipped_problem_files(tmp_path):
    problems = [str(LASA_PROBLEMS / "Angle.toml"), str(LASA_PROBLEMS / "Sine.toml")]
    assert main(["batch", *problems, "--out", str(tmp_path / "lasa"), "--jobs", "2"]) == 0
    rows = _check_batch_folder(tmp_path / "lasa", {"Angle": 0, "Sine": 0})
    assert all(r["verdict"] == "certified" for r in rows)


def test_scheduler_without_the_dask_extra_is_one_line_and_writes_nothing(tmp_path, monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "distributed", None)  # as if the dask extra were not installed
    problem = write(tmp_path, GOOD, "sine.toml")
    code = main(["batch", str(problem), "--out", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:1"])
    assert code == 3
    assert capsys.readouterr().err.strip().splitlines() == [
        "seds-casadi: error: batch --scheduler (a Dask cluster) needs the optional dependency "
        "'distributed': pip install 'seds_casadi[dask]'"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sine.toml"]
