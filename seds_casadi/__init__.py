"""seds_casadi: globally stable dynamical systems from demonstrations (SEDS) with CasADi."""

from .data import Demo, Demos, load_csv, load_lasa, load_npz, preprocess, protocol_p1
from .exceptions import (
    InputError,
    ModelFileError,
    NotCertifiedError,
    ProblemFileError,
    SEDSError,
    SolverError,
)
from .model import GMM

__version__ = "0.1.0"

__all__ = [
    "GMM",
    "Demo",
    "Demos",
    "InputError",
    "ModelFileError",
    "NotCertifiedError",
    "ProblemFileError",
    "SEDSError",
    "SolverError",
    "load_csv",
    "load_lasa",
    "load_npz",
    "preprocess",
    "protocol_p1",
]
