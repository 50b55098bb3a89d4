"""seds_casadi: globally stable dynamical systems from demonstrations (SEDS) with CasADi."""

from .core.exceptions import (
    DataWarning,
    InputError,
    ModelFileError,
    NotCertifiedError,
    NotFittedError,
    ProblemFileError,
    SEDSError,
    SolverError,
)
from .core.versions import VERSION as __version__
from .data.demos import Demo, Demos
from .data.files import load_csv, load_npz
from .data.lasa import load_lasa, protocol_p1
from .data.preprocess import preprocess
from .data.rosbag import load_rosbag
from .model.gmm import GMM
from .simulate.obstacles import Obstacle, modulated
from .verification.verify import verify

# casadi loads only when the estimator is first used
_LAZY = {"SEDS": ("fit.estimator", "SEDS")}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(f".{module}", __name__), attr)
    raise AttributeError(f"module 'seds_casadi' has no attribute {name!r}")


__all__ = [
    "GMM",
    "Demo",
    "DataWarning",
    "Demos",
    "SEDS",
    "InputError",
    "ModelFileError",
    "NotCertifiedError",
    "NotFittedError",
    "Obstacle",
    "ProblemFileError",
    "SEDSError",
    "SolverError",
    "load_csv",
    "load_lasa",
    "load_npz",
    "load_rosbag",
    "modulated",
    "preprocess",
    "protocol_p1",
    "verify",
    "__version__",
]
