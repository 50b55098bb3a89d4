"""The model file: seds-casadi/model@1 and @2, every field checked."""

import dataclasses
import json

import numpy as np
import pytest

from seds_casadi.core.exceptions import ModelFileError
from seds_casadi.model.gmm import GMM
from tests.model.test_gmm import _scaled_model, _valid_dict, random_model


def test_json_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(7)
    m = random_model(rng, K=3, d=2)
    m = GMM(m.priors, m.means, m.covariances, m.attractor, {"objective": "em", "n": 3})
    m.save(tmp_path / "m.json")
    back = GMM.load(tmp_path / "m.json")
    for name in ("priors", "means", "covariances", "attractor"):
        assert np.array_equal(getattr(m, name), getattr(back, name))
    assert back.meta == m.meta
    assert not list(tmp_path.glob("*.part"))


@pytest.mark.parametrize("change, match", [
    (lambda d: d.update(format="other@1"), "format"),
    (lambda d: d.pop("priors"), "missing field.*priors"),
    (lambda d: d.update(extra=1), "unknown field.*extra"),
    (lambda d: d.update(dim=2), "attractor"),
    (lambda d: d.update(dim="1"), "dim"),
    (lambda d: d.update(priors=[0.5]), "priors"),
    (lambda d: d.update(priors=[-1.0]), "priors"),
    (lambda d: d.update(means=[[0.0, 0.0, 0.0]]), "means"),
    (lambda d: d.update(means=[["a", 0.0]]), "means"),
    (lambda d: d.update(covariances=[[[1.0, -1.0], [-0.5, 2.0]]]), "covariances.*symmetric"),
    (lambda d: d.update(covariances=[[[1.0, 2.0], [2.0, 1.0]]]), "covariances.*positive definite"),
    (lambda d: d.update(covariances=[[[1.0, 0.0]]]), "covariances"),
    (lambda d: d.update(meta=[1]), "meta"),
])
def test_malformed_model_files_are_rejected_naming_the_field(tmp_path, change, match):
    data = _valid_dict()
    change(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match=match):
        GMM.load(path)


def test_nan_in_model_file_is_rejected(tmp_path):
    path = tmp_path / "nan.json"
    path.write_text(json.dumps(_valid_dict()).replace('"attractor": [0.0]', '"attractor": [NaN]'))
    with pytest.raises(ModelFileError, match="non-finite"):
        GMM.load(path)


def test_not_json_and_missing_file(tmp_path):
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(ModelFileError, match="not valid JSON"):
        GMM.load(tmp_path / "x.json")
    with pytest.raises(ModelFileError, match="cannot read"):
        GMM.load(tmp_path / "missing.json")


# ----------------------------------------------------------------- model@2: the Lyapunov metric
def _metric_dict(P):
    cov = np.kron(np.array([[1.0, -1.0], [-1.0, 2.0]]), np.eye(2))  # [xi; xd] blocks, d = 2
    return {"format": "seds-casadi/model@2", "dim": 2, "attractor": [0.0, 0.0], "priors": [1.0],
            "means": [[0.0] * 4], "covariances": [cov.tolist()], "lyapunov": {"P": P}, "meta": {}}


def test_metric_dict_helper_is_valid(tmp_path):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(_metric_dict([[2.0, 0.1], [0.1, 1.0]])))
    assert GMM.load(path).metric[0, 1] == 0.1


def test_model_with_metric_round_trips_as_model2(tmp_path):
    rng = np.random.default_rng(3)
    m = random_model(rng, K=2, d=2, stable=True)
    P = np.array([[2.0, 0.3], [0.3, 0.5]])
    with_p = GMM(m.priors, m.means, m.covariances, m.attractor, metric=P)
    path = tmp_path / "m.json"
    with_p.save(path)
    data = json.loads(path.read_text())
    assert data["format"] == "seds-casadi/model@2" and data["lyapunov"]["P"] == P.tolist()
    back = GMM.load(path)
    np.testing.assert_array_equal(back.metric, P)
    np.testing.assert_array_equal(back.metric, P)


def test_identity_metric_is_written_as_model1(tmp_path):
    rng = np.random.default_rng(4)
    m = random_model(rng, K=2, d=2)
    for P in (None, np.eye(2)):
        path = tmp_path / "m.json"
        GMM(m.priors, m.means, m.covariances, m.attractor, metric=P).save(path)
        data = json.loads(path.read_text())
        assert data["format"] == "seds-casadi/model@1" and "lyapunov" not in data
        assert GMM.load(path).metric_is_identity


def test_model1_file_with_a_lyapunov_field_is_refused(tmp_path):
    data = _valid_dict()
    data["lyapunov"] = {"P": [[1.0, 0.0], [0.0, 1.0]]}
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError, match="unknown field"):
        GMM.load(path)


@pytest.mark.parametrize("P, match", [
    ([[1.0, 0.0], [0.0, -1.0]], "positive definite"),
    ([[1.0, 0.5], [0.0, 1.0]], "symmetric"),
    ([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "shape"),
    ([[1.0, "x"], ["x", 1.0]], "list of JSON numbers"),
])
def test_bad_metric_in_model_file_is_refused_naming_the_field(tmp_path, P, match):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(_metric_dict(P)))
    with pytest.raises(ModelFileError, match=f"lyapunov.P.*{match}"):
        GMM.load(path)


def test_nan_metric_in_model_file_is_refused(tmp_path):
    path = tmp_path / "m.json"
    path.write_text(json.dumps(_metric_dict([[1.0, 0.0], [0.0, 1.0]])).replace("0.0]]", "NaN]]"))
    with pytest.raises(ModelFileError, match="non-finite"):
        GMM.load(path)


# ------------------------------------------------------------------ model files
def test_model_file_order_field_round_trip_and_old_files(tmp_path):
    model = dataclasses.replace(_scaled_model(), order=2)
    model.save(tmp_path / "m.json")
    data = json.loads((tmp_path / "m.json").read_text())
    assert data["order"] == 2 and data["format"] == "seds-casadi/model@1"
    back = GMM.load(tmp_path / "m.json")
    assert back.order == 2 and back.position_dims == 1
    del data["order"]
    assert GMM.from_dict(data).order == 1 and "order" not in GMM.from_dict(data).to_dict()
    for bad in (3, True, "2", 2.5):
        with pytest.raises(ModelFileError, match="field 'order': expected 1 or 2"):
            GMM.from_dict(dict(data, order=bad))
    odd = GMM([1.0], [[0.0, 0.0]], [np.eye(2)], [0.0]).to_dict()
    with pytest.raises(ModelFileError, match="even 'dim'"):
        GMM.from_dict(dict(odd, order=2))
