"""The one option validator: constraints are declared, not written as ``if`` chains.

As scikit-learn's ``_parameter_constraints``: each option names a :class:`Constraint` (or a
tuple of them, any of which may hold), and :func:`check` raises one
:class:`~seds_casadi.core.exceptions.InputError` that names the option, what was expected and
what was received.  The estimator, the problem file and the command line declare their
options with the same constraint objects, so an option reads the same everywhere:

>>> check("n_starts", 2, Integer(1))
2
>>> check("margin", -1.0, Real(0))
Traceback (most recent call last):
...
seds_casadi.core.exceptions.InputError: Expected margin as a finite number >= 0, got -1.0
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from .exceptions import InputError


class Constraint(ABC):
    """One rule an option value may meet: :meth:`accepts` and the ``expected`` text."""

    expected = "a valid value"

    @abstractmethod
    def accepts(self, value) -> bool:
        """Whether ``value`` meets the rule."""


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _is_real(value) -> bool:
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, (bool, np.bool_)))


def _bounds_text(minimum, maximum, strict: bool = False) -> str:
    """`` >= min``, `` > min`` (strict), `` <= max`` or `` in min..max`` (integers only)."""
    if minimum is not None and maximum is not None:
        return f" in {minimum}..{maximum}"
    if maximum is not None:
        return f" <= {maximum:g}"
    return "" if minimum is None else f" {'>' if strict else '>='} {minimum:g}"


@dataclass(frozen=True)
class Integer(Constraint):
    """An integer (not a bool) in ``[minimum, maximum]``.

    Parameters
    ----------
    minimum : int, optional
    maximum : int, optional
    """

    minimum: int | None = None
    maximum: int | None = None

    @property
    def expected(self) -> str:
        return "an integer" + _bounds_text(self.minimum, self.maximum)

    def accepts(self, value) -> bool:
        return (_is_int(value) and (self.minimum is None or value >= self.minimum)
                and (self.maximum is None or value <= self.maximum))


@dataclass(frozen=True)
class Real(Constraint):
    """A finite number (an integer counts, a bool does not) ``>= minimum`` (``> minimum`` if
    ``strict``).

    Parameters
    ----------
    minimum : float, optional
    strict : bool
        ``> minimum`` instead of ``>=``.
    """

    minimum: float | None = None
    strict: bool = False

    @property
    def expected(self) -> str:
        return "a finite number" + _bounds_text(self.minimum, None, self.strict)

    def accepts(self, value) -> bool:
        if not _is_real(value) or not math.isfinite(value):
            return False
        if self.minimum is None:
            return True
        return value > self.minimum if self.strict else value >= self.minimum


@dataclass(frozen=True)
class Options(Constraint):
    """One of a few values (strings, as a rule); ``text`` says what they mean, if given.

    Parameters
    ----------
    values : tuple
        The values accepted.
    text : str, optional
        What they mean, for messages (default: the values listed).
    """

    values: tuple
    text: str | None = None

    @property
    def expected(self) -> str:
        if self.text is not None:
            return self.text
        if len(self.values) == 1:
            return repr(self.values[0])
        return "one of " + ", ".join(map(repr, self.values))

    def accepts(self, value) -> bool:
        if isinstance(value, (bool, np.bool_)) and not isinstance(self.values[0], bool):
            return False  # True == 1: a bool is not the option 1
        if _is_int(self.values[0]):
            return _is_int(value) and value in self.values  # numpy integers too
        return isinstance(value, type(self.values[0])) and value in self.values


@dataclass(frozen=True)
class OddInteger(Integer):
    """An odd integer ``>= minimum`` (a Savitzky-Golay window).

    Parameters
    ----------
    minimum : int, optional
    maximum : int, optional
    """

    @property
    def expected(self) -> str:
        return "an odd integer" + _bounds_text(self.minimum, self.maximum)

    def accepts(self, value) -> bool:
        return super().accepts(value) and value % 2 == 1


@dataclass(frozen=True)
class Boolean(Constraint):
    expected = "a boolean (true or false)"

    def accepts(self, value) -> bool:
        return isinstance(value, (bool, np.bool_))


@dataclass(frozen=True)
class Text(Constraint):
    expected = "a string"

    def accepts(self, value) -> bool:
        return isinstance(value, str)


@dataclass(frozen=True)
class Table(Constraint):
    """A dict (solver options)."""

    expected = "a dict"

    def accepts(self, value) -> bool:
        return isinstance(value, dict)


@dataclass(frozen=True)
class Nothing(Constraint):
    expected = "None"

    def accepts(self, value) -> bool:
        return value is None


@dataclass(frozen=True)
class IntegerRange(Constraint):
    """``(low, high)`` integers with ``minimum <= low <= high`` (a list or a tuple).

    Parameters
    ----------
    minimum : int
        The smallest ``low``.
    """

    minimum: int = 1

    @property
    def expected(self) -> str:
        return f"[k_min, k_max] with {self.minimum} <= k_min <= k_max"

    def accepts(self, value) -> bool:
        return (isinstance(value, (tuple, list)) and len(value) == 2 and all(map(_is_int, value))
                and self.minimum <= value[0] <= value[1])


@dataclass(frozen=True)
class Vector(Constraint):
    """A non-empty list of finite numbers (a point)."""

    expected = "a list of finite numbers"

    def accepts(self, value) -> bool:
        return (isinstance(value, (list, tuple)) and len(value) > 0
                and all(_is_real(x) and math.isfinite(x) for x in value))


@dataclass(frozen=True)
class PositiveVector(Vector):
    """A non-empty list of finite numbers > 0."""

    expected = "a list of finite numbers > 0"

    def accepts(self, value) -> bool:
        return super().accepts(value) and all(x > 0 for x in value)


@dataclass(frozen=True)
class Subset(Constraint):
    """A non-empty list of distinct values, each one of ``values`` (axes to read).

    Parameters
    ----------
    values : tuple of str
    """

    values: tuple

    @property
    def expected(self) -> str:
        return f"a non-empty list of distinct values from {', '.join(map(repr, self.values))}"

    def accepts(self, value) -> bool:
        return (isinstance(value, (list, tuple)) and len(value) > 0 and len(set(value)) == len(value)
                and all(isinstance(x, str) and x in self.values for x in value))


@dataclass(frozen=True)
class SquareMatrix(Constraint):
    """A non-empty square matrix of finite numbers (nested lists or an array)."""

    expected = "a square matrix of finite numbers"

    def accepts(self, value) -> bool:
        if isinstance(value, (str, bytes, dict)):
            return False
        if any(isinstance(x, (bool, np.bool_)) for x in np.ravel(np.asarray(value, dtype=object))):
            return False
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return False
        return arr.ndim == 2 and arr.shape[0] == arr.shape[1] > 0 and bool(np.isfinite(arr).all())


def expected_text(rule) -> str:
    """What a constraint, or a tuple of alternatives, expects, in words."""
    if isinstance(rule, tuple):
        return " or ".join(expected_text(r) for r in rule)
    return rule.expected


def accepts(rule, value) -> bool:
    """Whether ``value`` meets ``rule`` (a constraint, or a tuple of alternatives)."""
    if isinstance(rule, tuple):
        return any(accepts(r, value) for r in rule)
    return rule.accepts(value)


def check(name: str, value, rule):
    """``value`` if it meets ``rule``, else :class:`InputError` naming ``name``."""
    if not accepts(rule, value):
        raise InputError(f"Expected {name} as {expected_text(rule)}, got {_shown(value)}")
    return value


def validate(params: dict, constraints: dict) -> None:
    """:func:`check` every entry of ``params`` against its declared constraint."""
    for name, rule in constraints.items():
        check(name, params[name], rule)


def _shown(value) -> str:
    if isinstance(value, (dict, list)) and not value:
        return repr(value)
    if isinstance(value, (list, dict, set)) and len(repr(value)) > 80:
        return type(value).__name__
    if isinstance(value, np.ndarray):
        return f"an array with shape {value.shape}"
    return f"{value!r:.80}"
