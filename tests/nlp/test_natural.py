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


def test_data_features_are_the_symbolic_features_to_the_last_bit():
    """The features the NLP takes as parameters are the products its SX features form."""
    import casadi as ca
    import pytest

    from seds_casadi.nlp.natural import (
        data_feature_rows,
        data_features,
        feature_functions,
        gating_feature_functions,
    )

    rng = np.random.default_rng(3)
    for d in (1, 2, 3):
        X, Xd, xs = rng.standard_normal((40, d)), rng.standard_normal((40, d)), rng.standard_normal(d)
        for objective, fns, args in (("likelihood", feature_functions(d), (X.T, Xd.T, xs)),
                                     ("mse", gating_feature_functions(d), (X.T, xs))):
            got = data_features(objective, X, Xd, xs)
            assert tuple(F.shape[0] for F in got) == data_feature_rows(objective, d)
            for F, fn in zip(got, fns, strict=True):
                want = np.asarray(fn.map(40)(*[ca.repmat(a, 1, 40) if a.ndim == 1 else a
                                                for a in args]))
                assert np.array_equal(F, want)
    assert data_features("direction", X, Xd, xs) == () and data_feature_rows("direction", 2) == ()
    with pytest.raises(Exception, match="feature blocks"):
        from seds_casadi.nlp.layout import ParameterVector

        ParameterVector(2, 40, (6, 15)).assemble(X[:, :2], Xd[:, :2], xs[:2], np.eye(2), 1.0, ())
