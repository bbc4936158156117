import os

os.environ.setdefault("MPLBACKEND", "Agg")

import jax  # noqa: E402

import basinjax  # noqa: E402,F401  (enables float64)

jax.config.update("jax_numpy_rank_promotion", "raise")
