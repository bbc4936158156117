"""basinjax: sample-based basin stability of multi-DoF dynamical systems, in JAX.

Implements Brzeski, Belardinelli, Lenci, Perlikowski (2018), "Revealing compactness of
basins of attraction of multi-DoF dynamical systems".

Importing basinjax enables JAX's float64 (`jax_enable_x64`): the method compares
stroboscopic samples to 1e-5, which float32 cannot do reliably over long transients.
Pass `dtype="float32"` to a run where the loss is acceptable.

It also turns on JAX's persistent compilation cache (in `~/.cache/basinjax/xla`,
or `$BASINJAX_CACHE_DIR`) unless one is already configured or
`BASINJAX_NO_CACHE=1`: a second run in a new process then does not recompile.
"""

import jax as _jax

from ._cache import enable_compilation_cache as _enable_cache

_jax.config.update("jax_enable_x64", True)
_enable_cache()

from . import defaults as defaults  # noqa: E402
from . import models as models  # noqa: E402
from . import plot as plot  # noqa: E402
from . import results as results  # noqa: E402
from .basins import basins_grid as basins_grid  # noqa: E402
from .basins import classify as classify  # noqa: E402
from .conditional import density_2d as density_2d  # noqa: E402
from .conditional import histogram_1d as histogram_1d  # noqa: E402
from .floquet import Orbit as Orbit  # noqa: E402
from .floquet import fixed_point as fixed_point  # noqa: E402
from .floquet import refine_orbit as refine_orbit  # noqa: E402
from .lyapunov import lyapunov_spectrum as lyapunov_spectrum  # noqa: E402
from .model import AttractorTemplate as AttractorTemplate  # noqa: E402
from .model import ODEModel as ODEModel  # noqa: E402
from .results import open_result as open_result  # noqa: E402
from .results import save as save  # noqa: E402
from .settings import Settings as Settings  # noqa: E402
from .stability import basin_stability as basin_stability  # noqa: E402
from .sweep import sweep as sweep  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "AttractorTemplate",
    "ODEModel",
    "Orbit",
    "Settings",
    "basin_stability",
    "basins_grid",
    "classify",
    "density_2d",
    "fixed_point",
    "lyapunov_spectrum",
    "refine_orbit",
    "histogram_1d",
    "plot",
    "defaults",
    "models",
    "open_result",
    "save",
    "sweep",
]
