"""seds-casadi simulate: rollouts of a model file as CSV, JSON and a figure."""

import json

import numpy as np
import pytest

from seds_casadi.app.cli import main
from seds_casadi.model.zoo import random_certified


@pytest.fixture(scope="module")
def model():
    return random_certified(3, 2, seed=1)


def test_simulate_command(tmp_path, model, capsys):
    model_path = tmp_path / "m.json"
    model.save(model_path)
    (tmp_path / "path.csv").write_text("t,x1,x2\n0,0,0\n2,1,1\n")
    out = tmp_path / "sim"
    code = main(["--quiet", "simulate", str(model_path), "--start", "4", "3", "--start", "-3", "2",
                 "--push", "1.5:1,-1", "--target-path", str(tmp_path / "path.csv"), "--max-speed",
                 "5", "--out", str(out)])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["rollouts.csv", "rollouts.png",
                                                    "simulate.json"]
    record = json.loads((out / "simulate.json").read_text())
    assert record["n_converged"] == 2 and record["settings"]["settle_time"] == 2.0
    for row in record["rollouts"]:
        assert np.allclose(row["final_target"], [1.0, 1.0])
        assert row["final_distance"] <= record["settings"]["tol"] * (1 + 1e-9)
    header = (out / "rollouts.csv").read_text().splitlines()[0]
    assert header == "rollout,t,x1,x2,target1,target2"
    assert "2 of 2 rollouts converged" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["--start", "1", "2", "3"], "--start #1: expected 2"),
    (["--start", "1", "2", "--push", "1:2"], "--push"),
    (["--start", "1", "2", "--target-path", "missing.csv"], "cannot read"),
    ([], "at least one start"),
    (["--start", "1", "2", "--max-speed", "-1"], "max-speed"),
])
def test_simulate_command_bad_input(tmp_path, model, capsys, args, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    model.save(tmp_path / "m.json")
    code = main(["simulate", "m.json", *args, "--out", "sim"])
    assert code == 3
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "sim").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]
