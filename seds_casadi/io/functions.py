"""A model as a CasADi Function: the velocity field and its Jacobian, and ``.casadi`` files.

A fixed model becomes the Function ``f(x) -> xdot`` and its Jacobian ``x -> J`` built from the
one symbolic GMR (:func:`seds_casadi.nlp.gmr.gmr_expression`); both are saved with CasADi's own
serialisation (``.casadi``, loadable from C++ and Python by ``casadi.Function.load``).
Generated C is :mod:`seds_casadi.io.codegen`.
"""

from __future__ import annotations

import os
from pathlib import Path

import casadi as ca

from ..core.exceptions import InputError
from ..core.types import PathLike
from ..model.gmm import GMM
from ..nlp.gmr import gmr_expression
from .cnames import NAME_PATTERN, check_name  # noqa: F401  (the name rule, re-exported)


def _model_expression(model: GMM):
    """``(x, f(x))`` as SX for a fixed model, its constants those of ``GMM.velocity``."""
    A, b, Linv, mu, log_c = model._gmr_terms
    x = ca.SX.sym("x", model.n_dims)
    K = model.n_components
    # sparse constants: the zeros of the triangular Linv drop out of the expression
    f = gmr_expression(x, [float(v) for v in log_c], [ca.DM(mu[k]) for k in range(K)],
                       [ca.sparsify(ca.DM(Linv[k])) for k in range(K)],
                       [ca.DM(A[k]) for k in range(K)], [ca.DM(b[k]) for k in range(K)])
    return x, f


def velocity_function(model: GMM, name: str = "seds") -> ca.Function:
    """The model's velocity field as ``name: (x[d]) -> (xdot[d])`` (SX Function).

    Parameters
    ----------
    model : GMM
    name : str
        Function name (a C identifier).

    Returns
    -------
    casadi.Function
    """
    if not isinstance(model, GMM):
        raise InputError(f"Expected a GMM, got {type(model).__name__}")
    x, f = _model_expression(model)
    return ca.Function(check_name(name), [x], [f], ["x"], ["xdot"])


def jacobian_function(model: GMM, name: str = "seds_jac") -> ca.Function:
    """The Jacobian ``name: (x[d]) -> (J[d x d])``, ``J[i, j] = d xdot_i / d x_j`` (dense).

    Parameters
    ----------
    model : GMM
    name : str
        Function name (a C identifier).
    """
    if not isinstance(model, GMM):
        raise InputError(f"Expected a GMM, got {type(model).__name__}")
    x, f = _model_expression(model)
    return ca.Function(check_name(name), [x], [ca.densify(ca.jacobian(f, x))], ["x"], ["J"])


def save_casadi(model: GMM, folder: PathLike, name: str = "seds") -> dict[str, Path]:
    """Write ``NAME.casadi`` (velocity) and ``NAME_jac.casadi`` (Jacobian) into ``folder``.

    Each file holds one Function in CasADi's serialisation; nothing else of the model (the
    attractor and ``P`` stay in the model file).

    Parameters
    ----------
    model : GMM
    folder : path
    name : str
        Base name of the two files (a C identifier).

    Returns
    -------
    dict
        ``{"velocity": path, "jacobian": path}``.
    """
    functions = {"velocity": velocity_function(model, name),
                 "jacobian": jacobian_function(model, f"{name}_jac")}
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    for role, fn in functions.items():
        path = folder / f"{fn.name()}.casadi"
        tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
        try:  # Function.save writes the file format Function.load reads; rename keeps it atomic
            fn.save(str(tmp))
            tmp.replace(path)
        finally:
            tmp.unlink(missing_ok=True)
        paths[role] = path
    return paths


def load_casadi(path: PathLike) -> ca.Function:
    """Load a Function written by :func:`save_casadi` (or any ``Function.save`` file)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: expected a .casadi file, got no such file")
    try:
        return ca.Function.load(str(path))
    except RuntimeError:
        raise InputError(f"{path}: expected a serialised CasADi Function, got unreadable content") \
            from None
