"""Learning: initial guesses, solves, multi-start and the choice of ``K``, the learned metric,
second-order motions, the estimator and the baselines.

- :mod:`~seds_casadi.fit.config`: :class:`~seds_casadi.fit.config.FitConfig`, every option of
  a fit, validated once;
- :mod:`~seds_casadi.fit.initial`: EM, Algorithm 1 and the constrained-regression start;
- :mod:`~seds_casadi.fit.solve`: one solve (status table, best feasible iterate, logs);
- :mod:`~seds_casadi.fit.multistart`, :mod:`~seds_casadi.fit.parallel`: starts at one ``K``;
- :mod:`~seds_casadi.fit.selection`: the plan of a fit and its run, ``K`` by BIC
  (:mod:`~seds_casadi.fit.criteria`); :mod:`~seds_casadi.fit.warm_start`: retraining;
- :mod:`~seds_casadi.fit.metric`: the learned Lyapunov metric;
- :mod:`~seds_casadi.fit.second_order`, :mod:`~seds_casadi.fit.learn`: order 2, and one entry
  for both orders;
- :mod:`~seds_casadi.fit.estimator`: :class:`~seds_casadi.fit.estimator.SEDS`;
- :mod:`~seds_casadi.fit.baselines`: GPR, a baseline with no certificate.

May import: :mod:`seds_casadi.core`, :mod:`seds_casadi.model`, :mod:`seds_casadi.data`,
:mod:`seds_casadi.simulate`, :mod:`seds_casadi.nlp`, :mod:`seds_casadi.verification`.
"""
