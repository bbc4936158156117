"""Classical basins of attraction: labels over a regular grid of initial conditions.

The grid runs through the same engine and identification as `basin_stability`, and
its unresolved trials are placed by proximity and regrouped by features as there, so
a grid point and a random trial at the same initial condition reach the same
attractor (Fig. 3c-d and the 3-D projections of Fig. 2 in Brzeski et al. 2018). The
names may differ where `basin_stability`'s recheck renames an entry (a chaotic set
found to be a transient, `T`): the grid does not run the recheck.
"""

import json
import numbers

import numpy as np
import xarray as xr

from .._engine.step import as_dtype
from .._float64 import float64
from .._model import ODEModel
from .._run import driver
from .._run.basin_stability import check_model, placed, resolve_settings
from .._validate import check_positive_int, is_real, warn_user


def _check_grid(model: ODEModel, grid, fixed):
    if not isinstance(grid, dict):
        raise ValueError(f"`grid` must be a dict name -> (low, high, points); got {grid!r}.")
    # A single number holds a coordinate fixed, as in `basin_stability`'s ranges.
    values = {n: v for n, v in grid.items() if is_real(v)}
    grid = {n: v for n, v in grid.items() if n not in values}
    if not 1 <= len(grid) <= 3:
        raise ValueError(
            "`grid` must have 1 to 3 coordinates name -> (low, high, points) (single "
            f"numbers hold the others fixed); got {len(grid)}."
        )
    both = set(values) & set(fixed or {})
    if both:
        raise ValueError(f"{sorted(both)} are given a value in both `grid` and `fixed`.")
    fixed = {**dict(fixed or {}), **values}
    axes = {}
    for name, spec in grid.items():
        if name not in model.names:
            raise ValueError(f"`grid` coordinate {name!r} is not in the state {model.names}.")
        try:
            lo, hi, points = spec
        except (TypeError, ValueError):
            raise TypeError(
                f"`grid[{name!r}]` must be (low, high, points); got {spec!r}."
            ) from None
        points = check_positive_int(points, f"grid[{name!r}] points", minimum=2)
        if not (np.isfinite([lo, hi]).all() and lo < hi):
            raise ValueError(f"`grid[{name!r}]` needs finite low < high; got ({lo}, {hi}).")
        axes[name] = np.linspace(float(lo), float(hi), points)
    both = set(grid) & set(fixed)
    if both:
        raise ValueError(f"{sorted(both)} are in both `grid` and `fixed`.")
    missing = [n for n in model.names if n not in grid and n not in fixed]
    if missing:
        raise ValueError(f"`fixed` must give a value for {missing} (not on the grid).")
    unknown = [n for n in fixed if n not in model.names]
    if unknown:
        raise ValueError(
            f"`fixed` has unknown coordinate(s) {unknown}; the state is {model.names}."
        )
    for n, v in fixed.items():
        if not isinstance(v, numbers.Real) or not np.isfinite(v):
            raise ValueError(f"`fixed[{n!r}]` must be a finite number; got {v!r}.")
    return axes, {k: float(v) for k, v in fixed.items()}


def _flag_attrs(model: ODEModel, s, names: list[str]) -> dict:
    """CF category attrs (decode with `attractor_names`) and the run's provenance."""
    from .._io.results import provenance

    flags = {"flag_values": np.arange(len(names)), "flag_meanings": " ".join(names)}
    return {**flags, **provenance(model, s, {"method": "classify"})}


@float64
def classify(model: ODEModel, initial, *, progress: bool = True, **settings) -> xr.DataArray:
    """The attractor reached from each of the given initial conditions.

    **Arguments:**

    - `model`: an `ODEModel`.
    - `initial`: an array of shape (point, state), ordered as `model.names`.
    - `progress`: a progress bar.
    - `**settings`: as for `basin_stability`.

    **Returns:** an int `DataArray` over `point` (the initial conditions as coordinates
    named after the state), with the CF category attrs `flag_values`/`flag_meanings`.
    """
    check_model(model)
    y0 = np.asarray(initial, dtype=float)
    if y0.ndim != 2 or y0.shape[1] != model.dim or y0.shape[0] == 0:
        raise ValueError(
            f"`initial` must have shape (points, {model.dim}) ordered as {model.names}; "
            f"got {y0.shape}."
        )
    if not np.isfinite(y0).all():
        raise ValueError("`initial` must be finite.")
    s = resolve_settings(model, settings)
    dtype = as_dtype(s.dtype)
    model.check_vector_field(dtype)
    out = driver.run(
        model, s, lambda idx: y0[idx], len(y0), progress=progress, description="points"
    )
    # Placed as `basin_stability`'s trials are: a point and a random trial from the
    # same state reach the same attractor.
    out, refused = placed(model, s, out)
    if refused:
        warn_user(" ".join(refused))
    coords = {
        n: ("point", y0[:, i], {"long_name": model.label_of(n)}) for i, n in enumerate(model.names)
    }
    return xr.DataArray(
        out.label,
        dims=("point",),
        coords=coords,
        name="label",
        attrs=_flag_attrs(model, s, out.names),
    )


@float64
def basins_grid(
    model: ODEModel, grid: dict, fixed: dict | None = None, *, progress: bool = True, **settings
) -> xr.DataArray:
    """Label every point of a 1-3 dimensional grid of initial conditions.

    **Arguments:**

    - `model`: an `ODEModel`.
    - `grid`: `{name: (low, high, points)}` for 1 to 3 coordinates, and a single
        number for each other coordinate (held fixed, as in `basin_stability`'s
        ranges), e.g. `{"phi": (-pi, pi, 200), "phidot": (-4, 4, 200), "x": -0.18,
        "xdot": 1.70}`.
    - `fixed`: the same values as a separate dict (the older form), e.g.
        `{"x": -0.18, "xdot": 1.70}`.
    - `progress`: a progress bar.
    - `**settings`: as for `basin_stability`.

    **Returns:** an int `DataArray` named `label` with one dim per grid coordinate.
    Its codes follow the CF convention for categories: `attrs["flag_values"]` and
    `attrs["flag_meanings"]` (the attractor names, space separated); names match
    `basin_stability`'s where the model's templates name the attractors.
    """
    check_model(model)
    axes, fixed = _check_grid(model, grid, fixed)
    mesh = dict(zip(axes, np.meshgrid(*axes.values(), indexing="ij"), strict=True))
    shape = next(iter(mesh.values())).shape
    y0 = np.stack(
        [
            mesh[n].ravel() if n in mesh else np.full(mesh[next(iter(mesh))].size, fixed[n])
            for n in model.names
        ],
        axis=1,
    )
    points = classify(model, y0, progress=progress, **settings)
    da = xr.DataArray(
        points.values.reshape(shape),
        dims=tuple(axes),
        coords={
            name: (name, values, {"long_name": model.label_of(name)})
            for name, values in axes.items()
        },
        name="label",
        attrs={**points.attrs, "method": "basins_grid", "fixed": json.dumps(fixed)},
    )
    return da


def attractor_names(da: xr.DataArray) -> list[str]:
    """The attractor names of a labelled grid, indexed by label code."""
    return da.attrs["flag_meanings"].split()
