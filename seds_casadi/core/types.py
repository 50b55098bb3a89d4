"""Type aliases of the public API's signatures (the package ships ``py.typed``)."""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["ArrayLike", "Field", "PathLike"]

PathLike = str | os.PathLike
"""A file or folder: a string or a :class:`pathlib.Path`."""
Field = Callable[[np.ndarray], np.ndarray]
"""A velocity field ``f(X: (n, d)) -> (n, d)``."""
