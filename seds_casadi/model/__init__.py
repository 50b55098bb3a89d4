"""The model: the GMM and its regression field (GMR), the model file, the stability maths.

- :mod:`~seds_casadi.model.gmm`: :class:`~seds_casadi.model.gmm.GMM` (eq. 4-9), numpy only;
- :mod:`~seds_casadi.model.kernel`: the stacked numpy evaluation behind ``GMM.velocity``;
- :mod:`~seds_casadi.model.file`: the ``seds-casadi/model@1`` and ``@2`` JSON files;
- :mod:`~seds_casadi.model.lyapunov`: ``V = e^T P e``, the per-component condition and its rates;
- :mod:`~seds_casadi.model.encodings`: that condition encoded for a solver (minors, Cholesky);
- :mod:`~seds_casadi.model.linalg`, :mod:`~seds_casadi.model.joint`: small linear algebra for
  numpy and CasADi alike, joint covariances from their blocks;
- :mod:`~seds_casadi.model.zoo`: models with known answers.

May import: :mod:`seds_casadi.core`.  The bottom of the house: every other package may import it.
"""
