"""Second-order SEDS (paper Section V.C, eq. 24-25): learning on the state ``xi = [x; v]``.

A second-order motion ``a = g(x, v)`` is learned as a first-order SEDS on the ``2 d``
dimensional state ``xi = [x; v]`` with target ``[x*; 0]``, the paper's way: the whole field
``xidot = f(xi)`` is free, with no ``xdot = v`` constraint (imposing it makes the top-left
block of ``A_k + A_k^T`` zero, and condition (b) impossible).  The ``x``-rows of ``f`` only
approximate ``v``.  What is run is what is certified: rollouts integrate the learned ``2 d``
field from ``(x0, v0)``, positions are its first ``d`` coordinates, and the verification checks
that field in user units.

Around the first-order learner, :class:`BlockScaling` scales the position and the velocity
block of the state by one scalar each before the fit (a linear change of coordinates) and maps
the model back, its Lyapunov metric with it (``P_user = S^-1 P S^-1``), so the verification
checks the field in user units.  The velocity block's scalar is a multiple of the RMS speed
(``FitConfig.velocity_scales``); :mod:`seds_casadi.fit.state_candidates` fits at several and
keeps the one whose rollouts reproduce the demos best.  The state demos are
:mod:`seds_casadi.data.states`; rollouts from ``(x0, v0)`` are :mod:`seds_casadi.simulate.states`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.log import quiet
from ..core.params import Options, Real, check
from ..data.states import split_state
from ..model.gmm import GMM
from ..model.lyapunov import check_metric, normalize_metric
from .config import VELOCITY_SCALES, FitConfig
from .multistart import FitOutcome
from .selection import fit_seds

SCALINGS = ("blocks", "joint")
"""``"blocks"``: one scalar for ``x`` and one for ``v`` (default); ``"joint"``: the
first-order learner's one scalar for the whole state, as for any first-order state."""
VELOCITY_SCALE = VELOCITY_SCALES[0]
"""``s_v`` over the RMS speed.  With ``P = I`` in the scaled state, ``V = |x - x*|^2 / s_x^2 +
|v|^2 / s_v^2``: the ratio ``s_v / s_x`` is the rate of the spring toward the target that
condition (b) leaves a component whose ``x``-rows are ``xdot = v`` (see :class:`BlockScaling`),
and the MSE weighs the ``v``-rows' errors by ``(s_x / s_v)^2`` against the ``x``-rows'.  At 1
(the RMS speed) that spring is about ``3 / T`` for a motion of duration ``T``: the rollouts
crawl, spiral into the target or cut the loop.  Measured with SEDS-MSE, K = 6, one start, on
60 random loop tasks (``data.loop_tasks``, seeds 0-59; benchmarks/bench_loops.py's success
test): 1: 15, 4: 26, 8: 31, 16: 32 tasks of 60; on seeds 0-19 also 0.5: 2, 2: 6, 6: 12, 11: 8,
32: 10 of 20.  Which scale wins varies from task to task (nonconvex fits); past about 16 the
responsibilities hardly see ``v`` and more rollouts cut the loop.  :func:`fit_state_demos`
tries several (``FitConfig.velocity_scales``)."""


# ------------------------------------------------------------------------ scaling
@dataclass(frozen=True)
class BlockScaling:
    """``z = S^-1 (xi - xi*)`` with ``S = diag(s_x I_d, s_v I_d)``: one scalar per block.

    The first-order learner scales its whole state by one scalar (docs/theory.md 1), which
    keeps ``x`` and ``v`` in their user ratio; for a loop ``|v| ~ omega |x|`` makes ``A_k``
    far from skew in those units and ``P = I`` then forces heavy damping.  A per-block
    scaling is a linear change of coordinates: a model certified in ``z`` with ``P`` is
    certified in user units with ``P_user = S^-1 P S^-1`` (normalised), at the same margin
    (``V`` is the same function).

    The ratio ``rho = s_v / s_x`` (1/time) is not neutral.  A component whose ``x``-rows are
    ``xdot = v`` has, in ``z``, ``A_xx = 0`` and ``A_xv = rho I``; condition (b) with ``P = I``
    then needs the off-diagonal block of ``A + A^T`` to vanish, ``A_vx = -rho I``: in user
    units ``vdot = -rho^2 (x - x*) + A_vv v``, a spring toward the target whose stiffness the
    scaling fixes, with only the damping ``A_vv`` free.  SEDS-Likelihood keeps ``xdot = v``
    (those rows are exact in the data, their conditional variance sits at the covariance
    floor, so any error there costs ~1/floor), so its components are such springs: measured
    on random loop tasks with ``rho`` the RMS ratio (about ``3 / T``), ``A_vx = -rho I`` within
    a few percent on the heavy components, 1-2% error on the ``x``-rows against 18-29% on the
    ``v``-rows (the loop's acceleration points at the loop's centre, not the target), and an
    approach to the target at the damping's rate, 0.04-1.8 / T: the crawl.  SEDS-MSE gives up
    ``xdot = v`` (10-23% ``x``-row error) to bend the ``v``-rows; :data:`VELOCITY_SCALE`
    sets ``rho`` for it.

    Parameters
    ----------
    center : ndarray, shape (2 d,)
        The target ``[x*; 0]``.
    scale : ndarray, shape (2 d,)
        ``s_x`` repeated ``d`` times, then ``s_v`` repeated ``d`` times.
    """

    center: np.ndarray
    scale: np.ndarray

    @classmethod
    def from_data(cls, X: np.ndarray, attractor: np.ndarray,
                  velocity_scale: float = VELOCITY_SCALE) -> BlockScaling:
        """``s_x`` = RMS per-axis distance of ``x`` to ``x*``, ``s_v`` = ``velocity_scale``
        times the RMS per-axis speed.

        Parameters
        ----------
        X : ndarray, shape (n_samples, 2 d)
            States ``[x; v]``.
        attractor : ndarray, shape (2 d,)
        velocity_scale : float
            :data:`VELOCITY_SCALE` by default; 1 is the RMS speed itself.
        """
        check("velocity_scale", velocity_scale, Real(0, strict=True))
        x, v = split_state(X - attractor)
        d = x.shape[1]
        s_x, s_v = (float(np.sqrt(np.mean(np.sum(y**2, axis=1)) / d)) for y in (x, v))
        s_v *= velocity_scale
        s = np.concatenate([np.full(d, s_x if s_x > 0 else 1.0), np.full(d, s_v if s_v > 0 else 1.0)])
        return cls(np.asarray(attractor, float).copy(), s)

    @classmethod
    def identity(cls, attractor: np.ndarray) -> BlockScaling:
        """No scaling (the target moved to the origin only): ``"joint"``."""
        a = np.asarray(attractor, float)
        return cls(a.copy(), np.ones_like(a))

    def data(self, X: np.ndarray, Xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scaled states and derivatives, each (n, 2 d)."""
        return (X - self.center) / self.scale, Xd / self.scale

    def target(self) -> np.ndarray:
        """The target in scaled units: the origin."""
        return np.zeros_like(self.center)

    def metric_to_scaled(self, P: np.ndarray) -> np.ndarray:
        """A user-unit metric ``P`` as the scaled one, ``S P S`` (normalised, ``trace = 2 d``)."""
        return normalize_metric(P * np.outer(self.scale, self.scale))

    def model_to_scaled(self, model: GMM) -> GMM:
        """A user-unit model in the fit's coordinates (the inverse of :meth:`model_to_user`),
        with ``P = S P_user S``; e.g. a warm start's initial model."""
        D = model.n_dims
        s = 1.0 / np.concatenate([self.scale, self.scale])
        means = model.means.copy()
        means[:, :D] -= self.center
        cov = model.covariances * np.outer(s, s)[None]
        cov = 0.5 * (cov + np.transpose(cov, (0, 2, 1)))
        return GMM(model.priors, means * s, cov, (model.attractor - self.center) / self.scale,
                   dict(model.meta), self.metric_to_scaled(model.metric))

    def model_to_user(self, model: GMM) -> GMM:
        """A model fitted on :meth:`data` in user units, with ``P_user = S^-1 P S^-1``."""
        D = model.n_dims
        s = np.concatenate([self.scale, self.scale])
        means = model.means * s
        means[:, :D] += self.center
        cov = model.covariances * np.outer(s, s)[None]
        cov = 0.5 * (cov + np.transpose(cov, (0, 2, 1)))
        P = normalize_metric(model.metric / np.outer(self.scale, self.scale))
        user = GMM(model.priors, means, cov, model.attractor * self.scale + self.center,
                   dict(model.meta), P)
        # Re-impose (a), b_k = -A_k xi*, with A_k as the stored covariances define it.
        A, _ = user.linear_systems()
        means[:, D:] = np.einsum("kij,kj->ki", A, means[:, :D] - user.attractor)
        return GMM(user.priors, means, user.covariances, user.attractor, user.meta, user.metric)


def fit_states(X, Xd, attractor, config: FitConfig, *, scaling: str = "blocks", log=quiet,
               log_dir: Path | None = None, init_model: GMM | None = None,
               velocity_scale: float | None = None) -> FitOutcome:
    """A second-order SEDS: a first-order SEDS on the states, in :class:`BlockScaling` units.

    Parameters
    ----------
    X, Xd : ndarray, shape (n_samples, 2 d)
        States ``[x; v]`` and derivatives ``[v; a]``.
    attractor : ndarray, shape (2 d,)
    config : FitConfig
        Its ``lyapunov``, when a matrix, is in user units.
    scaling : {"blocks", "joint"}
        ``"joint"`` fits in user units (the learner's own single scalar only).
    log : callable
    log_dir : Path, optional
    init_model : GMM, optional
        A warm start, in user units.
    velocity_scale : float, optional
        ``"blocks"``: ``s_v`` over the RMS speed; None: ``config.velocity_scales[0]``.

    Returns
    -------
    FitOutcome
        ``result.model`` in user units with ``order = 2`` and its metric mapped back; the
        solver's own figures (``lambda_max``, minors) are in the fit's coordinates.
    """
    check("scaling", scaling, Options(SCALINGS))
    scale = config.velocity_scales[0] if velocity_scale is None else velocity_scale
    sc = (BlockScaling.from_data(X, attractor, scale) if scaling == "blocks"
          else BlockScaling.identity(attractor))
    if not isinstance(config.lyapunov, str):
        config = config.replace(lyapunov=sc.metric_to_scaled(
            check_metric(config.lyapunov, X.shape[1], "lyapunov")))
    Xs, Xds = sc.data(X, Xd)
    start = None if init_model is None else sc.model_to_scaled(init_model)
    outcome = fit_seds(Xs, Xds, sc.target(), config, log=log, log_dir=log_dir, init_model=start)
    user = dataclasses.replace(sc.model_to_user(outcome.result.model), order=2)
    user = dataclasses.replace(user, meta=dict(user.meta, order=2, state_scaling=scaling,
                                               state_scale=sc.scale.tolist()))
    outcome.result = dataclasses.replace(outcome.result, model=user)
    return outcome
