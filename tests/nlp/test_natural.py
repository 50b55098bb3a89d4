"""Natural parameters: the features and their distinct products."""

import numpy as np


def test_distinct_quartic_monomials_are_counted_and_indexed_consistently():
    """psi_a psi_b products are stored once per distinct quartic monomial of u:
    C(n_u + 3, 4) of them (70 for the 2-D likelihood's u of 5 entries, not 120)."""
    from math import comb

    from seds_casadi.nlp.natural import _quartic_index

    for n_u in range(2, 8):
        reps, index = _quartic_index(n_u)
        assert len(reps) == comb(n_u + 3, 4)
        n_f = n_u * (n_u + 1) // 2
        assert len(index) == n_f * (n_f + 1) // 2 and set(index.values()) == set(range(len(reps)))
        u = np.random.default_rng(n_u).standard_normal(n_u)
        psi = np.array([u[i] * u[j] for i in range(n_u) for j in range(i, n_u)])
        for (a, b), q in index.items():  # every pair maps to the product its representative has
            ra, rb = reps[q]
            assert abs(psi[a] * psi[b] - psi[ra] * psi[rb]) <= 1e-12
    assert len(_quartic_index(5)[0]) == 70 and len(_quartic_index(7)[0]) == 210
