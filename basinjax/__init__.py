"""basinjax: sample-based basin stability of multi-DoF dynamical systems, in JAX.

Implements Brzeski, Belardinelli, Lenci, Perlikowski (2018), "Revealing compactness of
basins of attraction of multi-DoF dynamical systems".

Importing basinjax changes no global JAX setting. Its computations run in float64
(inside `jax.enable_x64(True)`, see `basinjax._float64`): the method compares
stroboscopic samples to 1e-5, which float32 cannot do reliably over long transients.
Pass `dtype="float32"` to a run where the loss is acceptable. JAX's persistent
compilation cache is opt-in: `basinjax.enable_compilation_cache()`.
"""

from . import defaults as defaults
from . import models as models
from . import results as results
from ._cache import enable_compilation_cache as enable_compilation_cache
from .basins import attractor_names as attractor_names
from .basins import basins_grid as basins_grid
from .basins import classify as classify
from .conditional import compactness as compactness
from .conditional import density_2d as density_2d
from .conditional import histogram_1d as histogram_1d
from .continuation import continuation as continuation
from .floquet import Orbit as Orbit
from .floquet import fixed_point as fixed_point
from .floquet import refine_orbit as refine_orbit
from .lyapunov import lyapunov_spectrum as lyapunov_spectrum
from .model import AttractorTemplate as AttractorTemplate
from .model import ODEModel as ODEModel
from .results import load_result as load_result
from .results import open_result as open_result
from .results import save as save
from .results import table as table
from .settings import Settings as Settings
from .shock import minimal_fatal_shock as minimal_fatal_shock
from .stability import basin_stability as basin_stability
from .store import StoreInUse as StoreInUse
from .store import StoreMismatch as StoreMismatch
from .structure import basin_entropy as basin_entropy
from .structure import fractal_test as fractal_test
from .structure import uncertainty_exponent_grid as uncertainty_exponent_grid
from .structure import wada_test as wada_test
from .sweep import sweep as sweep
from .tipping import tipping_probabilities as tipping_probabilities
from .uncertainty import uncertainty_exponent as uncertainty_exponent

__version__ = "0.1.0"


def __getattr__(name):
    # `bj.plot` imports matplotlib only when a figure is asked for (import time).
    if name == "plot":
        import importlib

        return importlib.import_module(".plot", __name__)
    raise AttributeError(f"module 'basinjax' has no attribute {name!r}")


__all__ = [
    "AttractorTemplate",
    "StoreInUse",
    "StoreMismatch",
    "attractor_names",
    "basin_entropy",
    "compactness",
    "continuation",
    "fractal_test",
    "minimal_fatal_shock",
    "tipping_probabilities",
    "uncertainty_exponent",
    "uncertainty_exponent_grid",
    "wada_test",
    "enable_compilation_cache",
    "load_result",
    "table",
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
