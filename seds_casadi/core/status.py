"""Solver status names: one table of outcomes for every solver (as cvxpy's ``settings.py``).

Each solver's own return codes are mapped onto these by
:data:`seds_casadi.nlp.solvers.STATUS_TABLE`.
"""

from __future__ import annotations

OPTIMAL = "optimal"
"""The solver converged and its final iterate passed the user-unit certificate."""
OPTIMAL_INACCURATE = "optimal_inaccurate"
"""The solver reported success (or acceptable accuracy) but its final iterate failed the
user-unit check, so the best feasible iterate was returned."""
USER_LIMIT = "user_limit"
"""An iteration, time or user limit stopped the solver; the best feasible iterate is returned."""
INFEASIBLE = "infeasible"
SOLVER_ERROR = "solver_error"
STATUSES = (OPTIMAL, OPTIMAL_INACCURATE, USER_LIMIT, INFEASIBLE, SOLVER_ERROR)

SOLVED_STATUSES = (OPTIMAL, OPTIMAL_INACCURATE)
"""Statuses that count as solved (exit 0 or 1); any other status is exit 2.
``strict = true`` accepts :data:`OPTIMAL` only."""

START_FAILED = "failed"
"""The status recorded for a multi-start start that raised before or during its solve."""
