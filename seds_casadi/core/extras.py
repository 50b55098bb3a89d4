"""Optional dependencies: the features that need an extra of the package, and the one line
that says which extra to install when it is missing.

The core install (``pip install seds_casadi``) holds what every fit, verification and report
uses; a library that only one feature needs is an extra (``pyproject.toml``,
``[project.optional-dependencies]``).
"""

from __future__ import annotations

import importlib
from types import ModuleType

from .exceptions import InputError

EXTRAS = {
    "dask": ("distributed", "batch --scheduler (a Dask cluster)"),
    "rosbag": ("rosbags", '[data] source = "rosbag" (ROS bag demos)'),
}
"""Extra -> (the module it brings, the feature that needs it)."""


def missing_extra_message(extra: str) -> str:
    """The one line for a missing extra: the feature, the module and the install command."""
    module, feature = EXTRAS[extra]
    return (f"{feature} needs the optional dependency {module!r}: "
            f"pip install 'seds_casadi[{extra}]'")


def require(extra: str, module: str | None = None) -> ModuleType:
    """Import the module of an extra (or ``module``, a submodule of it).

    Parameters
    ----------
    extra : str
        A key of :data:`EXTRAS`.
    module : str, optional
        The module to import (default: the extra's own module).

    Returns
    -------
    module

    Raises
    ------
    InputError
        The extra is not installed (exit 3: the user asked for a feature the install lacks).
    """
    name = module or EXTRAS[extra][0]
    try:
        return importlib.import_module(name)
    except ImportError:  # the extra, or a library it needs, is not installed
        raise InputError(missing_extra_message(extra)) from None
