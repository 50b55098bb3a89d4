"""Shared test settings; tolerances are in tests/tolerances.py."""

import os

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

