"""TOML obstacle files: a list of ``[[obstacle]]`` tables, checked key by key.

The format is documented in docs/problem_format.md ("Obstacle files").  Every key is checked
against :data:`KEYS`: an unknown key, a missing one or a bad value is one error naming the
file, the obstacle (``[[obstacle]] #i``, counted from 1), the key, what was expected and what
was received.  :func:`load_obstacles` returns
:class:`~seds_casadi.simulate.obstacles.Obstacle` objects.
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path

from ..core.exceptions import InputError
from ..core.types import PathLike
from ..simulate.obstacles import QUATERNION_NORM_TOL, Obstacle
from .toml_limits import load_toml


class ObstacleFileError(InputError):
    """An obstacle file is malformed; the message names the file, the obstacle and the key."""


KEYS = ("center", "axes", "angle", "quaternion", "power", "safety", "reactivity", "velocity")
REQUIRED = ("center", "axes")


def _real(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _numbers(value, n: int) -> bool:
    return isinstance(value, list) and len(value) == n and all(_real(x) for x in value)


def _power_ok(value, d: int) -> bool:
    def one(x):
        return isinstance(x, int) and not isinstance(x, bool) and x >= 1
    return one(value) or (isinstance(value, list) and len(value) == d and all(map(one, value)))


def _checks(d: int) -> dict:
    """Key -> (accepts(value), what is expected), for obstacles in ``d`` dimensions."""
    return {
        "center": (lambda v: _numbers(v, d), f"{d} finite numbers (the model's dimension)"),
        "axes": (lambda v: _numbers(v, d) and all(x > 0 for x in v), f"{d} numbers > 0"),
        "angle": (lambda v: d == 2 and _real(v),
                  "a finite number, in radians, for d = 2 only" if d == 2 else
                  f"no angle for d = {d} (d = 3: quaternion)"),
        "quaternion": (lambda v: d == 3 and _numbers(v, 4)
                       and abs(math.sqrt(sum(x * x for x in v)) - 1) <= QUATERNION_NORM_TOL,
                       f"a unit quaternion [w, x, y, z] (scalar first, norm 1 within "
                       f"{QUATERNION_NORM_TOL:g}) for d = 3 only" if d == 3 else
                       f"no quaternion for d = {d}" + (" (d = 2: angle)" if d == 2 else "")),
        "power": (lambda v: _power_ok(v, d), f"an integer >= 1 or a list of {d} of them"),
        "safety": (lambda v: _real(v) and v >= 1, "a finite number >= 1"),
        "reactivity": (lambda v: _real(v) and v > 0, "a finite number > 0"),
        "velocity": (lambda v: _numbers(v, d), f"{d} finite numbers"),
    }


def _suggest(word: str) -> str:
    close = difflib.get_close_matches(word, KEYS, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _tables(path: Path) -> list:
    raw = load_toml(path, "obstacle file", ObstacleFileError)
    other = [k for k in raw if k != "obstacle"]
    if other:
        raise ObstacleFileError(f"{path}: unknown top-level key {other[0]!r}; expected only "
                                "[[obstacle]] tables")
    tables = raw.get("obstacle")
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise ObstacleFileError(f"{path}: expected one or more [[obstacle]] tables, got "
                                f"{'none' if tables is None else repr(tables)}")
    return tables


def _obstacle(path: Path, i: int, table: dict, checks: dict) -> Obstacle:
    where = f"{path}: [[obstacle]] #{i}"
    for key, value in table.items():
        if key not in checks:
            raise ObstacleFileError(f"{where}: unknown key {key!r}{_suggest(key)}; expected one "
                                    f"of {', '.join(KEYS)}")
        ok, expected = checks[key]
        if not ok(value):
            raise ObstacleFileError(f"{where}: {key}: expected {expected}, got {value!r}")
    for key in REQUIRED:
        if key not in table:
            raise ObstacleFileError(f"{where}: {key}: expected {checks[key][1]}, got nothing")
    if "angle" in table and "quaternion" in table:
        raise ObstacleFileError(f"{where}: angle and quaternion: expected at most one, got both")
    try:
        return Obstacle(table["center"], table["axes"], angle=table.get("angle"),
                        quaternion=table.get("quaternion"), power=table.get("power", 1),
                        safety=float(table.get("safety", 1.0)),
                        reactivity=float(table.get("reactivity", 1.0)),
                        velocity=table.get("velocity"))
    except InputError as exc:  # every key was checked above; kept for what no check foresaw
        raise ObstacleFileError(f"{where}: {exc}") from None


def load_obstacles(path: PathLike, n_dims: int) -> list[Obstacle]:
    """Read and validate an obstacle file for a ``n_dims``-dimensional model.

    Parameters
    ----------
    path : path
    n_dims : int
        The model's dimension: every vector must have this length.

    Returns
    -------
    list of Obstacle
        In the file's order (the order of the modulation's product).

    Raises
    ------
    ObstacleFileError
        One line naming the file, the obstacle (from 1), the key, what was expected and what
        was received.
    """
    path = Path(path)
    checks = _checks(int(n_dims))
    return [_obstacle(path, i + 1, table, checks) for i, table in enumerate(_tables(path))]


def obstacles_record(obstacles) -> list[dict]:
    """The obstacles as JSON numbers (``simulate.json``), rotation as its matrix."""
    return [ob.as_dict() for ob in obstacles]
