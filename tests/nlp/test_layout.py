"""The NLP's index maps."""

import pytest

from seds_casadi.core.exceptions import InputError
from seds_casadi.nlp.layout import Layout


def test_layout_rejects_unknown_names():
    with pytest.raises(InputError, match="objective"):
        Layout(1, 2, "entropy", "minors")
    with pytest.raises(InputError, match="encoding"):
        Layout(1, 2, "mse", "lmi")
