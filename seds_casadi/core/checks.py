"""Input checks of arrays and integers shared by the public functions (never ``assert``)."""

from __future__ import annotations

import numpy as np

from .exceptions import InputError
from .params import Integer, check


def as_array(name: str, value, ndim: int, shape_text: str) -> np.ndarray:
    """Return ``value`` as a finite float array of ``ndim`` dimensions.

    Raises
    ------
    InputError
        If the array has the wrong number of dimensions or holds NaN or inf.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Expected {name} as a numeric array {shape_text}, got {value!r:.80}") from exc
    if arr.ndim != ndim:
        raise InputError(f"Expected {name} with shape {shape_text}, got {arr.shape}")
    if not np.isfinite(arr).all():  # the method: ~1 us less per call than np.all(...)
        bad = int(np.size(arr) - np.count_nonzero(np.isfinite(arr)))
        raise InputError(f"Expected finite values in {name}, got {bad} NaN or inf entries")
    return arr


def check_dim(name: str, arr: np.ndarray, axis: int, expected: int, shape_text: str) -> None:
    """Raise if ``arr.shape[axis] != expected``."""
    if arr.shape[axis] != expected:
        raise InputError(f"Expected {name} with shape {shape_text}, got {arr.shape}")


def check_positive_int(name: str, value, minimum: int = 1) -> int:
    """Return ``value`` as an int, raising unless it is an integer >= ``minimum``.

    Parameters
    ----------
    name : str
        The option's name, for the message.
    value : object
    minimum : int
        The smallest value accepted.
    """
    return int(check(name, value, Integer(minimum)))
