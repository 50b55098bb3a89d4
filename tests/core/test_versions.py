"""The package version, the library versions and the machine of every record."""

from importlib import metadata

import seds_casadi
from seds_casadi.core.versions import VERSION, library_versions, machine_description


def test_one_version_everywhere():
    assert seds_casadi.__version__ == VERSION == metadata.version("seds_casadi")


def test_versions_and_machine():
    versions = library_versions()
    assert {"python", "casadi", "numpy", "seds_casadi"} <= set(versions)
    assert "cores" in machine_description()
