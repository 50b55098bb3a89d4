"""The stacked numpy evaluation behind GMM.velocity."""

import numpy as np
import pytest

from tests.model.test_gmm import random_model
from tests.tolerances import TOL_EXACT


@pytest.mark.parametrize("blocks,n", [(0, 1), (0, 2), (3, 7)])  # one row, a small batch, 3+ blocks
def test_velocity_kernel_equals_the_weighted_sum_of_affine_parts(blocks, n):
    from seds_casadi.model import kernel

    rng = np.random.default_rng(8)
    K, d = 5, 3
    m = random_model(rng, K=K, d=d)
    X = rng.normal(size=(blocks * (kernel.BLOCK_ELEMENTS // (K * d)) + n, d)) * 4
    A, b = m.linear_systems()
    H = m.responsibilities(X)
    expected = np.einsum("nk,nki->ni", H, np.einsum("kij,nj->nki", A, X) + b[None])
    scale = np.abs(expected).max()
    np.testing.assert_allclose(m.velocity(X), expected, rtol=0, atol=TOL_EXACT * scale)
