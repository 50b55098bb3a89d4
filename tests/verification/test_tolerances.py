"""Every tolerance of the verification is named once and written into verify.json."""

from seds_casadi.verification import tolerances
from seds_casadi.verification.tolerances import TOLERANCES


def test_every_constant_of_the_module_is_in_the_table():
    constants = {name for name, value in vars(tolerances).items()
                 if name.isupper() and name != "TOLERANCES" and isinstance(value, (int, float))}
    assert constants == set(TOLERANCES)
    assert all(TOLERANCES[name] == getattr(tolerances, name) for name in constants)
