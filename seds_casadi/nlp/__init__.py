"""The SEDS learning problems written symbolically in CasADi.

- :mod:`~seds_casadi.nlp.layout`: the decision vector ``theta`` and parameter vector ``p``;
- :mod:`~seds_casadi.nlp.parametrize`: ``theta`` <-> model; :mod:`~seds_casadi.nlp.scaling`;
- :mod:`~seds_casadi.nlp.gmr`: the one symbolic GMR velocity field;
- :mod:`~seds_casadi.nlp.objectives`: likelihood, MSE and direction objectives, and their
  numpy references;
- :mod:`~seds_casadi.nlp.natural`, :mod:`~seds_casadi.nlp.lagrangian`: the objectives in
  natural parameters, structured gradients and exact Hessians of the Lagrangian;
- :mod:`~seds_casadi.nlp.jit`: compiled per-sample kernels;
- :mod:`~seds_casadi.nlp.problem`, :mod:`~seds_casadi.nlp.solvers`: the NLP built once per
  structure, and its solvers;
- :mod:`~seds_casadi.nlp.settings`: the option names and defaults, without casadi.

May import: :mod:`seds_casadi.core`, :mod:`seds_casadi.model` (and casadi).
"""
