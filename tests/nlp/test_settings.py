"""The NLP's option names and defaults: readable without casadi, the density-weight rule."""

import subprocess
import sys

import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.nlp.settings import check_density_weight


def test_the_density_term_belongs_to_mse_and_is_a_number_at_least_zero():
    assert check_density_weight("mse", 1e-3) == 1e-3 and check_density_weight("likelihood", 0) == 0.0
    with pytest.raises(InputError, match="density_weight = 0 for objective 'likelihood'"):
        check_density_weight("likelihood", 0.1)
    with pytest.raises(InputError, match="density_weight >= 0, got -1"):
        check_density_weight("mse", -1)
    with pytest.raises(InputError, match="density_weight as a number >= 0, got 'a'"):
        check_density_weight("mse", "a")


def test_reading_a_problem_file_loads_no_casadi():
    code = ("import sys, seds_casadi.io.problem_file, seds_casadi.fit.config\n"
            "assert 'casadi' not in sys.modules, 'casadi imported'\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
