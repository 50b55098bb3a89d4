"""Generated obstacle-avoidance C (io.codegen_avoid), compiled with the system compiler, against
simulate.obstacles.modulate."""

import ctypes

import numpy as np
import pytest

from seds_casadi.io.codegen import c_compiler, compile_c, generate_c
from seds_casadi.io.codegen_avoid import (
    BAD_COUNT,
    MAX_OBSTACLES,
    generate_avoid_c,
    pack_obstacles,
    stride,
)
from seds_casadi.model.zoo import random_certified
from seds_casadi.simulate.obstacles import Obstacle, modulate, rotation_quaternion
from tests.io.test_functions import query_points, relative_error

COMPILER = c_compiler()
needs_compiler = pytest.mark.skipif(COMPILER is None,
                                    reason="no working C compiler (cc, gcc or clang) on PATH")
DOUBLE_P = ctypes.POINTER(ctypes.c_double)
C_VS_PYTHON = 1e-12  # the bound; the same operations in another order differ by ~1e-15


def build(model, tmp_path, name="arm"):
    paths = {**generate_c(model, tmp_path / "gen", name),
             **generate_avoid_c(model, tmp_path / "gen", name)}
    lib = compile_c([paths["c"], paths["avoid_c"]], tmp_path / f"lib{name}.so",
                    ("-O2", "-shared", "-fPIC"), COMPILER)
    lib = ctypes.CDLL(str(lib))
    lib.arm_velocity_avoid.argtypes = [DOUBLE_P, DOUBLE_P, ctypes.c_int, DOUBLE_P]
    return lib, paths


def call(lib, x, packed, n, d):
    out = np.empty(d)
    x, packed = np.ascontiguousarray(x, float), np.ascontiguousarray(packed, float)
    status = lib.arm_velocity_avoid(x.ctypes.data_as(DOUBLE_P), packed.ctypes.data_as(DOUBLE_P),
                                    n, out.ctypes.data_as(DOUBLE_P))
    return status, out


def obstacles_2d():
    return [Obstacle([1.0, 0.5], [0.6, 0.3], angle=0.4, power=[1, 2], safety=1.1,
                     reactivity=1.5, velocity=[0.2, -0.1]),
            Obstacle([-1.5, 1.0], [0.4, 0.7], power=2),
            Obstacle([0.5, -2.0], [0.5, 0.5], angle=-1.0, reactivity=0.7)]


def obstacles_3d():
    q = np.array([0.9, 0.2, -0.3, 0.1])
    return [Obstacle([1.0, 0.5, 0.2], [0.6, 0.3, 0.5], quaternion=q / np.linalg.norm(q),
                     power=[1, 2, 1], safety=1.2, velocity=[0.0, 0.3, -0.1]),
            Obstacle([-1.0, 1.0, 1.0], [0.5, 0.5, 0.8], rotation=rotation_quaternion([1, 1, 0, 0]))]


@needs_compiler
@pytest.mark.parametrize("make, obstacles", [
    (lambda: random_certified(4, 2, seed=1), obstacles_2d),
    (lambda: random_certified(3, 3, seed=2), obstacles_3d)], ids=["d2", "d3"])
def test_compiled_avoidance_equals_python(make, obstacles, tmp_path):
    model, obs = make(), obstacles()
    lib, _ = build(model, tmp_path)
    d = model.n_dims
    t = 0.7  # moving obstacles: the caller packs where they are now
    packed = pack_obstacles(obs, t)
    assert packed.size == len(obs) * stride(d)
    X = query_points(model, 2000)
    X = X[np.min([ob.gamma(X, t) for ob in obs], axis=0) > 1.0 + 1e-6]  # outside every obstacle
    for n in range(len(obs) + 1):
        ref = modulate(X, model.velocity(X), obs[:n], t)
        got = []
        for x in X:
            status, out = call(lib, x, packed, n, d)
            assert status == 0
            got.append(out)
        err = relative_error(np.array(got), ref)
        assert err <= C_VS_PYTHON, n


@needs_compiler
def test_a_bad_obstacle_count_is_refused(tmp_path):
    model = random_certified(2, 2, seed=3)
    lib, paths = build(model, tmp_path)
    packed = pack_obstacles(obstacles_2d())
    assert call(lib, [3.0, 3.0], packed, -1, 2)[0] == BAD_COUNT
    big = np.zeros((MAX_OBSTACLES + 1) * stride(2))
    assert call(lib, [3.0, 3.0], big, MAX_OBSTACLES + 1, 2)[0] == BAD_COUNT
    header = paths["avoid_h"].read_text()
    assert f"#define arm_AVOID_STRIDE {stride(2)}" in header
    assert "int arm_velocity_avoid(const double *x, const double *obstacles, int n, double *xdot);" \
        in header
