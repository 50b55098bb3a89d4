"""Compiled kernels: the same numbers as CasADi's interpreter, cached on disk, safe fallback."""

import casadi as ca
import numpy as np
import pytest

from seds_casadi.nlp import jit
from seds_casadi.nlp.layout import Layout
from seds_casadi.nlp.objectives import packed_size, sample_derivatives_function


@pytest.fixture()
def kernel():
    return sample_derivatives_function(Layout(2, 1, "mse", "minors"), "mse")


def _cc_works() -> bool:
    import shutil

    return shutil.which("cc") is not None or shutil.which("gcc") is not None


@pytest.mark.skipif(not _cc_works(), reason="no C compiler on this machine")
def test_compiled_kernel_equals_interpreter_and_is_cached(kernel, tmp_path, monkeypatch):
    monkeypatch.setenv("SEDS_CASADI_JIT", "1")
    monkeypatch.setenv("SEDS_CASADI_CACHE_DIR", str(tmp_path))
    fast = jit.compiled(kernel)
    assert fast.is_a("External")
    lib, _ = jit.library_path(kernel)
    assert lib.exists()
    stamp = lib.stat().st_mtime_ns
    rng = np.random.default_rng(0)
    args = [rng.standard_normal(1), rng.standard_normal(1), np.zeros(1),
            rng.standard_normal(packed_size(Layout(2, 1, "mse", "minors")))]
    for a, b in zip(fast(*args), kernel(*args), strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-13)
    jit.compiled(kernel)
    assert lib.stat().st_mtime_ns == stamp  # loaded from the cache, not rebuilt


def test_missing_compiler_falls_back_to_the_interpreter(kernel, tmp_path, monkeypatch):
    monkeypatch.setenv("SEDS_CASADI_JIT", "1")
    monkeypatch.setenv("SEDS_CASADI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    monkeypatch.setattr(jit, "_warned", set())
    with pytest.warns(UserWarning, match="compiled kernels unavailable"):
        same = jit.compiled(kernel)
    assert same is kernel
    assert not list(tmp_path.glob("*.so"))


def test_jit_off_returns_the_function(kernel, monkeypatch):
    monkeypatch.setenv("SEDS_CASADI_JIT", "0")
    assert jit.compiled(kernel) is kernel
    assert isinstance(jit.compiled(kernel), ca.Function)


def test_kernels_above_the_size_cap_are_interpreted(kernel, tmp_path, monkeypatch):
    monkeypatch.setenv("SEDS_CASADI_JIT", "1")
    monkeypatch.setenv("SEDS_CASADI_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))  # a compile attempt would warn
    cap = jit.MAX_INSTRUCTIONS
    monkeypatch.setattr(jit, "MAX_INSTRUCTIONS", kernel.n_instructions() - 1)
    assert jit.compiled(kernel) is kernel
    assert not list(tmp_path.glob("*.so"))
    # the 3-D K = 8 MSE kernel is one the cap keeps from the compiler
    big = sample_derivatives_function(Layout(8, 3, "mse", "cholesky"), "mse", 1e-3)
    assert big.n_instructions() > cap > kernel.n_instructions()
