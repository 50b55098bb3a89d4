"""The verification report: verdict, statement, strict JSON."""

import json

from seds_casadi.model.zoo import counterexample
from seds_casadi.verification.verify import verify


def test_to_dict_is_strict_json():
    rep = verify(counterexample(), n_vdot_samples=2_000, n_random_starts=8)
    text = json.dumps(rep.to_dict(), allow_nan=False)
    back = json.loads(text)
    assert back["verdict"] == "not certified"
    assert {c["name"] for c in back["checks"]} >= {"theorem1_b[0]", "vdot_far"}
    assert all(set(c) >= {"name", "value", "threshold", "passed", "detail"} for c in back["checks"])


def test_a_report_without_a_metric_speaks_of_the_identity():
    import dataclasses

    import numpy as np

    rep = verify(counterexample(), n_vdot_samples=2_000, n_random_starts=8, rollouts=False)
    fields = {f.name: getattr(rep, f.name) for f in dataclasses.fields(rep)}
    bare = type(rep)(**{**fields, "metric": None})
    np.testing.assert_array_equal(bare.metric, np.eye(2))
    assert bare.statement == rep.statement and bare.to_dict()["lyapunov"]["P"] is None
