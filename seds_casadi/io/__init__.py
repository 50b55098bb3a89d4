"""Files in and out: problem files, the original SEDS library's layouts and YAML, generated C,
CasADi Functions.

- :mod:`~seds_casadi.io.problem_file`: the TOML problem file, its schema and its data;
- :mod:`~seds_casadi.io.obstacle_file`: TOML obstacle files (``[[obstacle]]`` tables);
- :mod:`~seds_casadi.io.interchange`: ``.mat``, text and YAML models;
- :mod:`~seds_casadi.io.functions`: a model as a CasADi Function, ``.casadi`` files;
- :mod:`~seds_casadi.io.codegen`: generated C with plain wrappers for controllers;
- :mod:`~seds_casadi.io.codegen_avoid`: generated C of the obstacle modulation
  (``NAME_velocity_avoid``, obstacles as run-time inputs).

May import: :mod:`seds_casadi.core`, :mod:`seds_casadi.model`, :mod:`seds_casadi.data`,
:mod:`seds_casadi.simulate`, :mod:`seds_casadi.nlp`, :mod:`seds_casadi.verification`,
:mod:`seds_casadi.fit`.
"""
