"""Exceptions and warnings raised by seds_casadi.

Each error subclasses a builtin as well, so callers may catch ``ValueError`` for bad
input or ``RuntimeError`` for solver trouble without importing this module.
"""

from __future__ import annotations


class SEDSError(Exception):
    """Base class of every error raised on purpose by seds_casadi."""


class InputError(SEDSError, ValueError):
    """User input (arrays, demonstrations, options) is malformed."""


class ProblemFileError(InputError):
    """A TOML problem file is malformed; the message names file, section and key."""


class ModelFileError(InputError):
    """A model JSON file is malformed; the message names the file and the field."""


class NotFittedError(InputError, AttributeError):
    """An estimator was used before ``fit``.

    Like scikit-learn's ``NotFittedError`` it is both a ``ValueError`` and an
    ``AttributeError``; it is not that class, so that importing seds_casadi does not
    import scikit-learn.
    """


class SolverError(SEDSError, RuntimeError):
    """The NLP solver did not end with status ``"optimal"`` and ``strict=True`` was requested."""


class NotCertifiedError(SEDSError, RuntimeError):
    """The verification module did not certify a model that had to be certified."""


class SolverWarning(UserWarning):
    """A solve stopped early or failed; the best feasible iterate was returned instead.

    Not a ``RuntimeWarning``: the test suite turns those into errors.
    """


class QualityWarning(UserWarning):
    """A model that may be stable but does not serve: its rollouts do not reproduce the demos,
    it races off the data, or a fixed-step controller cannot integrate it."""


class DataWarning(UserWarning):
    """Demonstrations that load but look wrong, e.g. end points far apart for one target."""


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: handled as an interruption, so that staged output is removed."""
