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

# casadi and python-control load only when these are first used
_LAZY = {"SEDS": ("estimator", "SEDS"), "verify": ("verify", "verify")}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(f".{module}", __name__), attr)
    raise AttributeError(f"module 'seds_casadi' has no attribute {name!r}")


__all__ = [
    "GMM",
    "Demo",
    "Demos",
    "SEDS",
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
    "verify",
]
