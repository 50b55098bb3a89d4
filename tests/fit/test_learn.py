"""One entry for both motion orders."""

from seds_casadi.fit import learn
from seds_casadi.fit.config import FitConfig


def test_the_order_chooses_the_learner(monkeypatch):
    calls = []
    monkeypatch.setattr(learn, "fit_seds", lambda *args, **kw: calls.append(("first", kw)) or "1")
    monkeypatch.setattr(learn, "fit_states", lambda *args, **kw: calls.append(("second", kw)) or "2")
    assert learn.learn(None, None, None, FitConfig(n_components=1)) == "1"
    assert learn.learn(None, None, None, FitConfig(n_components=1, order=2), init_model="m") == "2"
    assert [c[0] for c in calls] == ["first", "second"] and calls[1][1]["init_model"] == "m"
