"""What the rollout refinement (:mod:`seds_casadi.fit.rollout_fit`) checks before it builds
anything: its options, the demos (each named by its index) and a certified start."""

from __future__ import annotations

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from ..core.params import Integer, Options, Real, check
from ..data.demos import Demo, Demos
from ..model.gmm import GMM
from ..nlp.rollout import ROLLOUT_HESSIANS, ROLLOUT_VARIABLES
from ..nlp.settings import SOLVERS
from ..nlp.shooting import INTEGRATORS
from ..verification.certificate import is_certified
from .solve import certificate


def check_options(margin, velocity_weight, subsample, horizon, stride, integrator, hessian,
                  solver, variables) -> dict:
    """The refinement's options, each checked by name, as plain values."""
    return {"margin": float(check("margin", margin, Real(0))),
            "velocity_weight": float(check("velocity_weight", velocity_weight, Real(0))),
            "subsample": int(check("subsample", subsample, Integer(1))),
            "horizon": None if horizon is None else int(check("horizon", horizon, Integer(1))),
            "stride": None if stride is None else int(check("stride", stride, Integer(1))),
            "integrator": check("integrator", integrator, Options(INTEGRATORS)),
            "hessian": check("hessian", hessian, Options(ROLLOUT_HESSIANS)),
            "solver": check("solver", solver, Options(SOLVERS)),
            "variables": check("variables", variables, Options(ROLLOUT_VARIABLES))}


def check_demos(demos, model: GMM) -> list:
    """``[(positions, velocities, times)]`` of every demo, each checked, named by its index."""
    if not isinstance(model, GMM):
        raise InputError(f"Expected start_model as a GMM, got {type(model).__name__}")
    if isinstance(demos, Demos):
        scale = 1.0 + float(np.abs(model.attractor).max())
        if demos.n_dims == model.n_dims and \
                np.abs(demos.target - model.attractor).max() > 1e-9 * scale:
            raise InputError(f"Expected the demos' target {demos.target.tolist()} to be the start "
                             f"model's attractor {model.attractor.tolist()}")
        demos = demos.demos
    if isinstance(demos, (Demo, np.ndarray)) or not hasattr(demos, "__len__") or not len(demos):
        raise InputError(f"Expected demos as a Demos or a non-empty sequence of demos, got "
                         f"{type(demos).__name__}")
    return [check_demo(i, demo, model.n_dims) for i, demo in enumerate(demos)]


def check_demo(i: int, demo, d: int) -> tuple:
    """One demo's ``(positions (n, d), velocities (n, d), times (n,))``; the message names it."""
    if isinstance(demo, Demo):
        demo = (demo.positions, demo.velocities, demo.times)
    if not isinstance(demo, (tuple, list)) or len(demo) != 3:
        raise InputError(f"demo {i}: expected a Demo or (positions, velocities, times), got "
                         f"{type(demo).__name__}")
    if demo[2] is None:
        raise InputError(f"demo {i}: expected time stamps, got none")
    try:
        pos = as_array("positions", demo[0], 2, f"(n_steps, {d})")
        vel = as_array("velocities", demo[1], 2, f"(n_steps, {d})")
        t = as_array("times", demo[2], 1, "(n_steps,)")
    except InputError as exc:
        raise InputError(f"demo {i}: {exc}") from None
    if pos.shape[1] != d or vel.shape != pos.shape or t.shape != (pos.shape[0],):
        raise InputError(f"demo {i}: expected positions and velocities (n_steps, {d}) and times "
                         f"(n_steps,), got {pos.shape}, {vel.shape} and {t.shape}")
    if pos.shape[0] < 2:
        raise InputError(f"demo {i}: expected at least 2 samples, got {pos.shape[0]}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        j = int(np.argmax(steps <= 0))
        raise InputError(f"demo {i}: expected strictly increasing times, got {t[j]:g} then "
                         f"{t[j + 1]:g} at samples {j} and {j + 1}")
    return pos, vel, t


def check_start(model: GMM, margin: float) -> None:
    """Refuses a start model that the certificate does not pass at ``margin``."""
    if not is_certified(model, margin):
        lam = certificate(model, margin)["lambda_max"]
        raise InputError(f"Expected a start model certified for margin {margin:g}, got "
                         f"generalised rates {np.round(lam, 6).tolist()} (each must be <= "
                         f"-{margin:g})")
