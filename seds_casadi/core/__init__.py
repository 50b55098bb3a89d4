"""The ground floor: what every other package may import, and which imports nothing of theirs.

- :mod:`~seds_casadi.core.exceptions`: the exceptions and warnings raised on purpose;
- :mod:`~seds_casadi.core.checks`: input checks of arrays and integers;
- :mod:`~seds_casadi.core.params`: the one option validator (declared constraints);
- :mod:`~seds_casadi.core.status`: the solver status names;
- :mod:`~seds_casadi.core.extras`: the optional dependencies and the line naming a missing one;
- :mod:`~seds_casadi.core.types`: the type aliases of the public API's signatures;
- :mod:`~seds_casadi.core.fileio`, :mod:`~seds_casadi.core.log`,
  :mod:`~seds_casadi.core.versions`: atomic files, progress lines, library versions.

May import: no package of seds_casadi (the standard library and numpy only).
"""
