"""seds-casadi simulate --obstacles: the obstacles in simulate.json, per rollout the smallest
Gamma and whether it reached the target, and the refusals (exit 3, one line, nothing written)."""

import json

import numpy as np
import pytest

from seds_casadi.app.cli import main
from seds_casadi.model.zoo import random_certified
from seds_casadi.simulate.obstacles import Obstacle, min_gamma

OBSTACLE = """[[obstacle]]
center = [2.0, 0.3]
axes = [0.5, 0.8]
angle = 0.6
safety = 1.2
"""


@pytest.fixture
def files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    random_certified(3, 2, seed=1, attractor=[0.0, 0.0]).save(tmp_path / "m.json")
    (tmp_path / "obstacles.toml").write_text(OBSTACLE)
    return tmp_path


def test_simulate_with_obstacles(files, capsys):
    code = main(["--quiet", "simulate", "m.json", "--start", "4", "0.5", "--start", "4", "1",
                 "--obstacles", "obstacles.toml", "--out", "sim"])
    assert code == 0
    assert sorted(p.name for p in (files / "sim").iterdir()) == ["rollouts.csv", "rollouts.png",
                                                                "simulate.json"]
    record = json.loads((files / "sim" / "simulate.json").read_text())
    assert record["obstacles_file"] == "obstacles.toml"
    (ob,) = record["obstacles"]
    assert ob["center"] == [2.0, 0.3] and ob["safety"] == 1.2 and ob["velocity"] == [0.0, 0.0]
    for row in record["rollouts"]:
        assert row["reached_target"] is True and row["converged"] is True
        assert 1.0 < row["min_gamma"] < 1.5  # it passed close by, not through
    header = (files / "sim" / "rollouts.csv").read_text().splitlines()[0]
    assert header == "rollout,t,x1,x2,target1,target2"
    assert "smallest Gamma 1.1" in capsys.readouterr().out


@pytest.mark.parametrize("args, text, message", [
    (["--start", "2", "0.3"], OBSTACLE, "start [2.0, 0.3]: expected outside obstacle #1"),
    (["--start", "4", "1"], OBSTACLE.replace("[2.0, 0.3]", "[0.1, 0.1]"),
     "the target [0.0, 0.0]: expected outside obstacle #1"),
    (["--start", "4", "1"], OBSTACLE.replace("safety", "safty"), "[[obstacle]] #1: unknown key "
                                                                  "'safty' (did you mean 'safety'?)"),
    (["--start", "4", "1"], OBSTACLE.replace("[0.5, 0.8]", "[0.5, 0.8, 1]"),
     "[[obstacle]] #1: axes: expected 2 numbers > 0, got [0.5, 0.8, 1]"),
    (["--start", "4", "1", "--target-path", "path.csv"], OBSTACLE,
     "expected a fixed target with obstacles"),
])
def test_simulate_with_obstacles_bad_input(files, capsys, args, text, message):
    (files / "obstacles.toml").write_text(text)
    (files / "path.csv").write_text("t,x1,x2\n0,0,0\n2,1,1\n")
    code = main(["simulate", "m.json", *args, "--obstacles", "obstacles.toml", "--out", "sim"])
    assert code == 3
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (files / "sim").exists()


def test_simulate_with_a_moving_obstacle(files):
    (files / "obstacles.toml").write_text("[[obstacle]]\ncenter = [2.0, 3.0]\naxes = [0.6, 0.6]\n"
                                          "velocity = [0.0, -1.5]\n")
    assert main(["--quiet", "simulate", "m.json", "--start", "4", "0.5", "--obstacles",
                 "obstacles.toml", "--out", "sim"]) == 0
    record = json.loads((files / "sim" / "simulate.json").read_text())
    assert record["obstacles"][0]["velocity"] == [0.0, -1.5]
    (row,) = record["rollouts"]
    assert row["reached_target"] and row["min_gamma"] > 1
    data = np.loadtxt(files / "sim" / "rollouts.csv", delimiter=",", skiprows=1)
    t, path = data[:, 1], data[:, 2:4]
    moving = Obstacle([2.0, 3.0], [0.6, 0.6], velocity=[0.0, -1.5])
    assert row["min_gamma"] == pytest.approx(min_gamma(path, [moving], t), rel=1e-12)
    assert row["min_gamma"] != pytest.approx(min_gamma(path, [Obstacle([2.0, 3.0], [0.6, 0.6])]))
