"""Generated C, compiled with the system compiler, against GMM.velocity / jacobian."""

import ctypes
import re
import shutil
import subprocess
import threading

import numpy as np
import pytest

from seds_casadi.io.codegen import WORK_FIELDS, c_compiler, compile_c, generate_c, work_sizes
from seds_casadi.model.gmm import GMM
from seds_casadi.model.zoo import random_certified
from tests.io.test_functions import em_model, query_points, relative_error
from tests.tolerances import TOL_EXACT

COMPILER = c_compiler()
needs_compiler = pytest.mark.skipif(COMPILER is None,
                                    reason="no working C compiler (cc, gcc or clang) on PATH")
DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def _with_metric(model):
    P = np.array([[2.0, 0.3], [0.3, 0.5]])
    return GMM(model.priors, model.means, model.covariances, model.attractor, metric=P)


def build(model, tmp_path, name="arm"):
    """Generate and compile ``model`` as a shared library; returns (library, paths)."""
    paths = generate_c(model, tmp_path / "gen", name)
    lib = compile_c([paths["c"]], tmp_path / f"lib{name}.so", ("-O2", "-shared", "-fPIC"),
                    COMPILER)
    return ctypes.CDLL(str(lib)), paths


def call(fn, x, n_out):
    out = np.empty(n_out)
    x = np.ascontiguousarray(x, dtype=float)
    status = fn(x.ctypes.data_as(DOUBLE_P), out.ctypes.data_as(DOUBLE_P))
    assert status == 0
    return out


@needs_compiler
@pytest.mark.parametrize("make", [lambda: random_certified(6, 2, seed=1, attractor=[3.0, -1.0]),
                                  lambda: random_certified(10, 6, seed=2), em_model,
                                  lambda: random_certified(1, 3, seed=3)],
                         ids=["K6d2", "K10d6", "EM", "K1"])
def test_compiled_c_equals_python_velocity_on_1e4_points_including_far(make, tmp_path):
    model = make()
    lib, _ = build(model, tmp_path)
    d = model.n_dims
    X = query_points(model, 10_000)
    F = np.array([call(lib.arm_velocity, x, d) for x in X])
    assert np.all(np.isfinite(F))
    assert relative_error(F, model.velocity(X)) <= TOL_EXACT
    for x in X[::499]:
        J = call(lib.arm_jacobian, x, d * d).reshape(d, d, order="F")
        ref = model.jacobian(x[None])[0]
        assert np.linalg.norm(J - ref) <= TOL_EXACT * np.linalg.norm(ref)


@needs_compiler
def test_wrapper_arrays_match_the_generated_work_sizes(tmp_path):
    lib, paths = build(random_certified(4, 3, seed=4), tmp_path)
    header, source = paths["h"].read_text(), paths["c"].read_text()
    for function in ("arm", "arm_jac"):
        sizes = [ctypes.c_longlong(-1) for _ in WORK_FIELDS]
        assert getattr(lib, f"{function}_work")(*[ctypes.byref(s) for s in sizes]) == 0
        expected = work_sizes(header, function)
        assert [s.value for s in sizes] == [expected[f] for f in WORK_FIELDS]
        wrapper = "arm_velocity" if function == "arm" else "arm_jacobian"
        body = source[source.index(f"int {wrapper}("):]
        body = body[:body.index("\n}\n")]
        declared = [int(n) for n in
                    re.findall(r"(?:casadi_real|casadi_int) \*?(?:arg|res|iw|w)\[(\d+)\]", body)]
        assert declared == [max(expected[f], 1) for f in WORK_FIELDS]


@needs_compiler
@pytest.mark.skipif(shutil.which("nm") is None, reason="nm (binutils) not on PATH")
def test_compiled_code_has_no_writable_global_state(tmp_path):
    paths = generate_c(random_certified(3, 2, seed=5), tmp_path, "arm")
    obj = compile_c([paths["c"]], tmp_path / "arm.o", ("-O2", "-c"), COMPILER)
    symbols = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout
    kinds = {line.split()[-2] for line in symbols.splitlines() if len(line.split()) >= 2}
    assert kinds and not kinds & set("BbDdCGgSs"), symbols  # bss, data, common, small data


@needs_compiler
def test_wrapper_is_safe_from_several_threads(tmp_path):
    model = random_certified(6, 2, seed=6)
    lib, _ = build(model, tmp_path)
    X = query_points(model, 4000, seed=1)
    serial = np.array([call(lib.arm_velocity, x, 2) for x in X])
    results = {}

    def work(i):  # ctypes releases the GIL, so these calls overlap
        results[i] = np.array([call(lib.arm_velocity, x, 2) for x in X[i::4]])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(4):
        np.testing.assert_array_equal(results[i], serial[i::4])


def test_header_carries_the_attractor_metric_and_prototypes(tmp_path):
    model = _with_metric(random_certified(2, 2, seed=7, attractor=[0.5, -2.0]))
    header = generate_c(model, tmp_path, "arm")["h"].read_text()
    assert "attractor xi* = [0.5, -2.0]" in header
    assert "Lyapunov metric P = [2.0, 0.3; 0.3, 0.5]" in header
    assert "int arm_velocity(const double *x, double *xdot);" in header
    assert "#define arm_N_DIMS 2" in header and header.startswith("#ifndef ARM_SEDS_CASADI_H")
