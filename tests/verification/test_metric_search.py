"""A certifying metric P for a given model, and verify --lyapunov search."""

import json

import numpy as np

from seds_casadi.app.cli import main
from seds_casadi.fit.initial import fit_em
from seds_casadi.model.lyapunov import METRIC_COND_BOUND, condition_number
from seds_casadi.model.zoo import counterexample
from seds_casadi.verification.metric_search import search_metric, verify_with_search
from tests.fit.test_metric import linear_model
from tests.model.test_lyapunov import NON_NORMAL


def test_search_finds_a_certifying_metric_for_the_non_normal_field():
    found = search_metric(NON_NORMAL[None])
    assert found.found and found.worst_rate < 0 < found.identity_rate
    assert condition_number(found.P) <= METRIC_COND_BOUND * (1 + 1e-9)


def test_search_does_not_claim_a_metric_for_the_papers_counterexample():
    A, _ = counterexample().linear_systems()
    found = search_metric(A)
    assert not found.found and found.worst_rate > 0


def test_verify_with_search_outcomes():
    report, search, model = verify_with_search(linear_model(NON_NORMAL), n_vdot_samples=2_000,
                                               rollouts=False)
    assert search["outcome"] == "found" and search["certified_with_P"] and report.certified
    assert not model.metric_is_identity
    _, search, _ = verify_with_search(counterexample(), n_vdot_samples=2_000, rollouts=False)
    assert search["outcome"] == "not found" and "does not prove" in search["message"]
    rng = np.random.default_rng(0)
    X = rng.standard_normal((200, 2))
    em = fit_em(X, -X + 0.3, 2, random_state=0)  # b_k free: condition (a) fails
    _, search, _ = verify_with_search(em, n_vdot_samples=2_000, rollouts=False)
    assert search["outcome"] == "condition (a) fails"
    assert "no quadratic Lyapunov function" in search["message"]


def test_cli_verify_lyapunov_search(tmp_path, capsys):
    path = tmp_path / "linear.json"
    linear_model(NON_NORMAL).save(path)
    assert main(["verify", str(path), "--out", str(tmp_path / "plain")]) == 1
    assert main(["verify", str(path), "--lyapunov", "search", "--out", str(tmp_path / "s")]) == 0
    out = capsys.readouterr()
    assert "found P" in out.err and "certifies the model" in out.err
    data = json.loads((tmp_path / "s" / "verify.json").read_text())
    assert data["certified"] and data["lyapunov"]["search"]["outcome"] == "found"
    P = np.array(data["lyapunov"]["P"])
    saved = json.loads((tmp_path / "s" / "model.json").read_text())
    assert saved["format"] == "seds-casadi/model@2"
    np.testing.assert_allclose(saved["lyapunov"]["P"], P)
    # the saved model is certified again from its file alone
    assert main(["verify", str(tmp_path / "s" / "model.json"), "--out", str(tmp_path / "again")]) == 0


def test_cli_verify_search_on_counterexample_says_not_found(tmp_path, capsys):
    path = tmp_path / "fig5.json"
    counterexample().save(path)
    assert main(["verify", str(path), "--lyapunov", "search", "--out", str(tmp_path / "v")]) == 1
    err = capsys.readouterr().err
    assert "no certifying metric found" in err and "does not prove that none exists" in err
    assert not (tmp_path / "v" / "model.json").exists()


def test_cli_verify_refuses_a_bad_metric_with_one_line(tmp_path, capsys):
    data = linear_model(NON_NORMAL).to_dict()
    data["format"] = "seds-casadi/model@2"
    data["lyapunov"] = {"P": [[1.0, 0.0], [0.0, -2.0]]}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    out = tmp_path / "v"
    assert main(["verify", str(path), "--out", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "lyapunov.P" in err[0] and "positive definite" in err[0]
    assert not out.exists()
