"""Shared test settings; tolerances are in tests/tolerances.py."""

import os

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")
# Compiled Hessian kernels give the same numbers as the interpreter (tests/test_jit.py checks
# that); compiling one per model structure would cost the suite minutes on a fresh machine.
os.environ.setdefault("SEDS_CASADI_JIT", "0")
