"""``seds-casadi import | export | repair``: outputs, exit codes, bad input."""

import json

import numpy as np
import pytest
import scipy.io

from seds_casadi.app.cli import main
from seds_casadi.data.lasa import load_lasa, protocol_p1
from seds_casadi.fit.initial import fit_em, stabilize
from seds_casadi.io.interchange import read_mat, read_yaml, to_library_arrays
from seds_casadi.model.gmm import GMM
from seds_casadi.model.zoo import random_certified
from tests.tolerances import TOL_EXACT
from tests.verification.test_repair import violate


def one_error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("seds-casadi: error:"), err
    assert "Traceback" not in err[0]
    return err[0]


def library_values(seed=0):
    priors, mu, sigma = to_library_arrays(random_certified(3, 2, seed=seed))
    return {"Priors": priors, "Mu": mu.copy(), "Sigma": sigma.copy()}


def test_import_writes_a_model_and_states_the_certificate(tmp_path, capsys):
    scipy.io.savemat(tmp_path / "lib.mat", library_values())
    out = tmp_path / "m.json"
    assert main(["import", str(tmp_path / "lib.mat"), "--out", str(out), "--target", "1", "-2"]) == 0
    model = GMM.load(out)
    np.testing.assert_array_equal(model.attractor, [1.0, -2.0])
    assert "Theorem 1 certificate (margin 0): certified" in capsys.readouterr().out


@pytest.mark.parametrize("values,match", [
    ({"Mu": np.zeros((3, 3))}, "variable 'Mu': expected shape"),
    ({"Sigma": None}, "missing 'Sigma'"),
    ({"Priors": np.array([[np.nan, 0.5, 0.5]])}, "variable 'Priors': expected finite numbers"),
    ({"Priors": None, "Mu": None, "Sigma": None, "demos": np.ones(3)}, "the file holds 'demos'"),
], ids=["wrong shape", "missing field", "NaN", "other variables"])
def test_bad_mat_files_exit_3_with_one_line_and_write_nothing(tmp_path, capsys, values, match):
    data = library_values()
    data.update(values)
    scipy.io.savemat(tmp_path / "bad.mat", {k: v for k, v in data.items() if v is not None})
    out = tmp_path / "sub" / "m.json"
    assert main(["import", str(tmp_path / "bad.mat"), "--out", str(out)]) == 3
    assert match in one_error_line(capsys)
    assert not (tmp_path / "sub").exists()


def test_bad_target_and_text_exit_3(tmp_path, capsys):
    scipy.io.savemat(tmp_path / "lib.mat", library_values())
    assert main(["import", str(tmp_path / "lib.mat"), "--out", str(tmp_path / "m.json"),
                 "--target", "1"]) == 3
    assert "--target: expected 2 finite numbers" in one_error_line(capsys)
    (tmp_path / "bad.txt").write_text("4 2\n0.5 0.5\n")
    assert main(["import", str(tmp_path / "bad.txt"), "--out", str(tmp_path / "m.json")]) == 3
    assert "expected 44 numbers" in one_error_line(capsys)
    assert not (tmp_path / "m.json").exists()


@pytest.mark.parametrize("fmt,files", [("matlab", ["arm.mat"]), ("text", ["arm.txt"]),
                                       ("yaml", ["arm.yaml"]),
                                       ("c", ["arm.c", "arm.h", "arm_avoid.c", "arm_avoid.h"]),
                                       ("casadi", ["arm.casadi", "arm_jac.casadi"])])
def test_export_writes_each_format(tmp_path, fmt, files):
    model = random_certified(2, 2, seed=1, attractor=[0.5, 0.5])
    model.save(tmp_path / "arm.json")
    out = tmp_path / "out"
    assert main(["export", str(tmp_path / "arm.json"), "--format", fmt, "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([*files, "export.json"])
    manifest = json.loads((out / "export.json").read_text())
    assert manifest["export_format"] == fmt and manifest["files"] == sorted(files)
    if fmt in ("matlab", "yaml"):
        back = read_mat(out / files[0]) if fmt == "matlab" else read_yaml(out / files[0])
        np.testing.assert_allclose(back.means, model.means, rtol=TOL_EXACT, atol=TOL_EXACT)


def test_yaml_export_then_import_gives_the_same_model(tmp_path, capsys):
    model = GMM(*[getattr(random_certified(3, 2, seed=3), n) for n in ("priors", "means", "covariances")],
                attractor=[1.0, 2.0], meta={"name": "arm"}, metric=[[2.0, 0.1], [0.1, 1.0]])
    model.save(tmp_path / "arm.json")
    assert main(["export", str(tmp_path / "arm.json"), "--format", "yaml", "--out",
                 str(tmp_path / "ex")]) == 0
    assert main(["import", str(tmp_path / "ex" / "arm.yaml"), "--out", str(tmp_path / "back.json")]) == 0
    assert GMM.load(tmp_path / "back.json").to_dict() == model.to_dict()
    assert "Theorem 1 certificate" in capsys.readouterr().out


def test_export_of_a_bad_model_or_name_exits_3_and_writes_nothing(tmp_path, capsys):
    (tmp_path / "m.json").write_text(json.dumps({"format": "seds-casadi/model@1", "dim": 2}))
    out = tmp_path / "out"
    assert main(["export", str(tmp_path / "m.json"), "--format", "c", "--out", str(out)]) == 3
    assert "missing field" in one_error_line(capsys)
    random_certified(1, 2).save(tmp_path / "ok.json")
    assert main(["export", str(tmp_path / "ok.json"), "--format", "c", "--out", str(out),
                 "--name", "9lives"]) == 3
    assert "--name: expected a C identifier" in one_error_line(capsys)
    assert not out.exists()


def test_repair_with_lasa_data_writes_a_verified_run_folder(tmp_path, capsys):
    demos = protocol_p1(load_lasa("Angle"))
    base = stabilize(fit_em(demos.X, demos.Xd, 3, attractor=demos.target, random_state=0),
                     demos.target)
    violate(base, 1e-8, components=(1,)).save(tmp_path / "m.json")
    out = tmp_path / "run"
    assert main(["repair", str(tmp_path / "m.json"), "--data", "lasa:Angle", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["model.json", "repair.json", "report.html",
                                                     "report.md", "verify.json"]
    record = json.loads((out / "repair.json").read_text())
    assert record["within_bound"] and record["certified"]
    assert record["data"]["spec"] == "lasa:Angle"
    assert abs(record["data"]["eq23_after"] - record["data"]["eq23_before"]) < 1e-6
    assert json.loads((out / "verify.json").read_text())["certified"] is True
    assert "certified" in GMM.load(out / "model.json").meta["verification"]
    assert "eq. 23 on the data" in capsys.readouterr().out


def test_repair_beyond_the_bound_exits_1_without_a_model(tmp_path, capsys):
    violate(random_certified(2, 2, seed=2), 3.0).save(tmp_path / "m.json")
    out = tmp_path / "run"
    assert main(["repair", str(tmp_path / "m.json"), "--max-change", "0.01", "--out", str(out)]) == 1
    assert sorted(p.name for p in out.iterdir()) == ["repair.json"]
    assert json.loads((out / "repair.json").read_text())["within_bound"] is False
    assert "Not repairable within the bound" in capsys.readouterr().out
    assert main(["repair", str(tmp_path / "m.json"), "--margin", "-1", "--out",
                 str(tmp_path / "r2")]) == 3
    assert "--margin: expected a finite number >= 0" in one_error_line(capsys)
    assert not (tmp_path / "r2").exists()
