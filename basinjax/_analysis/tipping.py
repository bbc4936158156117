"""Tipping probabilities between two parameter values (Kaszas, Feudel, Tel 2019,
Sci. Rep. 9, 8654; Attractors.jl's `tipping_probabilities`).

When a parameter jumps from p1 to p2, a state in the basin of attractor A at p1 ends
on whichever attractor of p2 owns its basin there. The tipping probability P(A -> B)
is the share of A's basin at p1 that lies in B's basin at p2:

    P(A -> B) = |basin_A(p1) & basin_B(p2)| / |basin_A(p1)|,

measured on the same initial conditions classified at both values: two
`basin_stability` results with the same `seed`, `ranges` and `n` (or two grids).
Each row sums to 1 over destinations. The state a trial starts from stands for the
basin, not the attractor: for the probability that a state *on* A tips, start the
trials on A (`classify` at p2 of states taken from A at p1).
"""

import numpy as np
import xarray as xr

from .._io.intervals import probability_vars
from .grids import attractor_names


def _labels(res, which: str) -> tuple[np.ndarray, list[str], dict]:
    """(labels, names, initial conditions by coordinate name) of a result or a grid."""
    if isinstance(res, xr.Dataset) and "label" in res:
        names = [str(a) for a in res.attractor.values]
        initial = {
            str(c): res[c].values for c in res.coords if res[c].dims == ("trial",) and c != "trial"
        }
        return res.label.values, names, initial
    if isinstance(res, xr.DataArray) and "flag_meanings" in res.attrs:
        axes = np.meshgrid(*[res[d].values for d in res.dims], indexing="ij")
        return (
            res.values.ravel(),
            attractor_names(res),
            {str(d): a.ravel() for d, a in zip(res.dims, axes, strict=True)},
        )
    raise TypeError(
        f"`{which}` must be a basin_stability result with its trials (keep_trials=True) "
        f"or a basins_grid result; got {type(res).__name__}."
    )


def tipping_probabilities(before, after) -> xr.Dataset:
    """P(A -> B): the share of A's basin before that lies in B's basin after.

    **Arguments:**

    - `before`, `after`: `basin_stability` results at the two parameter values from
        the same initial conditions (same `seed`, `ranges`, `n`), or two `basins_grid`
        results on the same grid.

    **Returns:** a Dataset over (`from`, `to`), the attractors of `before` and of
    `after`: `count` (trials in both basins), `probability` (count over the trials
    in the `from` basin; NaN for an attractor no trial reached), with its `stderr`
    and Clopper-Pearson interval, and `trials` per `from`.
    """
    a, names_a, y_a = _labels(before, "before")
    b, names_b, y_b = _labels(after, "after")
    # Matched by coordinate name, not by position: the same state written in another
    # order is the same state only if every named coordinate starts where it did.
    same = set(y_a) == set(y_b) and all(
        y_a[c].shape == y_b[c].shape and np.array_equal(y_a[c], y_b[c]) for c in y_a
    )
    if not same:
        raise ValueError(
            "`before` and `after` must start from the same initial conditions (compared "
            f"by coordinate name: {sorted(y_a)} and {sorted(y_b)}): run both with the "
            "same `seed`, `ranges`, `n` and state order (or the same grid)."
        )
    count = np.zeros((len(names_a), len(names_b)), np.int64)
    np.add.at(count, (a, b), 1)
    trials = count.sum(axis=1)
    dims = ("from", "to")
    return xr.Dataset(
        {
            "count": (dims, count, {"long_name": "trials in both basins"}),
            **probability_vars(count, trials[:, None], dims),
            "trials": ("from", trials, {"long_name": "trials in the basin before"}),
        },
        coords={"from": np.array(names_a, dtype=object), "to": np.array(names_b, dtype=object)},
        attrs={"method": "tipping_probabilities (Kaszas, Feudel, Tel 2019)"},
    )
