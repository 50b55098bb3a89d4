"""What the verification finds: one :class:`Check` per condition or piece of evidence, and the
:class:`VerificationReport` with its verdict, statement and ``verify.json`` form."""

from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass, field

import numpy as np

from ..core.exceptions import QualityWarning
from ..core.fileio import jsonable
from ..model.lyapunov import condition_number, describe, is_identity
from ..simulate.plan import RolloutResult
from .reproduction import describe_poor
from .tolerances import TOLERANCES

VERDICT_CERTIFIED = "certified globally asymptotically stable (Theorem 1)"
VERDICT_CERTIFIED_METRIC = ("certified globally asymptotically stable (Theorem 1 with the "
                            "learned Lyapunov metric P)")


@dataclass
class Check:
    """One verification check: ``passed`` iff ``value`` meets ``threshold`` (see ``detail``).

    Parameters
    ----------
    name : str
    value, threshold : float or None
    passed : bool
    detail : str
        What was compared.
    kind : {"certificate", "sampled"}
        Theorem 1, or evidence only.
    """

    name: str
    value: float | None
    threshold: float | None
    passed: bool
    detail: str = ""
    kind: str = "sampled"  # "certificate" (Theorem 1) or "sampled" (evidence only)


@dataclass
class VerificationReport:
    """Result of :func:`~seds_casadi.verification.verify.verify`; ``to_dict`` is what ``verify.json`` holds.

    Parameters
    ----------
    certified, is_gmm : bool
    checks : list of Check
    components : list of dict
        The certificate's table.
    vdot, rollouts : dict
        Sampled evidence.
    spurious_equilibria : list of dict
    attractor : ndarray, shape (d,)
    attractor_jacobian, extent, settings : dict
    timings : dict
        Seconds per stage.
    rollout_result : RolloutResult, optional
    metric : ndarray, shape (d, d), optional
        The ``P`` of the checks (default: the identity).
    metric_search : dict, optional
        ``verify --lyapunov search``'s outcome.
    speed_check : dict, optional
        Peak speeds against the demos', between training points and along the demo rollouts.
    stiffness : dict, optional
        Peak speed and Jacobian spectral radius over the data box
        (:func:`~seds_casadi.verification.stiffness.speed_and_stiffness`).
    reproduction : dict, optional
        Rollouts from the demos' starts and near them
        (:func:`~seds_casadi.verification.reproduction.reproduction_check`).
    warnings : list of str
    """

    certified: bool
    is_gmm: bool
    checks: list
    components: list
    vdot: dict
    rollouts: dict
    spurious_equilibria: list
    attractor: np.ndarray
    attractor_jacobian: dict
    extent: dict
    settings: dict
    timings: dict = field(default_factory=dict)
    rollout_result: RolloutResult | None = field(default=None, repr=False)
    metric: np.ndarray | None = None
    metric_search: dict | None = None
    speed_check: dict | None = None
    stiffness: dict | None = None
    reproduction: dict | None = None
    warnings: list = field(default_factory=list)

    def __post_init__(self):
        if self.metric is None:  # the paper's V = |e|^2
            self.metric = np.eye(np.asarray(self.attractor).shape[0])

    @property
    def lyapunov_summary(self) -> dict:
        """``V`` used, ``P``, its condition number and, with demos, the fraction of training
        samples with ``e^T P xidot > 0`` (motion no model certified by this ``V`` can follow)."""
        identity = is_identity(self.metric)
        return {"description": describe(self.metric),
                "P": None if identity else self.metric.tolist(),
                "condition_number": 1.0 if identity else condition_number(self.metric),
                **self.settings.get("training_samples_away", {}), "search": self.metric_search}

    @property
    def verdict(self) -> str:
        """``"certified"`` or ``"not certified"``; :attr:`statement` says it in words."""
        return "certified" if self.certified else "not certified"

    @property
    def reproduces(self) -> bool | None:
        """Whether every demo is reproduced (None: not checked, e.g. without demos)."""
        return None if self.reproduction is None else bool(self.reproduction["ok"])

    @property
    def poor_demos(self) -> list:
        """The numbers (from 0) of the demos reproduced poorly."""
        return [] if self.reproduction is None else list(self.reproduction["poor"])

    @property
    def failed_checks(self) -> list:
        return [c for c in self.checks if not c.passed]

    @property
    def statement(self) -> str:
        """One precise sentence: what was proven, or what evidence was found."""
        if self.certified:
            text = VERDICT_CERTIFIED if is_identity(self.metric) else VERDICT_CERTIFIED_METRIC
            if self.poor_demos:
                text += "; reproduction poor on demos " + ", ".join(map(str, self.poor_demos))
            others = [w for w in self.warnings if not w.startswith("reproduction poor")]
            return text + "".join(f"; warning: {w}" for w in others)
        failed = [c for c in self.failed_checks if c.kind == "sampled"]
        if not self.is_gmm:
            head = "not certified (a plain vector field has no Theorem 1 certificate)"
        else:
            bad = sorted({c.name.split("[")[0] for c in self.failed_checks if c.kind == "certificate"})
            head = f"not certified: Theorem 1 fails ({', '.join(bad)})"
        tail = "".join(f"; warning: {w}" for w in self.warnings)
        if failed:
            return head + "; counter-evidence: " + ", ".join(c.name for c in failed) + tail
        return head + "; sampled checks: no counter-evidence found, not certified" + tail

    @property
    def quality_lines(self) -> list:
        """One line per way the model fails its users while it may be certified: poor
        reproduction (naming the demos), speed or stiffness past the thresholds."""
        lines = []
        if self.poor_demos:
            head = "certified" if self.certified else "not certified"
            lines.append(f"{head}; reproduction poor on demos {', '.join(map(str, self.poor_demos))}: "
                         + describe_poor(self.reproduction))
        lines += [w for w in self.warnings if not w.startswith("reproduction poor")]
        return lines

    def warn(self) -> None:
        """Issue each of :attr:`quality_lines` as a :class:`~seds_casadi.core.exceptions.QualityWarning`."""
        for line in self.quality_lines:
            warnings.warn(line, QualityWarning, stacklevel=2)

    def summary(self) -> str:
        """A few human-readable lines."""
        lines = [f"Verdict: {self.statement}", f"Lyapunov function: {describe(self.metric)}"]
        if self.metric_search is not None:
            lines.append(f"Metric search: {self.metric_search['message']}")
        if self.components:
            worst = max(self.components, key=lambda c: c["sym_eig_max"])
            what = "lambda_max(A+A^T)" if is_identity(self.metric) else "lambda_max(PA+A^TP, P)"
            lines.append(f"Components: {len(self.components)}; max {what} = "
                         f"{worst['sym_eig_max']:.4g} (component {worst['k']}); Hurwitz: "
                         f"{sum(c['hurwitz'] for c in self.components)}/{len(self.components)}")
        for where, st in self.vdot.items():
            lines.append(f"Vdot ({where}, {st['n']} samples): max Vdot/V = {st['max_ratio']:.4g}, "
                         f"{100 * st['fraction_positive']:.3g}% positive")
        if self.rollouts:
            r = self.rollouts
            lines.append(f"Rollouts: demo starts {r['demo_converged']}/{r['n_demo']} converged, "
                         f"random starts {r['random_converged']}/{r['n_random']}, "
                         f"{r['diverged']} diverged, {r['stalled']} stalled")
        lines.append(f"Spurious equilibria: {len(self.spurious_equilibria)}")
        sc = self.speed_check
        if sc is not None:
            lines.append(f"Peak speed: {sc['max_speed']:.4g} ({sc['where']}), {sc['ratio']:.3g}x the "
                         f"demos' peak {sc['demo_peak_speed']:.4g}" + (" (flagged)" if sc["flagged"] else ""))
        st = self.stiffness
        if st is not None:
            lines.append(f"Data box: peak speed {st['peak_speed']:.4g}"
                         + (f" ({st['peak_ratio']:.3g}x the demos')" if st["peak_ratio"] is not None else "")
                         + f", Jacobian spectral radius {st['spectral_radius']:.4g} 1/time, explicit "
                         f"Euler stable up to step {st['euler_step_max']:.3g}")
        if self.reproduction is not None:
            rows = self.reproduction["demos"]
            lines.append(f"Reproduction: {sum(not r['poor'] for r in rows)}/{len(rows)} demos good"
                         + ("" if self.reproduction["ok"] else
                            " (poor: " + ", ".join(map(str, self.poor_demos)) + ")"))
        lines += [f"Warning: {w}" for w in self.warnings]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-serialisable dictionary (finite numbers or None)."""
        out = {
            "format": "seds-casadi/verify@1",
            "verdict": self.verdict,
            "statement": self.statement,
            "certified": self.certified,
            "is_gmm": self.is_gmm,
            "attractor": self.attractor,
            "lyapunov": self.lyapunov_summary,
            "checks": [asdict(c) for c in self.checks],
            "components": self.components,
            "vdot": self.vdot,
            "rollouts": self.rollouts,
            "spurious_equilibria": self.spurious_equilibria,
            "speed_check": self.speed_check,
            "stiffness": self.stiffness,
            "reproduction": self.reproduction,
            "reproduces": self.reproduces,
            "warnings": self.warnings,
            "attractor_jacobian": self.attractor_jacobian,
            "extent": self.extent,
            "settings": self.settings,
            "tolerances": TOLERANCES,
            "timings": self.timings,
        }
        return jsonable(out)
