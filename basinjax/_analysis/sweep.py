"""Basin stability as a control parameter varies: one run per value, one Dataset."""

import math
from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr

from .._float64 import float64
from .._io.intervals import probability_vars
from .._model import ODEModel
from .._run.basin_stability import basin_stability, check_model
from .._validate import is_real


def parameter_values(values) -> list[float]:
    """The swept values, all checked before the first run (no finished run is lost to
    a bad value further on)."""
    values = list(values)
    if not values:
        raise ValueError("`values` must hold at least one parameter value.")
    for v in values:
        if not is_real(v):
            raise TypeError(f"`values` must hold real numbers; got {v!r}.")
        if not math.isfinite(float(v)):
            raise ValueError(f"`values` must be finite; got {v!r}.")
    return [float(v) for v in values]


def model_builder(model, name: str) -> Callable[[float], ODEModel]:
    """value -> the model at that value: `args[name]` replaced, or the user's factory.
    The value is a numpy scalar, so models at all values share one compilation."""
    if isinstance(model, ODEModel):
        if name not in (model.args or {}):
            raise ValueError(
                f"`{name}` is not a parameter of {model.name}; it has {sorted(model.args or {})}."
            )
        return lambda v: model.with_args(**{name: np.asarray(float(v))})
    if callable(model):
        return model
    raise TypeError(f"`model` must be an ODEModel or a function value -> ODEModel; got {model!r}.")


def models_at(build: Callable[[float], ODEModel], values: list[float], name: str) -> list:
    """The model at every value, built and checked before any run: each an `ODEModel`
    with the first one's state (a factory that changes it is refused up front, not
    after the first values have run)."""
    models = []
    for v in values:
        m = build(v)
        check_model(m)
        if models and m.names != models[0].names:
            raise ValueError(
                f"`model` at {name}={v:g} has the state {m.names}, at {name}={values[0]:g} "
                f"{models[0].names}: every value must keep the same state coordinates."
            )
        models.append(m)
    return models


@float64
def sweep(
    model: ODEModel | Callable[[float], ODEModel],
    name: str,
    values: Sequence[float],
    ranges: dict,
    n: int,
    *,
    seed: int = 0,
    progress: bool = True,
    **settings,
) -> xr.Dataset:
    """Basin stability of each attractor over a range of one parameter.

    **Arguments:**

    - `model`: an `ODEModel` whose `args[name]` is varied, or a function
        `value -> ODEModel`. A model's `args` hold only independent parameters (the
        built-in models compute derived ones, such as the bell's inertia from `lr`,
        inside their functions), so varying any of them does what it says.
    - `name`, `values`: the parameter and its values.
    - `ranges`, `n`, `seed`, `**settings`: as for `basin_stability`; every value uses
        the same seed, hence the same initial conditions (smoother curves).
    - `progress`: a progress bar over the values.

    **Returns:** a Dataset over (`name`, `attractor`) with `count`, `probability`,
    `stderr`, `ci_low`, `ci_high`. Attractors are matched across values by name
    (templates keep them apart), absent ones count 0; `continuation` matches them by
    where they are in state space instead, and records births and deaths.
    """
    values = parameter_values(values)
    models = models_at(model_builder(model, name), values, name)
    runs, attrs = [], {}
    for m in models:
        res = basin_stability(m, ranges, n, seed=seed, progress=progress, **settings)
        runs.append(res["count"])
        attrs = attrs or {  # provenance of the runs, less what varies
            k: a for k, a in res.attrs.items() if k not in (f"param_{name}", "hint")
        }
    names = []
    for r in runs:
        names += [a for a in r.attractor.values if a not in names]
    counts = np.stack(
        [[int(r.sel(attractor=a)) if a in r.attractor else 0 for a in names] for r in runs]
    )
    dims = (name, "attractor")
    ds = xr.Dataset(
        {"count": (dims, counts), **probability_vars(counts, np.full((len(values), 1), n), dims)},
        coords={name: np.asarray(values, float), "attractor": np.array(names, dtype=object)},
        attrs={**attrs, "method": "sweep", "parameter": name},
    )
    return ds
