"""What the command line reads besides its files: ``--data`` demos and number options.

Number options are checked by the same constraints as the library's options
(:mod:`seds_casadi.core.params`); argparse reports a refusal as bad usage (exit 3).
"""

from __future__ import annotations

import argparse

from ..core.exceptions import InputError
from ..core.params import accepts, expected_text

DATA_KINDS = "a problem .toml, lasa:SHAPE (protocol P1), .npz or .csv"


def load_demos(spec: str, model):
    """Demos named on the command line: a problem .toml, ``lasa:SHAPE`` (protocol P1), .npz or
    .csv (the last two preprocessed with the model's attractor as target)."""
    from ..data.files import load_csv, load_npz
    from ..data.lasa import load_lasa, protocol_p1
    from ..data.preprocess import preprocess

    if spec.endswith(".toml"):
        from ..io.problem_file import load_problem_data, parse_problem

        demos = load_problem_data(parse_problem(spec))
    elif spec.startswith("lasa:"):
        try:
            demos = protocol_p1(load_lasa(spec[len("lasa:"):]))
        except InputError as exc:
            raise InputError(f"--data {spec}: {exc}") from None
    elif spec.endswith(".npz"):
        demos = preprocess(load_npz(spec, target=model.attractor))
    elif spec.endswith(".csv"):
        demos = preprocess(load_csv(spec, target=model.attractor))
    else:
        raise InputError(f"--data: expected {DATA_KINDS}, got {spec!r}")
    if demos.n_dims != model.n_dims:
        raise InputError(f"--data: expected demos with {model.n_dims} dimensions like the model, "
                         f"got {demos.n_dims}")
    return demos


def data_files(model, data: str | None) -> list:
    """The files a command that reads ``MODEL.json [--data SPEC]`` reads (for :class:`RunFolder`).

    Parameters
    ----------
    model : str or Path
        The model file.
    data : str, optional
        The ``--data`` spec; ``lasa:SHAPE`` names no file.
    """
    return [model] + ([data] if data and not data.startswith("lasa:") else [])


def number(rule, convert=float):
    """An argparse ``type``: the text as ``convert`` of it, refused unless it meets ``rule``.

    Parameters
    ----------
    rule : Constraint or tuple
        What the value must meet (:mod:`seds_casadi.core.params`).
    convert : callable
        Text to number: ``float`` (default) or ``int``.
    """
    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            value = None
        if value is None or not accepts(rule, value):
            raise argparse.ArgumentTypeError(f"expected {expected_text(rule)}, got {text!r}")
        return value

    return parse
