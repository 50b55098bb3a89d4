"""Rollouts: what a learned field does from given starts, as a controller would run it.

- :mod:`~seds_casadi.simulate.field`: a model or any callable as a velocity field;
- :mod:`~seds_casadi.simulate.rollout`: :func:`~seds_casadi.simulate.rollout.rollout`
  (explicit Euler, vectorised over starts) and its automatic settings;
- :mod:`~seds_casadi.simulate.ivp`: implicit integrators, and ``extend`` for stalled rollouts;
- :mod:`~seds_casadi.simulate.plan`: a batch's settings and its :class:`RolloutResult`;
- :mod:`~seds_casadi.simulate.motion`: moving targets, pushes, a velocity limit;
- :mod:`~seds_casadi.simulate.states`: second-order rollouts from ``(x0, v0)``;
- :mod:`~seds_casadi.simulate.obstacles`: a field modulated around convex, possibly moving
  obstacles (``Obstacle``, ``modulated``).

May import: :mod:`seds_casadi.core`, :mod:`seds_casadi.model`.
"""
