"""Reports: verify.json, report.md, self-contained report.html; plotting helpers."""

import base64
import json
import re

import numpy as np
import pytest

from seds_casadi.app.report import write_report
from seds_casadi.data.synthetic import synthetic_linear
from seds_casadi.model.zoo import counterexample, random_certified
from seds_casadi.verification.verify import verify

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def counter_report():
    model = counterexample()
    return model, verify(model, n_vdot_samples=2_000, n_random_starts=8)


def test_write_report_files(tmp_path, counter_report):
    model, rep = counter_report
    paths = write_report(tmp_path / "out", model, rep, title="Counterexample")
    assert set(paths) == {"json", "markdown", "html"}
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["report.html", "report.md",
                                                                     "verify.json"]
    data = json.loads(paths["json"].read_text())
    assert data["verdict"] == "not certified" and data["title"] == "Counterexample"
    by_name = {c["name"]: c for c in data["checks"]}
    assert by_name["theorem1_b[0]"]["passed"] is False
    assert by_name["theorem1_b[0]"]["value"] == pytest.approx(7.0)
    assert "OFFSET_TOL_REL" in data["tolerances"]
    md = paths["markdown"].read_text()
    assert rep.statement in md and "| theorem1_b[1] |" in md and "FAIL" in md


def test_html_is_self_contained_with_png_figures(tmp_path, counter_report):
    model, rep = counter_report
    html = write_report(tmp_path, model, rep)["html"].read_text()
    images = re.findall(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", html)
    assert len(images) == 2  # overview and eigenvalue figures
    assert all(base64.b64decode(img)[:8] == PNG_MAGIC for img in images)
    # nothing fetched from outside
    assert not re.search(r"(src|href)=['\"](https?:|//)", html)
    assert "-1-3.16i" in html or "-1+3.16i" in html  # eigenvalue table


def test_report_for_callable_and_4d_model(tmp_path):
    demos = synthetic_linear(-np.eye(2), [0.0, 0.0], [[1.0, 1.0], [-1.0, 0.5]], n_steps=100)
    rep = verify(lambda X: -X, demos, attractor=np.zeros(2), n_vdot_samples=1_000, n_random_starts=4)
    html = write_report(tmp_path / "c", lambda X: -X, rep, demos)["html"].read_text()
    assert html.count("data:image/png;base64,") == 1  # no component table figure
    model = random_certified(3, 4, seed=2)
    rep4 = verify(model, n_vdot_samples=1_000, n_random_starts=4)
    data = json.loads(write_report(tmp_path / "d", model, rep4)["json"].read_text())
    assert data["certified"] is True
    assert data["statement"] == "certified globally asymptotically stable (Theorem 1)"


def test_rejects_non_report(tmp_path):
    with pytest.raises(TypeError, match="Expected a VerificationReport, got dict"):
        write_report(tmp_path, counterexample(), {})


def test_the_report_shows_the_choices_made_by_rollouts():
    from seds_casadi.app.report import selection_tables

    assert selection_tables(None) == [] and selection_tables({"selection": {}}) == []
    curve = {"folds": [{"fit": [0, 1], "left_out": [2]}, {"fit": [1, 2], "left_out": [0]}],
             "candidates": [{"K": 3, "lyapunov": "identity", "score": 0.2, "fold_scores": [0.1, 0.3]},
                            {"K": 4, "lyapunov": "learned", "score": None, "fold_scores": [0.1, None]}],
             "chosen": 0, "score": "DTW per point / L"}
    candidates = [{"seed": 0, "velocity_scale": 8.0, "score": 0.5, "status": "optimal"},
                  {"seed": 0, "velocity_scale": 4.0, "score": 0.25, "status": "optimal"}]
    training = {"selection": {"validation": curve},
                "info": {"start_selection": {"candidates": candidates, "chosen": candidates[1]}}}
    (cap_v, _, rows_v), (cap_c, _, rows_c) = selection_tables(training)
    assert "2 folds" in cap_v and "DTW per point / L" in cap_v
    assert rows_v == [["3", "identity", "0.2", "0.1, 0.3", "yes"], ["4", "learned", "-", "0.1, failed", ""]]
    assert "Order-2" in cap_c and [r[-1] for r in rows_c] == ["", "yes"] and rows_c[1][1] == "4"
