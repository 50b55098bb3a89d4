"""Each error of the package is also the builtin a caller would catch."""

from seds_casadi.core.exceptions import (
    DataWarning,
    InputError,
    ModelFileError,
    NotCertifiedError,
    NotFittedError,
    ProblemFileError,
    SEDSError,
    SolverError,
    SolverWarning,
    Terminated,
)


def test_the_hierarchy():
    assert issubclass(InputError, ValueError) and issubclass(InputError, SEDSError)
    assert issubclass(ProblemFileError, InputError) and issubclass(ModelFileError, InputError)
    assert issubclass(NotFittedError, AttributeError) and issubclass(NotFittedError, InputError)
    assert issubclass(SolverError, RuntimeError) and issubclass(NotCertifiedError, RuntimeError)
    assert issubclass(SolverWarning, UserWarning) and not issubclass(SolverWarning, RuntimeWarning)
    assert issubclass(DataWarning, UserWarning)
    assert issubclass(Terminated, KeyboardInterrupt)
