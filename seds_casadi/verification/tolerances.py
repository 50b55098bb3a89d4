"""Every tolerance of the verification module, named once; ``TOLERANCES`` goes into each verify.json.

All relative tolerances are scaled so that they do not depend on the user's units (``L`` is the
data extent radius, speeds are relative to the median speed in the sample box).
"""

from __future__ import annotations

from ..model.lyapunov import METRIC_PD_TOL

# Theorem 1 certificate
OFFSET_TOL_REL = 1e-9  # (a) |b_k + A_k xi*| <= tol * |A_k|_2 * L
NEGDEF_TOL_REL = 1e-9  # (b) with margin 0: lambda <= -tol * |R^-1 (P A_k + A_k^T P) R^-T|_2, P = R R^T
COV_PD_TOL_REL = 1e-12  # (c) per block: lambda_min > tol * lambda_max of Sigma_x and of its Schur
# complement (Sigma PD <=> both are); the joint lambda_min/lambda_max mixes in cond(A_k)^2
SIMPLEX_TOL = 1e-9  # (d, e) priors in (0, 1], |sum - 1| <= tol

# rollouts
ROLLOUT_TOL_REL = 1e-2  # rollout converged within tol * L of the attractor
ROLLOUT_TIME_FACTOR = 10.0  # max rollout time = factor * longest demo duration
ROLLOUT_MAX_STEPS = 4_000  # Euler step budget per verification
ROLLOUT_EXTEND_FACTOR = 10.0  # stalled rollouts continue (implicit BDF) this * max time
ATTRACTOR_EQ_TOL_REL = 1e-6  # |f(xi*)| <= tol * median speed

# sampled evidence
VDOT_COS_TOL = 1e-9  # a sample counts as positive if e^T P f > tol * |e|_P |f|_P
EXTEND_MIN_SPEED_REL = 1e-3  # ... unless |f(end)| < this * median speed (at an equilibrium)
EQUILIBRIUM_TOL_REL = 1e-6  # |f(x)| <= tol * median speed counts as an equilibrium
SPURIOUS_MIN_DIST_REL = 1e-3  # equilibria closer than this * L to xi* are the attractor (a false one
# 3 mm from the target in a 0.7 m workspace, 4e-3 L, was missed at 1e-2)
DEDUP_REL = 1e-4  # equilibria closer than this * L are the same one
N_ROOT_SEEDS = 40
N_CONVERGED_SEEDS = 8  # converged rollouts that ended farthest from xi* also seed the root finder
SETTLE_STEPS = 400  # Euler steps that carry those ends on to where they settle
SPEED_SPIKE_FACTOR = 3.0  # flag speeds above this * the demos' peak speed (a warning, not a failure)
SPIKE_PATH_POINTS = 8  # points per segment of the dense path between consecutive training points

# reproduction (does the model follow its demos?)
REPRO_REACH_REL = 1e-2  # a rollout reaches the target within this * L ...
REPRO_TIME_FACTOR = 2.0  # ... by this * its demo's duration
REPRO_DTW_REL = 0.2  # poor when DTW per point (rollout at the demo times vs the demo) > this * L;
# measured 0.01-0.3 L for SEDS-Likelihood K = 6 on 13 LASA shapes (Sharpc the 0.3)
REPRO_PERTURB_REL = 2e-2  # perturbed starts this * L from each demo's start ...
REPRO_N_PERTURBED = 4  # ... this many per demo, which must reach the target too

# speed and stiffness over the data box
STIFFNESS_SAMPLES = 2048  # points of the data box (and of the demos) where the Jacobian is taken
SPEED_BOX_SAMPLES = 16_384  # points of the data box where the speed is sampled

TOLERANCES = {
    "OFFSET_TOL_REL": OFFSET_TOL_REL,
    "NEGDEF_TOL_REL": NEGDEF_TOL_REL,
    "COV_PD_TOL_REL": COV_PD_TOL_REL,
    "SIMPLEX_TOL": SIMPLEX_TOL,
    "METRIC_PD_TOL": METRIC_PD_TOL,
    "ROLLOUT_TOL_REL": ROLLOUT_TOL_REL,
    "ROLLOUT_TIME_FACTOR": ROLLOUT_TIME_FACTOR,
    "ROLLOUT_MAX_STEPS": ROLLOUT_MAX_STEPS,
    "ROLLOUT_EXTEND_FACTOR": ROLLOUT_EXTEND_FACTOR,
    "ATTRACTOR_EQ_TOL_REL": ATTRACTOR_EQ_TOL_REL,
    "VDOT_COS_TOL": VDOT_COS_TOL,
    "EXTEND_MIN_SPEED_REL": EXTEND_MIN_SPEED_REL,
    "EQUILIBRIUM_TOL_REL": EQUILIBRIUM_TOL_REL,
    "SPURIOUS_MIN_DIST_REL": SPURIOUS_MIN_DIST_REL,
    "DEDUP_REL": DEDUP_REL,
    "N_ROOT_SEEDS": N_ROOT_SEEDS,
    "N_CONVERGED_SEEDS": N_CONVERGED_SEEDS,
    "SETTLE_STEPS": SETTLE_STEPS,
    "SPEED_SPIKE_FACTOR": SPEED_SPIKE_FACTOR,
    "SPIKE_PATH_POINTS": SPIKE_PATH_POINTS,
    "REPRO_REACH_REL": REPRO_REACH_REL,
    "REPRO_TIME_FACTOR": REPRO_TIME_FACTOR,
    "REPRO_DTW_REL": REPRO_DTW_REL,
    "REPRO_PERTURB_REL": REPRO_PERTURB_REL,
    "REPRO_N_PERTURBED": REPRO_N_PERTURBED,
    "STIFFNESS_SAMPLES": STIFFNESS_SAMPLES,
    "SPEED_BOX_SAMPLES": SPEED_BOX_SAMPLES,
}
"""Name -> value of every tolerance above (written into each verify.json)."""
