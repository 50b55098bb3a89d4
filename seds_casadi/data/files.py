"""Demo files: strict readers for ``.npz`` and ``.csv`` (layouts in docs/problem_format.md).

- ``.npz``: arrays ``pos_0, pos_1, ...`` of shape ``(n_steps, d)``; optional ``vel_i``
  (same shape), ``t_i`` ``(n_steps,)`` and ``target`` ``(d,)``.  Any other array is refused.
- ``.csv``: a header row naming the columns ``demo`` (an id per demo), optional ``t``,
  positions ``x1 .. xd`` and optional velocities ``dx1 .. dxd``; any other header is refused.

Without a target the mean of the demos' last points is used, with a
:class:`~seds_casadi.core.exceptions.DataWarning` when the end points are far apart.
"""

from __future__ import annotations

import csv
import difflib
import io
import re
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ..core.checks import as_array
from ..core.exceptions import InputError
from ..core.fileio import check_input_file, read_limit, read_utf8
from ..core.types import ArrayLike, PathLike
from .demos import Demo, Demos, resolve_target, warn_far_endpoints

NPZ_ALIASES = {"attractor": "target", "goal": "target", "xi_star": "target"}
"""Names users reach for; each gets "did you mean" the accepted key."""
ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")
NPY_MAGIC = b"\x93NUMPY"
NUMERIC_KINDS = "iuf"  # integer, unsigned, float; bool, complex, strings and objects are refused


def _finish(demos: list, target, path: Path) -> Demos:
    try:
        out = Demos(tuple(demos), resolve_target(target, demos), path.stem, {"source": str(path)})
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    warn_far_endpoints(out, given=target is not None, source=str(path))
    return out


def _make_demo(pos, vel, times) -> Demo:
    if vel is None:
        return Demo.from_positions(pos, times)
    return Demo(pos, vel, np.arange(len(pos), dtype=float) if times is None else times)


# ------------------------------------------------------------------------ npz
def _describe_non_npz(head: bytes) -> str:
    if not head:
        return "an empty file (0 bytes)"
    if head.startswith(NPY_MAGIC):
        return "a single .npy array"
    try:
        head.decode("utf-8")
    except UnicodeDecodeError:
        return f"a binary file starting with {head[:8]!r}"
    return "a text file"


def _open_npz(path: Path):
    check_input_file(path, "npz file")
    try:
        with path.open("rb") as fh:
            head = fh.read(16)
    except OSError as exc:
        raise InputError(f"{path}: cannot read npz file ({exc.strerror})") from None
    if not head.startswith(ZIP_MAGIC):
        raise InputError(f"{path}: expected an .npz archive (numpy.savez), got {_describe_non_npz(head)}")
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise InputError(f"{path}: cannot read npz archive ({exc})") from None
    _check_unpacked_size(archive, path)
    return archive


def _check_unpacked_size(archive, path: Path) -> None:
    """Refuse an archive whose arrays unpack past the npz limit (a zip bomb is small on disk)."""
    limit = read_limit("npz file")
    unpacked = sum(info.file_size for info in archive.zip.infolist())
    if unpacked > limit:
        archive.close()
        raise InputError(f"{path}: expected arrays of at most {limit >> 20} MiB unpacked, got "
                         f"{unpacked >> 20} MiB")


def _npz_array(archive, key: str, path: Path) -> np.ndarray:
    try:
        arr = archive[key]
    except ValueError:  # numpy refuses object arrays without allow_pickle
        raise InputError(f"{path}: array {key!r}: expected numbers, got Python objects (dtype object)"
                         ) from None
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise InputError(f"{path}: array {key!r}: cannot read it ({exc})") from None
    if arr.dtype.kind not in NUMERIC_KINDS:
        raise InputError(f"{path}: array {key!r}: expected numbers, got dtype {arr.dtype}")
    return arr


def _check_npz_keys(keys: set, count: int, path: Path) -> None:
    allowed = {f"{p}_{i}" for p in ("pos", "vel", "t") for i in range(count)} | {"target"}
    unknown = sorted(keys - allowed)
    if not unknown:
        return
    hints = []
    for key in unknown:
        close = [NPZ_ALIASES[key]] if key in NPZ_ALIASES else difflib.get_close_matches(key, allowed, 1)
        if close:
            hints.append(f"{key!r}: did you mean {close[0]!r}?")
    hint = f" ({'; '.join(hints)})" if hints else ""
    raise InputError(
        f"{path}: unknown array(s) {', '.join(map(repr, unknown))}{hint}; expected pos_0..pos_{count - 1}"
        f", optional vel_i and t_i for the same i, and target"
    )


def load_npz(path: PathLike, target: ArrayLike | None = None) -> Demos:
    """Load demos from an ``.npz`` file (layout in the module docstring).

    Parameters
    ----------
    path : str or Path
    target : array_like, shape (n_dims,), optional
        Overrides the file's ``target``.

    Returns
    -------
    Demos
    """
    path = Path(path)
    with _open_npz(path) as archive:
        keys = set(archive.files)
        count = 0
        while f"pos_{count}" in keys:
            count += 1
        if count == 0:
            raise InputError(f"{path}: expected arrays 'pos_0', 'pos_1', ..., found {sorted(keys)}")
        _check_npz_keys(keys, count, path)
        demos = []
        for i in range(count):
            optional = {p: _npz_array(archive, f"{p}_{i}", path) if f"{p}_{i}" in keys else None
                        for p in ("vel", "t")}
            raw = _npz_array(archive, f"pos_{i}", path)  # names the file itself
            try:
                pos = as_array(f"pos_{i}", raw, 2, "(n_steps, n_dims)")
                demos.append(_make_demo(pos, optional["vel"], optional["t"]))
            except InputError as exc:
                raise InputError(f"{path}: demo {i}: {exc}") from None
        if target is None and "target" in keys:
            target = _npz_array(archive, "target", path)
    return _finish(demos, target, path)


# ------------------------------------------------------------------------ csv
CSV_HEADER_TEXT = "demo[,t],x1..xd[,dx1..dxd]"
_COLUMN = re.compile(r"(d?x)([1-9][0-9]*)")


def csv_columns(header: list, path) -> tuple[int, bool, bool]:
    """Check a csv header; return ``(n_dims, has_t, has_velocities)``.

    Columns may come in any order, but the set must be exactly ``demo``, optional ``t``,
    ``x1 .. xd`` and either none or all of ``dx1 .. dxd``.
    """
    index = _column_numbers(header)
    reason = header_problem(header, index)
    if reason is not None:
        raise InputError(f"{path}: expected the header {CSV_HEADER_TEXT}, got "
                         f"{','.join(header)!r} ({reason})")
    return len(index["x"]), "t" in header, bool(index["dx"])


def _column_numbers(header: list) -> dict:
    """The numbers of the ``x`` and ``dx`` columns of a header."""
    index = {"x": set(), "dx": set()}
    for name in header:
        m = _COLUMN.fullmatch(name)
        if m:
            index[m.group(1)].add(int(m.group(2)))
    return index


def header_problem(header: list, index: dict) -> str | None:
    """What is wrong with a csv header (``index``: :func:`_column_numbers`), or ``None``."""
    dupes = sorted({h for h in header if header.count(h) > 1})
    if dupes:
        return f"repeated column(s) {', '.join(map(repr, dupes))}"
    unknown = [h for h in header if not _COLUMN.fullmatch(h) and h not in ("demo", "t")]
    if unknown:
        return f"unknown column(s) {', '.join(map(repr, unknown))}"
    if "demo" not in header:
        return "no 'demo' column"
    d = len(index["x"])
    if d == 0:
        return "no position columns"
    if index["x"] != set(range(1, d + 1)):
        missing = sorted(set(range(1, max(index["x"]) + 1)) - index["x"])
        return (f"position columns must be x1..x{max(index['x'])} without gaps, missing "
                + ", ".join(f"'x{j}'" for j in missing))
    if index["dx"] and index["dx"] != set(range(1, d + 1)):
        return (f"velocity columns must be all of dx1..dx{d} or none, got "
                + ", ".join(f"'dx{j}'" for j in sorted(index["dx"])))
    return None


def _csv_table(rows: list, header: list, path: Path) -> np.ndarray:
    table = []
    for line, row in enumerate(rows, start=2):
        if not row:
            continue
        if len(row) != len(header):
            raise InputError(f"{path}: line {line}: expected {len(header)} values like the header, "
                             f"got {len(row)}")
        try:
            table.append([float(v) for v in row])
        except ValueError:
            bad = next(j for j, v in enumerate(row) if not _is_float(v))
            raise InputError(f"{path}: line {line}, column {header[bad]!r}: expected a number, got "
                             f"{row[bad]!r:.40}") from None
    if not table:
        raise InputError(f"{path}: expected data rows after the header, got none")
    return np.array(table, dtype=float)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_csv(path: PathLike, target: ArrayLike | None = None) -> Demos:
    """Load demos from a ``.csv`` file (layout in the module docstring).

    Parameters
    ----------
    path : str or Path
    target : array_like, shape (n_dims,), optional

    Returns
    -------
    Demos
    """
    path = Path(path)
    text = read_utf8(path, "csv file")
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise InputError(f"{path}: not a valid csv file ({exc})") from None
    if not rows:
        raise InputError(f"{path}: expected a header row and data rows, got an empty file")
    header = [h.strip() for h in rows[0]]
    d, has_t, has_vel = csv_columns(header, path)
    table = _csv_table(rows[1:], header, path)
    col = {name: j for j, name in enumerate(header)}
    ids = table[:, col["demo"]]
    demos = []
    for demo_id in dict.fromkeys(ids.tolist()):
        rows_i = table[ids == demo_id]
        pos = rows_i[:, [col[f"x{j + 1}"] for j in range(d)]]
        vel = rows_i[:, [col[f"dx{j + 1}"] for j in range(d)]] if has_vel else None
        try:
            demos.append(_make_demo(pos, vel, rows_i[:, col["t"]] if has_t else None))
        except InputError as exc:
            raise InputError(f"{path}: demo {demo_id:g}: {exc}") from None
    return _finish(demos, target, path)
