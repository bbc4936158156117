"""Root pytest configuration: applies to tests/ and to the notebooks run by nbmake."""

import os

# Notebooks read this to run at a small sample size under test (kernels inherit it).
os.environ.setdefault("BASINJAX_NOTEBOOK_SCALE", "small")
os.environ.setdefault("MPLBACKEND", "Agg")
