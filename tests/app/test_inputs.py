"""Command-line inputs: number options and --data."""

import argparse

import pytest

from seds_casadi.app.inputs import load_demos, number
from seds_casadi.core.exceptions import InputError
from seds_casadi.core.params import Integer, Real
from seds_casadi.model.zoo import random_certified


def test_number_options_use_the_library_constraints():
    assert number(Real(0))("1e-1") == pytest.approx(0.1)
    assert number(Integer(1), int)("3") == 3
    for text in ("-1", "nan", "x"):
        with pytest.raises(argparse.ArgumentTypeError, match="expected a finite number >= 0"):
            number(Real(0))(text)


def test_data_kinds_and_dimensions():
    model = random_certified(1, 3, seed=0)
    with pytest.raises(InputError, match="--data: expected a problem .toml"):
        load_demos("demos.h5", model)
    with pytest.raises(InputError, match="expected demos with 3 dimensions like the model, got 2"):
        load_demos("lasa:Angle", model)
