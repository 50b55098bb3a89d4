"""Independent stability verification of a learned velocity field: :func:`verify`.

Uses numpy / scipy / python-control on the model's parameters only (never the
solver's CasADi graph).  A :class:`~seds_casadi.model.gmm.GMM` gets the Theorem 1
certificate (eq. 13, :mod:`seds_casadi.verification.certificate`) plus the sampled checks;
any callable ``f(X) -> Xd`` gets the sampled checks and rollouts only, and is never "certified".

Sampled checks look for counter-evidence to ``V = (xi - xi*)^T P (xi - xi*)`` (the model's
own metric, :mod:`seds_casadi.model.lyapunov`; ``P = I`` unless the model carries one) being a
Lyapunov function; a positive ``Vdot`` sample means "not certified by this V", not
"unstable".  Rollouts and spurious equilibria are direct evidence of failure.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from ..core.params import Integer, Real, check
from ..core.types import ArrayLike, Field
from ..data.demos import Demos
from ..model.gmm import GMM
from ..model.lyapunov import check_metric, fraction_away
from ..simulate.field import as_field
from ..simulate.ivp import extend
from ..simulate.plan import RolloutResult
from ..simulate.rollout import budgeted_settings, rollout
from .certificate import certificate, data_box, extent_radius
from .evidence import (
    box_around,
    box_samples,
    eig_summary,
    find_equilibria,
    jacobian_function,
    root_seeds,
    sobol_unit,
    speed_spikes,
    sphere_samples,
    vdot_stats,
    worth_extending,
)
from .reproduction import describe_poor, reproduction_check
from .stiffness import speed_and_stiffness
from .tolerances import (
    ATTRACTOR_EQ_TOL_REL,
    ROLLOUT_EXTEND_FACTOR,
    ROLLOUT_MAX_STEPS,
    ROLLOUT_TIME_FACTOR,
    ROLLOUT_TOL_REL,
    SPEED_SPIKE_FACTOR,
)
from .verdict import Check, VerificationReport


def verify(model_or_field: GMM | Field, demos: Demos | None = None, *, attractor: ArrayLike | None = None,
           margin: float = 0.0, n_vdot_samples: int = 100_000, box_scale: float = 3.0,
           far_scale: float = 100.0, n_random_starts: int = 64, seed: int = 0, rollouts: bool = True,
           P: ArrayLike | None = None, control_period: float | None = None) -> VerificationReport:
    """Verify the stability of a GMM (certificate + sampled checks) or any vector field.

    The Lyapunov function is the GMM's own, ``V = e^T P e`` with ``P = model.metric``; for a
    plain field, ``P`` gives it (the identity if not given).

    Parameters
    ----------
    model_or_field : GMM or callable
        A GMM, or ``f(X: (n, d)) -> (n, d)`` (then ``attractor`` is required).
    demos : Demos, optional
        Sets the data extent box (else the model's ``mu_x +- 3 sqrt(diag Sigma_x)``), the
        demo starts of the rollouts and their time limit.
    attractor : array_like, shape (n_dims,), optional
        Defaults to the model's attractor.
    margin : float
        Condition (b) requires ``Vdot <= -margin V`` per component (1/time, user units): the
        largest generalised eigenvalue of ``(P A_k + A_k^T P, P)`` at most ``-margin``; with 0,
        strict negativity beyond ``NEGDEF_TOL_REL``.
    n_vdot_samples : int
        ``Vdot`` samples in the box (grid for d = 2, Sobol otherwise); the far spheres get
        ``n_vdot_samples // 10`` each (``n_samples`` is the training points' count elsewhere).
    box_scale, far_scale : float
        Sample box = data box enlarged ``box_scale`` times about its centre; far spheres at
        ``sqrt(far_scale)`` and ``far_scale`` times the extent radius around ``xi*``.
    n_random_starts : int
        Rollout starts drawn (Sobol) in the sample box, besides the demo starts.
    seed : int
    rollouts : bool
        Run the rollout and spurious-equilibrium checks.
    P : array_like, shape (n_dims, n_dims), optional
        The Lyapunov metric for the sampled checks of a plain vector field (a GMM uses its own).
    control_period : float, optional
        The step (time units of the data) a controller integrates the model with: explicit
        Euler must be stable at it over the data box; default the demos' median sample interval.

    Returns
    -------
    VerificationReport
    """
    t_all = time.perf_counter()
    is_gmm, attractor, P = _check_verify_inputs(model_or_field, demos, attractor, margin, box_scale,
                                                far_scale, P)
    n_vdot_samples = check("n_vdot_samples", n_vdot_samples, Integer(16))
    n_random_starts = check("n_random_starts", n_random_starts, Integer(0))
    f = as_field(model_or_field)
    probe = _probe(f, attractor)
    lo, hi = data_box(model_or_field, demos, attractor)
    length = extent_radius(lo, hi, attractor)
    blo, bhi = box_around(lo, hi, box_scale)
    extent = {"data_lo": lo, "data_hi": hi, "box_lo": blo, "box_hi": bhi, "radius": length,
              "far_radii": [math.sqrt(far_scale) * length, far_scale * length]}

    checks, components, timings = [], [], {}
    t0 = time.perf_counter()
    if is_gmm:
        checks, components = certificate(model_or_field, attractor, float(margin), length)
    certified = is_gmm and all(c.passed for c in checks)
    timings["certificate"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    Xbox = box_samples(blo, bhi, n_vdot_samples, seed)
    vdot, speeds = _vdot_evidence(f, Xbox, attractor, length, P, extent["far_radii"],
                                  max(n_vdot_samples // 10, 16), seed)
    finite = speeds[np.isfinite(speeds)]
    median = float(np.median(finite)) if finite.size else 0.0
    speed = median if median > 0 else 1.0
    checks += _vdot_checks(vdot, float(np.linalg.norm(probe[0])), speed)
    attractor_jacobian = eig_summary(jacobian_function(f, length)(attractor[None])[0])
    timings["vdot"] = time.perf_counter() - t0

    roll_stats, spurious, result = {}, [], None
    if rollouts:
        t0 = time.perf_counter()
        roll_stats, spurious, result, roll_checks = _rollout_evidence(
            f, demos, (blo, bhi), Xbox, speeds, attractor, length, far_scale, speed,
            n_random_starts, seed)
        checks += roll_checks
        timings["rollouts"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    quality = _quality_evidence(f, demos, extent, attractor, seed, control_period, result,
                                roll_stats.get("n_demo", 0), rollouts)
    timings["speed_and_reproduction"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_all
    settings = {"margin": float(margin), "n_vdot_samples": n_vdot_samples, "box_scale": box_scale,
                "far_scale": far_scale, "n_random_starts": n_random_starts, "seed": seed,
                "rollouts": rollouts, "median_speed": speed, "control_period": control_period}
    if demos is not None:
        settings["training_samples_away"] = _samples_away(demos, attractor, P)
    return VerificationReport(certified, is_gmm, checks, components, vdot, roll_stats, spurious,
                              attractor, attractor_jacobian, extent, settings, timings, result, P,
                              **quality)


def _quality_evidence(f, demos, extent, attractor, seed, control_period, result, n_demo,
                      rollouts) -> dict:
    """What a stable model may still get wrong: speed spikes, stiffness, reproduction; the
    :class:`VerificationReport` fields ``speed_check``, ``stiffness``, ``reproduction``, ``warnings``."""
    spikes = speed_spikes(f, demos, result, n_demo)
    length = extent["radius"]
    stiff = speed_and_stiffness(f, extent["data_lo"], extent["data_hi"], demos, length, seed,
                                control_period)
    repro = (reproduction_check(f, demos, attractor, length, seed=seed)
             if demos is not None and rollouts else None)
    warnings = _speed_warnings(spikes) + stiff["flags"]
    if repro is not None and not repro["ok"]:
        warnings.append("reproduction poor: " + describe_poor(repro))
    return {"speed_check": spikes, "stiffness": stiff, "reproduction": repro, "warnings": warnings}


def _probe(f, attractor: np.ndarray) -> np.ndarray:
    """``f(xi*)``, shape (1, d), or :class:`InputError` if the field returns another shape."""
    d = attractor.shape[0]
    probe = np.asarray(f(attractor[None]), dtype=float)
    if probe.shape != (1, d):
        raise InputError(f"Expected the field to return shape (n, {d}) for X of shape (1, {d}), "
                         f"got {probe.shape}")
    return probe


def _rollout_evidence(f, demos, box, Xbox, speeds, attractor, length, far_scale, speed,
                      n_random_starts, seed) -> tuple:
    """Rollouts from the demo and box starts, and the spurious equilibria near where they end:
    ``(stats, equilibria, RolloutResult, checks)``."""
    starts, nd = _rollout_starts(demos, *box, n_random_starts, seed, attractor.shape[0])
    result = _run_rollouts(f, starts, attractor, demos, length, far_scale, speed)
    seeds = root_seeds(f, result, Xbox, speeds, attractor, length)
    spurious = find_equilibria(f, seeds, attractor, length, speed)
    return (_rollout_stats(result, starts, nd), spurious, result,
            _rollout_checks(result, nd, spurious))


def _speed_warnings(spikes: dict | None) -> list:
    if spikes is None or not spikes["flagged"]:
        return []
    return [f"speed {spikes['max_speed']:.4g} {spikes['where']} is {spikes['ratio']:.3g}x the demos' "
            f"peak speed {spikes['demo_peak_speed']:.4g} (flagged above {SPEED_SPIKE_FACTOR:g}x)"]


def _samples_away(demos: Demos, attractor: np.ndarray, P: np.ndarray) -> dict:
    """Training samples with ``e^T P xidot > 0``, with the model's ``P`` and with ``P = I``."""
    E = demos.X - attractor
    return {"fraction_away": fraction_away(E, demos.Xd, P),
            "fraction_away_identity": fraction_away(E, demos.Xd, np.eye(E.shape[1]))}


def _check_verify_inputs(model_or_field, demos, attractor, margin, box_scale, far_scale, P):
    """Validated ``(is_gmm, attractor, P)``."""
    is_gmm = isinstance(model_or_field, GMM)
    if not is_gmm and not callable(model_or_field):
        raise InputError(f"Expected a GMM or a callable f(X) -> Xd, got {type(model_or_field).__name__}")
    attractor = _verify_attractor(model_or_field, attractor, is_gmm)
    d = attractor.shape[0]
    check("margin (1/time)", margin, Real(0))
    check("box_scale", box_scale, Real(1))
    check("far_scale", far_scale, Real(1))
    if demos is not None:
        if not isinstance(demos, Demos):
            raise InputError(f"Expected demos as a Demos object, got {type(demos).__name__}")
        if demos.n_dims != d:
            raise InputError(f"Expected demos with {d} dimensions like the attractor, got {demos.n_dims}")
    if is_gmm:
        if P is not None:
            raise InputError("Expected P=None for a GMM (it carries its own metric), got a matrix")
        return True, attractor, model_or_field.metric
    return False, attractor, np.eye(d) if P is None else check_metric(P, d, "P")


def _verify_attractor(model_or_field, attractor, is_gmm: bool) -> np.ndarray:
    if attractor is None:
        if not is_gmm:
            raise InputError("Expected attractor with shape (n_dims,) for a plain vector field, got None")
        attractor = model_or_field.attractor
    attractor = as_array("attractor", attractor, 1, "(n_dims,)")
    if is_gmm and model_or_field.n_dims != attractor.shape[0]:
        raise InputError(f"Expected attractor with shape ({model_or_field.n_dims},), got "
                         f"({attractor.shape[0]},)")
    return attractor


def _vdot_evidence(f, Xbox, attractor, length, P, far_radii, n_far, seed) -> tuple[dict, np.ndarray]:
    """``Vdot / V`` statistics in the box and on the two far spheres; speeds in the box."""
    vdot = {}
    vdot["box"], Fbox = vdot_stats(f, Xbox, attractor, length, P)
    for i, (label, r) in enumerate(zip(("far_sqrt", "far"), far_radii, strict=True)):
        # each sphere its own seed: independent directions, not the same ones scaled
        vdot[label], _ = vdot_stats(f, sphere_samples(attractor, r, n_far, seed + 101 * (i + 1)),
                                    attractor, length, P)
    return vdot, np.linalg.norm(Fbox, axis=1)


def _vdot_checks(vdot: dict, f_star: float, speed: float) -> list:
    """Checks of the sampled evidence: ``f(xi*) = 0`` and no positive ``Vdot`` sample."""
    checks = [Check("attractor_equilibrium", f_star, ATTRACTOR_EQ_TOL_REL * speed,
                    f_star <= ATTRACTOR_EQ_TOL_REL * speed, "|f(xi*)| vs median speed in the box")]
    for label, st in vdot.items():
        checks.append(Check(f"vdot_{label}", st["max_ratio"], 0.0, st["n_positive"] == 0,
                            f"max Vdot/V over {st['n']} samples; {st['n_positive']} positive"))
    return checks


def _rollout_starts(demos, blo, bhi, n_random, seed, d) -> tuple[np.ndarray, int]:
    """Demo starts then Sobol starts in the sample box; the count of demo starts."""
    demo_starts = (np.array([dm.positions[0] for dm in demos.demos]) if demos is not None
                   else np.zeros((0, d)))
    rand = blo + (bhi - blo) * sobol_unit(n_random, d, seed + 2) if n_random else np.zeros((0, d))
    starts = np.vstack([demo_starts, rand])
    if starts.shape[0] == 0:
        starts = blo + (bhi - blo) * sobol_unit(8, d, seed + 2)
    return starts, demo_starts.shape[0]


def _run_rollouts(f, starts, attractor, demos, length, far_scale, speed) -> RolloutResult:
    horizon = None if demos is None else ROLLOUT_TIME_FACTOR * demos.longest_duration
    dt, max_time = budgeted_settings(f, starts, attractor, horizon, ROLLOUT_MAX_STEPS)
    result = rollout(f, starts, attractor=attractor, dt=dt, max_time=max_time,
                     tol=ROLLOUT_TOL_REL * length, divergence_factor=10 * far_scale)
    return extend(f, result, attractor, ROLLOUT_EXTEND_FACTOR * max_time,
                  which=worth_extending(result, f, speed))


def _rollout_stats(result: RolloutResult, starts: np.ndarray, nd: int) -> dict:
    conv = result.converged
    return {
        "n_demo": nd, "demo_converged": int(conv[:nd].sum()), "n_random": int(len(conv) - nd),
        "random_converged": int(conv[nd:].sum()), "diverged": int(result.diverged.sum()),
        "stalled": int(result.stalled.sum()), "dt": result.dt, "max_time": result.max_time,
        "tol": result.tol, "divergence_radius": result.divergence_radius,
        "starts": starts, "converged": conv, "diverged_mask": result.diverged,
        "final_distance": result.final_distance,
    }


def _rollout_checks(result: RolloutResult, nd: int, spurious: list) -> list:
    """Direct evidence: every start converges, none diverges, no equilibrium but ``xi*``."""
    conv = result.converged
    checks = []
    if nd:
        checks.append(Check("rollouts_demo_starts", float(conv[:nd].mean()), 1.0,
                            bool(conv[:nd].all()), f"fraction of {nd} demo starts converged"))
    if len(conv) > nd:
        checks.append(Check("rollouts_random_starts", float(conv[nd:].mean()), 1.0,
                            bool(conv[nd:].all()),
                            f"fraction of {len(conv) - nd} random box starts converged"))
    checks.append(Check("rollouts_diverged", float(result.diverged.sum()), 0.0,
                        not result.diverged.any(), "rollouts leaving the divergence radius"))
    checks.append(Check("spurious_equilibria", float(len(spurious)), 0.0, not spurious,
                        "equilibria other than xi* (root finder from rollout end points)"))
    return checks
