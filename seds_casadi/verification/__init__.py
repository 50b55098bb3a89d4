"""Independent verification: what the solver returned is checked on the model's numbers alone.

- :mod:`~seds_casadi.verification.certificate`: the Theorem 1 certificate of a GMM;
- :mod:`~seds_casadi.verification.evidence`: sampled evidence (``Vdot``, equilibria, speeds);
- :mod:`~seds_casadi.verification.verify`: :func:`~seds_casadi.verification.verify.verify`,
  certificate, evidence and rollouts in one :class:`~seds_casadi.verification.verdict.VerificationReport`;
- :mod:`~seds_casadi.verification.tolerances`: every tolerance, named once;
- :mod:`~seds_casadi.verification.measures`, :mod:`~seds_casadi.verification.accuracy`: accuracy
  measures and the per-demo accuracy table of every report;
- :mod:`~seds_casadi.verification.metric_search`: a certifying ``P`` for a given model;
- :mod:`~seds_casadi.verification.repair`: the nearest model that meets Theorem 1.

May import: :mod:`seds_casadi.core`, :mod:`seds_casadi.model`, :mod:`seds_casadi.data`,
:mod:`seds_casadi.simulate`.  Never :mod:`seds_casadi.nlp`: the verification does not read the
solver's graph.
"""
