"""seds-casadi verify."""

import json

from seds_casadi.app.cli import main


def test_verify_refuses_the_counterexample_with_exit_1(tmp_path, capsys):
    from seds_casadi.model.zoo import counterexample

    counterexample().save(tmp_path / "ce.json")
    out = tmp_path / "v"
    assert main(["verify", str(tmp_path / "ce.json"), "--out", str(out)]) == 1
    report = json.loads((out / "verify.json").read_text())
    assert report["certified"] is False
    assert "not certified" in capsys.readouterr().out


def test_verify_certifies_a_stable_model_with_exit_0(tmp_path):
    from seds_casadi.model.zoo import random_certified

    random_certified(3, 2, seed=0).save(tmp_path / "m.json")
    assert main(["verify", str(tmp_path / "m.json"), "--out", str(tmp_path / "v")]) == 0
    assert json.loads((tmp_path / "v" / "verify.json").read_text())["certified"] is True


def test_verify_data_dimension_mismatch_exits_3(tmp_path, capsys):
    from seds_casadi.model.zoo import random_certified

    random_certified(2, 3, seed=0).save(tmp_path / "m.json")
    assert main(["verify", str(tmp_path / "m.json"), "--data", "lasa:Angle",
                 "--out", str(tmp_path / "v")]) == 3
    assert "expected demos with 3 dimensions" in capsys.readouterr().err
    assert not (tmp_path / "v").exists()
