"""Incremental retraining: a previous model as the start (fit.initial.from_model), SEDS(warm_start=True),
``[model] init = "MODEL.json"`` in problem files."""

import dataclasses
import json

import numpy as np
import pytest

from seds_casadi import Demos, ProblemFileError, load_lasa, protocol_p1
from seds_casadi.core.exceptions import InputError
from seds_casadi.fit.config import FitConfig
from seds_casadi.fit.initial import from_model
from seds_casadi.io.problem_file import load_init_model, parse_problem
from seds_casadi.model.lyapunov import rate_bounds
from seds_casadi.model.zoo import random_certified
from seds_casadi.verification.measures import eq23
from tests.tolerances import TOL_EXACT

OLD_DEMOS_SLACK = 0.05
"""Warm-start retraining on old + new demos may trade some accuracy on the old demos for the
new ones: eq. 23 on the old demos may rise by at most this (absolute; eq. 23 of a LASA SEDS fit
is about 0.2-0.4; measured +0.014 on Angle, demos 1-4 then 1-7, K = 5)."""


def test_a_model_that_meets_the_margin_is_the_start_as_it_is():
    m = random_certified(3, 2, rate=(0.5, 3.0), seed=4)
    initial, note = from_model(m, m.attractor, margin=0.1, headroom=0.01)
    assert note["used_as_is"] and note["projected_components"] == []
    X = np.random.default_rng(0).normal(size=(50, 2)) * 3
    assert np.allclose(initial.velocity(X), m.velocity(X), atol=TOL_EXACT * 10)


def test_components_that_miss_the_margin_are_projected_onto_it():
    m = random_certified(3, 2, rate=(0.5, 3.0), seed=4)
    A, _ = m.linear_systems()
    lam = rate_bounds(A, np.eye(2))[0]
    margin = float(np.median(-lam))  # some components meet it, some do not
    initial, note = from_model(m, m.attractor, margin=margin, headroom=0.0)
    assert not note["used_as_is"]
    assert note["projected_components"] == [int(k) for k in np.flatnonzero(lam > -margin)]
    A_new, b_new = initial.linear_systems()
    assert np.all(rate_bounds(A_new, np.eye(2))[0] <= -margin * (1 - 1e-9))  # condition (b) with the margin
    assert np.allclose(b_new + A_new @ initial.attractor, 0.0, atol=TOL_EXACT)  # condition (a)
    for k in range(m.n_components):  # the others are kept
        if k not in note["projected_components"]:
            assert np.allclose(A_new[k], A[k], atol=TOL_EXACT * 10)


def test_from_model_refuses_another_target_and_drops_a_foreign_metric():
    m = random_certified(2, 2, seed=1)
    with pytest.raises(InputError, match="attractor"):
        from_model(m, [1.0, 0.0])
    with_p = dataclasses.replace(m, metric=np.diag([1.5, 0.5]))
    _, note = from_model(with_p, m.attractor)
    assert "metric was replaced" in note["message"] and not note["used_as_is"]


def _problem(tmp_path, model_lines: str, kind: str = "likelihood"):
    path = tmp_path / "p.toml"
    path.write_text(f'[data]\nsource = "lasa"\nshape = "Angle"\n[model]\n{model_lines}\n'
                    f'[objective]\nkind = "{kind}"\n')
    return path


def test_problem_file_init_key(tmp_path):
    m = random_certified(3, 2, seed=1)
    m.save(tmp_path / "prev.json")
    spec = parse_problem(_problem(tmp_path, 'init = "prev.json"'))
    assert load_init_model(spec).n_components == 3
    spec = parse_problem(_problem(tmp_path, 'init = "prev.json"\nn_components = 4'))
    with pytest.raises(ProblemFileError, match="initial model's K = 3"):
        load_init_model(spec)
    spec = parse_problem(_problem(tmp_path, 'init = "missing.json"'))
    with pytest.raises(ProblemFileError, match=r"\[model\] init"):
        load_init_model(spec)
    for lines, kind, match in (('init = "prev.json"', "em", "SEDS kind"),
                               ('init = "prev.json"\nk_range = [1, 3]', "likelihood", "k_range"),
                               ('init = "prev.json"\nn_starts = 2', "likelihood", "n_starts")):
        with pytest.raises(ProblemFileError, match=match):
            parse_problem(_problem(tmp_path, lines, kind))


@pytest.fixture(scope="module")
def angle():
    demos = protocol_p1(load_lasa("Angle"))
    return Demos(demos.demos[:4], demos.target, "Angle, demos 1-4"), demos


@pytest.mark.slow
def test_warm_start_retraining_is_certified_and_keeps_the_old_demos(angle):
    """Fig. 8: learn from 4 demos, add 3 and retrain from the model (SEDS(warm_start=True))."""
    from seds_casadi.fit.estimator import SEDS

    old, everything = angle
    est = SEDS(n_components=5, warm_start=True).fit(old)
    previous = est.model_
    before = eq23(old.Xd, previous.velocity(old.X))
    est.fit(everything)
    assert est.verification_.certified
    assert est.n_components_ == previous.n_components
    assert est.solve_result_.info["warm_start"]["message"]
    assert est.fit_outcome_.starts[0].metric_start == "model"
    after = eq23(old.Xd, est.model_.velocity(old.X))
    assert after <= before + OLD_DEMOS_SLACK
    new = Demos(everything.demos[4:], everything.target, "new")
    assert eq23(new.Xd, est.model_.velocity(new.X)) < eq23(new.Xd, previous.velocity(new.X))


@pytest.mark.slow
def test_problem_file_warm_start_run(tmp_path, angle):
    from seds_casadi.app.pipeline import run_problem
    from seds_casadi.fit.selection import fit_seds

    old, _ = angle
    first = fit_seds(old.X, old.Xd, old.target, FitConfig(n_components=4))
    first.result.model.save(tmp_path / "prev.json")
    path = tmp_path / "p.toml"
    path.write_text('[data]\nsource = "lasa"\nshape = "Angle"\n[data.preprocess]\nsubsample = 10\n'
                    'trim_speed = 1.0\n[model]\ninit = "prev.json"\n[objective]\nkind = "likelihood"\n')
    outcome = run_problem(path, tmp_path / "run")
    assert outcome["exit_code"] == 0 and outcome["certified"]
    record = json.loads((tmp_path / "run" / "solve.json").read_text())
    assert record["info"]["warm_start"]["required_rate"] > 0
    assert record["selection"]["n_components"] == 4
    assert record["selection"]["starts"][0]["metric_start"] == "model"
