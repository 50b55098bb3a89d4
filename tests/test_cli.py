import json
import subprocess
import sys

import pytest

from seds_casadi.cli import main
from tests.test_problem_file import GOOD, write


def test_bad_problem_file_exits_3_with_one_line_and_writes_nothing(tmp_path, capsys):
    path = write(tmp_path, GOOD.replace("n_components", "n_compnents"))
    out = tmp_path / "run"
    code = main(["solve", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3
    assert err[-1].startswith("seds-casadi: error:") and "did you mean 'n_components'" in err[-1]
    assert "Traceback" not in "\n".join(err)
    assert not out.exists()


@pytest.mark.parametrize("argv", [[], ["solve"], ["nonsense"]])
def test_usage_errors_exit_3(argv):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 3


def test_malformed_model_file_exits_3(tmp_path, capsys):
    path = tmp_path / "m.json"
    path.write_text(json.dumps({"format": "seds-casadi/model@1", "dim": 2}))
    assert main(["verify", str(path), "--out", str(tmp_path / "v")]) == 3
    assert "missing field" in capsys.readouterr().err


def test_solve_em_writes_run_folder(tmp_path):
    problem = write(tmp_path, GOOD)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "seds_casadi.cli", "solve", str(problem),
                           "--out", str(out)], capture_output=True, text=True, timeout=300)
    # unconstrained GMR is rarely certified: 1 (not certified) or 0, never a crash
    assert proc.returncode in (0, 1), proc.stderr
    assert "Traceback" not in proc.stderr
    for name in ("model.json", "solve.json", "verify.json", "report.md", "report.html"):
        assert (out / name).is_file(), name
    solve = json.loads((out / "solve.json").read_text())
    assert solve["objective"] == "em" and solve["n_components"] == 3
    assert solve["versions"]["casadi"]
    verify = json.loads((out / "verify.json").read_text())
    model = json.loads((out / "model.json").read_text())
    assert model["meta"]["verification"] == solve["verification"]
    assert (proc.returncode == 0) == bool(verify["certified"])


def test_verify_refuses_the_counterexample_with_exit_1(tmp_path, capsys):
    from seds_casadi.zoo import counterexample

    counterexample().save(tmp_path / "ce.json")
    out = tmp_path / "v"
    assert main(["verify", str(tmp_path / "ce.json"), "--out", str(out)]) == 1
    report = json.loads((out / "verify.json").read_text())
    assert report["certified"] is False
    assert "not certified" in capsys.readouterr().out


def test_verify_certifies_a_stable_model_with_exit_0(tmp_path):
    from seds_casadi.zoo import random_certified

    random_certified(3, 2, seed=0).save(tmp_path / "m.json")
    assert main(["verify", str(tmp_path / "m.json"), "--out", str(tmp_path / "v")]) == 0
    assert json.loads((tmp_path / "v" / "verify.json").read_text())["certified"] is True


def test_verify_data_dimension_mismatch_exits_3(tmp_path, capsys):
    from seds_casadi.zoo import random_certified

    random_certified(2, 3, seed=0).save(tmp_path / "m.json")
    assert main(["verify", str(tmp_path / "m.json"), "--data", "lasa:Angle",
                 "--out", str(tmp_path / "v")]) == 3
    assert "expected demos with 3 dimensions" in capsys.readouterr().err
    assert not (tmp_path / "v").exists()
