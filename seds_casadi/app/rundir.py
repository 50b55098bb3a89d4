"""Output paths: checked before any work, written through a staging path beside them, moved in whole.

Every command that writes a folder writes it through :class:`RunFolder`; ``import``, which
writes one model file, through :class:`OutputFile`.


- Every command asks this module, before any work: an empty path, a path with a control
  character, an existing file where a folder is due (or a folder where a file is due), a
  place that cannot be written, an existing non-empty folder or file that may not be replaced,
  and an output at or above one of the command's inputs are all refused (exit 3).
- ``force=True`` replaces an existing folder only if it is a run folder of this tool (it
  holds one of the marker files, e.g. ``solve.json`` or ``verify.json``); the old folder is
  moved aside and deleted only after the new one is in place, so old and new files never mix.
- On bad input or an interrupt the staging folder is removed: nothing is written.  On an
  internal error (a bug) it is kept, with the traceback in ``error.log``.
"""

from __future__ import annotations

import os
import secrets
import shutil
from pathlib import Path

from ..core.exceptions import InputError, SEDSError
from ..core.fileio import check_path_text, path_problem
from .errors import write_error_log

RUN_MARKERS = ("solve.json", "verify.json")
"""Files that mark a folder as a run folder of seds-casadi."""


def check_out(out, force: bool = False, markers=RUN_MARKERS, inputs=()) -> Path:
    """Validate an output folder before any work; return it as an absolute path.

    Parameters
    ----------
    out : str or Path
        The folder.
    force : bool
        Allow replacing a folder this tool wrote.
    markers : tuple of str
        The files that mark such a folder.
    inputs : sequence of str or Path
        The files the command reads; none may lie in ``out``, which is replaced whole.

    Raises
    ------
    InputError
        Empty path, an existing file, an existing non-empty folder that may not be replaced,
        or a folder that holds an input.
    """
    path, shown = _output_path(out, "output folder", inputs)
    if path.is_symlink() or path.exists():
        if not path.is_dir():
            raise InputError(f"output folder {shown}: expected a folder, got an existing file")
        try:
            empty = not any(path.iterdir())
        except OSError as exc:
            raise InputError(f"output folder {shown}: cannot list it ({exc.strerror})") from None
        if not empty and not force:
            raise InputError(f"output folder {shown}: exists and is not empty; --force replaces "
                             "a run folder of seds-casadi")
        if not empty and not any((path / name).is_file() for name in markers):
            raise InputError(f"output folder {shown}: not a seds-casadi run folder (it holds no "
                             f"{' or '.join(markers)}), so --force does not replace it")
    return path


def _output_path(out, what: str, inputs) -> tuple[Path, Path]:
    """The checks every output path gets, folder or file: a path at all, no control characters,
    and no input at or under it; ``(absolute path, path as given)``."""
    if out is None or (isinstance(out, str) and not out.strip()):
        noun = what.split()[-1]
        raise InputError(f"{what}: expected a {noun} path, got {out!r}")
    check_path_text(out, what)
    path, shown = Path(os.path.abspath(out)), Path(out)
    _refuse_inputs_inside(path, shown, inputs)
    return path, shown


def _refuse_inputs_inside(path: Path, shown: Path, inputs) -> None:
    real = Path(os.path.realpath(path))
    for item in inputs:
        if path_problem(item) is not None:
            continue  # refused by name where it is read
        source = Path(os.path.realpath(item))
        if source == real:
            raise InputError(f"output {shown}: is an input of this command, which writing it would "
                             "replace; write the output elsewhere")
        if real in source.parents:
            raise InputError(f"output {shown}: holds the input {item}, which replacing it would "
                             "delete; write the output elsewhere")


class RunFolder:
    """Context manager: ``with RunFolder(out) as run:`` write into ``run.path``; moved to ``out`` on success.

    Parameters
    ----------
    out : str or Path
        The final folder.
    force : bool
        Replace an existing run folder (see the module docstring).
    markers : tuple of str
        File names that mark a folder this tool may replace.
    inputs : sequence of str or Path
        The files the command reads (refused inside ``out``).
    """

    def __init__(self, out, force: bool = False, markers=RUN_MARKERS, inputs=()):
        self.out = check_out(out, force, markers, inputs)
        self.shown = Path(out)
        self.force, self.markers = force, markers
        self.path: Path | None = None
        self._created: list[Path] = []

    def add_inputs(self, inputs) -> None:
        """Refuse inputs found after the start (the data a problem file names) inside ``out``."""
        _refuse_inputs_inside(self.out, self.shown, inputs)

    def __enter__(self) -> RunFolder:
        parent = self.out.parent
        self._created = [p for p in (parent, *parent.parents) if not p.exists()]
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self.path = self._new_stage()
        except OSError as exc:
            self._remove_created()
            raise InputError(f"output folder {self.shown}: cannot create it ({exc.strerror})") from None
        return self

    def _new_stage(self) -> Path:
        while True:  # mkdir, not mkdtemp: the folder keeps the user's default permissions
            stage = self.out.parent / f".{self.out.name}-{secrets.token_hex(4)}"
            try:
                stage.mkdir()
                return stage
            except FileExistsError:
                continue

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc is None:
            self._commit()
        elif isinstance(exc, (SEDSError, KeyboardInterrupt)):
            shutil.rmtree(self.path, ignore_errors=True)
            self._remove_created()
        else:  # a bug: keep what was staged, with the traceback beside it
            try:
                write_error_log(self.path, exc)
            except OSError:
                pass  # the caller reports the error without a log path
        return False

    def _commit(self) -> None:
        try:
            check_out(self.out, self.force, self.markers)  # unchanged since the start?
        except InputError:
            shutil.rmtree(self.path, ignore_errors=True)
            raise
        old = None
        if self.out.is_dir():
            if any(self.out.iterdir()):
                old = self._new_stage()
                self.out.replace(old)  # rename onto the empty placeholder
            else:
                self.out.rmdir()
        self.path.replace(self.out)
        self.path = self.out
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def _remove_created(self) -> None:
        _remove_empty(self._created)


MODEL_FILE_MARKER = '"format": "seds-casadi/model@'
"""What marks a file as a model file of seds-casadi (the ones ``--force`` may replace)."""


def check_out_file(out, force: bool = False, inputs=()) -> Path:
    """Validate an output file path before any work; return it as an absolute path.

    Parameters
    ----------
    out : str or Path
        The file.
    force : bool
        Allow replacing a model file of seds-casadi.
    inputs : sequence of str or Path
        The files the command reads; ``out`` may be none of them.

    Raises
    ------
    InputError
        Empty path, an existing folder, or an existing file that may not be replaced (without
        ``force``, or not a model file of seds-casadi).
    """
    path, shown = _output_path(out, "output file", inputs)
    if path.is_dir():
        raise InputError(f"output file {shown}: expected a file, got an existing folder")
    if path.exists():
        if not force:
            raise InputError(f"output file {shown}: exists; --force replaces a model file of "
                             "seds-casadi")
        if not _is_model_file(path):
            raise InputError(f"output file {shown}: not a seds-casadi model file, so --force does "
                             "not replace it")
    return path


def _is_model_file(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            head = fh.read(4096).decode("utf-8", "replace")
    except OSError:
        return False
    return MODEL_FILE_MARKER in head


class OutputFile:
    """Context manager for one output file: ``with OutputFile(out) as target:`` write
    ``target.path`` (a staging name beside ``out``); it is renamed onto ``out`` on success and
    removed on any error.

    Parameters
    ----------
    out : str or Path
        The file to write.
    force : bool
        Replace an existing model file of seds-casadi.
    inputs : sequence of str or Path
        The files the command reads (``out`` may be none of them).
    """

    def __init__(self, out, force: bool = False, inputs=()):
        self.out = check_out_file(out, force, inputs)
        self.shown = Path(out)
        self.force = force
        self.path: Path | None = None
        self._created: list[Path] = []

    def __enter__(self) -> OutputFile:
        parent = self.out.parent
        self._created = [p for p in (parent, *parent.parents) if not p.exists()]
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            _remove_empty(self._created)
            raise InputError(f"output file {self.shown}: cannot create its folder "
                             f"({exc.strerror})") from None
        self.path = parent / f".{self.out.name}-{secrets.token_hex(4)}.part"
        try:  # a place that cannot be written is refused now, before any work
            os.close(os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
        except OSError as exc:
            _remove_empty(self._created)
            raise InputError(f"output file {self.shown}: cannot write there ({exc.strerror})") \
                from None
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc is None:
            try:
                check_out_file(self.out, self.force)  # unchanged since the start?
            except InputError:
                self.path.unlink(missing_ok=True)
                raise
            self.path.replace(self.out)
            self.path = self.out
            return False
        self.path.unlink(missing_ok=True)
        _remove_empty(self._created)
        return False


def _remove_empty(folders: list[Path]) -> None:
    for folder in folders:  # innermost first; only folders this run made, if empty
        try:
            folder.rmdir()
        except OSError:
            break
