"""Keyword arguments of the public API (as python-control's ``kwargs_test.py``): every keyword of a
public function or class is documented in its numpydoc Parameters (or Attributes) section, and
the few functions that take ``**kwargs`` reject an unknown keyword."""

import importlib
import inspect
import pkgutil
import re

import numpy as np
import pytest

import seds_casadi
from seds_casadi.core.exceptions import InputError

SECTION = re.compile(r"^(Parameters|Attributes)\n-+\n(.*?)(?=^\S[^\n]*\n-+\n|\Z)", re.M | re.S)


def public_callables():
    """``(qualified name, callable, docstring)`` of every public function, class constructor and
    method defined in the package."""
    out = []
    for info in pkgutil.walk_packages(seds_casadi.__path__, "seds_casadi."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj):
                out.append((f"{info.name}.{name}", obj, inspect.getdoc(obj) or ""))
            elif inspect.isclass(obj):
                out += _class_callables(info.name, name, obj)
    return out


def _class_callables(module: str, name: str, cls) -> list:
    out = []
    for meth_name, meth in vars(cls).items():
        if not inspect.isfunction(meth) or (meth_name.startswith("_") and meth_name != "__init__"):
            continue
        doc = inspect.getdoc(cls) if meth_name == "__init__" else inspect.getdoc(meth)
        out.append((f"{module}.{name}.{meth_name}", meth, doc or ""))
    return out


def documented(doc: str) -> set[str]:
    """The names a docstring's Parameters and Attributes sections describe."""
    names = set()
    for match in SECTION.finditer(doc):
        for line in match.group(2).splitlines():
            head = re.match(r"^([*\w][\w, *]*?)\s*(:|$)", line)
            if head and not line.startswith(" "):
                names |= {n.strip().lstrip("*") for n in head.group(1).split(",")}
    return names


def keywords(fn) -> list[str]:
    """Parameters with a default, or keyword-only ones (``self``, ``*args``, ``**kwargs`` aside)."""
    return [p.name for p in inspect.signature(fn).parameters.values()
            if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD) and not p.name.startswith("_")
            and (p.default is not p.empty or p.kind == p.KEYWORD_ONLY)]


CALLABLES = public_callables()


def test_the_walk_finds_the_api():
    names = {q for q, _, _ in CALLABLES}
    assert {"seds_casadi.fit.estimator.SEDS.__init__", "seds_casadi.verification.verify.verify",
            "seds_casadi.simulate.rollout.rollout", "seds_casadi.fit.selection.fit_seds"} <= names


@pytest.mark.parametrize("name, fn, doc", [c for c in CALLABLES if keywords(c[1])],
                         ids=[c[0] for c in CALLABLES if keywords(c[1])])
def test_every_keyword_is_documented(name, fn, doc):
    missing = [k for k in keywords(fn) if k not in documented(doc)]
    assert not missing, f"{name}: keywords not in its Parameters section: {missing}"


def _model():
    from seds_casadi.model.zoo import random_certified

    return random_certified(2, 2, seed=0)


def _loop_model():
    import dataclasses

    from seds_casadi.model.zoo import random_certified

    return dataclasses.replace(random_certified(1, 4, seed=0), order=2)


VAR_KEYWORD_CALLS = {
    "seds_casadi.fit.estimator.SEDS.set_params":
        (lambda: seds_casadi.SEDS().set_params(n_start=2), InputError, "n_start"),
    "seds_casadi.fit.config.FitConfig.replace":
        (lambda: __import__("seds_casadi.fit.config", fromlist=["x"]).FitConfig().replace(seeds=1),
         TypeError, "seeds"),
    "seds_casadi.simulate.states.rollout_states":
        (lambda: __import__("seds_casadi.simulate.states", fromlist=["x"]).rollout_states(
            _loop_model(), [[1.0, 0.0]], max_tme=1.0), TypeError, "max_tme"),
    "seds_casadi.verification.metric_search.verify_with_search":
        (lambda: __import__("seds_casadi.verification.metric_search", fromlist=["x"])
         .verify_with_search(_model(), n_vdot_sample=16), TypeError, "n_vdot_sample"),
    "seds_casadi.data.synthetic.synthetic_nonlinear":
        (lambda: __import__("seds_casadi.data.synthetic", fromlist=["x"]).synthetic_nonlinear(
            np.array([[1.0, 1.0]]), max_angel=1.0), TypeError, "max_angel"),
}
"""Every public callable that takes ``**kwargs``: a call that passes it a misspelt keyword, the
error it must raise and the word the message must name."""


def test_every_var_keyword_callable_is_listed():
    found = {q for q, fn, _ in CALLABLES
             if any(p.kind == p.VAR_KEYWORD for p in inspect.signature(fn).parameters.values())}
    assert found == set(VAR_KEYWORD_CALLS)


@pytest.mark.parametrize("name", sorted(VAR_KEYWORD_CALLS))
def test_a_misspelt_keyword_is_refused(name):
    call, error, word = VAR_KEYWORD_CALLS[name]
    with pytest.raises(error, match=word):
        call()
