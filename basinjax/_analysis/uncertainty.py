"""The uncertainty exponent from random pairs of initial conditions, in any dimension.

Grebogi, McDonald, Ott, Yorke (1983), "Final state sensitivity: an obstruction to
predictability", Phys. Lett. A 99, 415. A pair of initial conditions eps apart is
*uncertain* when its two ends reach different attractors. The share of uncertain
pairs scales as f(eps) ~ eps^alpha, and the basin boundary's box-counting dimension
is D = d - alpha (d: the dimension of the sampled region). alpha = 1 for a smooth
boundary; alpha < 1 means a fractal one, on which a gain of 10x in precision of the
initial condition buys only 10^alpha x in certainty of the outcome.

A grid needs points^d trials; random pairs need `pairs` per eps whatever d, which is
where sampling beats grids (the paper's 4-D spaces). The pairs are drawn uniformly
in `ranges` and pointed in uniformly random directions; eps is measured in units of
each coordinate's range, so every coordinate is perturbed in proportion to its range.
"""

from collections.abc import Callable

import jax.numpy as jnp
import jax.random as jr
import numpy as np
import xarray as xr

from .. import defaults
from .._float64 import float64
from .._model import ODEModel
from .._validate import check_positive_int, check_ranges, check_seed, coordinate_mask, warn_user
from . import powerlaw
from .structure import UNRESOLVED_CHOICES, _exponent_dataset, _labels


def _labeller(system, names, progress, settings, unresolved="basin"):
    """points -> (labels, -1 where there is no attractor; unresolved share)."""
    if isinstance(system, ODEModel):
        from .grids import classify

        def label(points):
            da = classify(system, points, progress=progress, **settings)
            # all unresolved: a NaN fit, not an error
            labels, _, share = _labels(da, check=False, unresolved=unresolved)
            return labels, share

        return label
    if callable(system):
        if settings:
            raise TypeError(f"settings {sorted(settings)} apply to an ODEModel only.")
        return lambda points: (_integer_labels(system(points), len(points)), 0.0)
    raise TypeError(f"`system` must be an ODEModel or a function points -> labels; got {system!r}.")


def _integer_labels(labels, m: int) -> np.ndarray:
    """A labelling function's output as int labels, refused (naming `system`) where it
    is not one int per point: a float label truncated would merge basins (0.25 and
    0.75 both 0), a NaN or inf one become "no attractor" unseen."""
    arr = np.asarray(labels)
    if arr.shape != (m,):
        raise ValueError(
            f"`system` must return one label per point, shape ({m},); got {arr.shape}."
        )
    if arr.dtype.kind in "iu":
        return arr.astype(np.int64)
    if arr.dtype.kind != "f" or not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
        bad = (
            arr[~np.isfinite(arr) | (arr != np.round(arr))][:3]
            if arr.dtype.kind == "f"
            else arr[:3]
        )
        raise ValueError(
            f"`system` must return integer labels (-1 for no attractor); got {bad.tolist()}."
        )
    return arr.astype(np.int64)


def _pairs(seed: int, pairs: int, low, high, eps, moved):
    """Uniform starts and their partners eps away in a random direction of the `moved`
    coordinates, both (len(eps), pairs, d)."""
    key = jr.key(seed)
    shape = (len(eps), pairs, len(low))
    u = np.asarray(jr.uniform(jr.fold_in(key, 0), shape, jnp.float64))
    g = np.asarray(jr.normal(jr.fold_in(key, 1), shape, jnp.float64))
    start = np.where(high > low, low + u * (high - low), low)
    g = np.where(moved, g, 0.0)
    direction = g / np.linalg.norm(g, axis=-1, keepdims=True)
    partner = start + np.asarray(eps)[:, None, None] * (high - low) * direction
    return start, partner


@float64
def uncertainty_exponent(
    system: ODEModel | Callable,
    ranges: dict,
    pairs: int = defaults.UNCERTAINTY_PAIRS,
    *,
    epsilons=defaults.UNCERTAINTY_EPSILONS,
    perturb=None,
    seed: int = 0,
    unresolved: str = "basin",
    progress: bool = True,
    **settings,
) -> xr.Dataset:
    """Uncertainty exponent alpha and boundary dimension D from random pairs.

    **Arguments:**

    - `system`: an `ODEModel` (pairs are labelled by `basinjax.classify`, in one run),
        or a function from points (m, d) to int labels, -1 for "no attractor" (a map,
        or a model of your own); `ranges`' keys then give the coordinate order.
    - `ranges`: as for `basin_stability`; coordinates held fixed are not perturbed.
    - `pairs`: pairs per size (default `defaults.UNCERTAINTY_PAIRS`).
    - `epsilons`: perturbation sizes, shares of each coordinate's range (default
        `defaults.UNCERTAINTY_EPSILONS`).
    - `perturb`: the coordinates to perturb (default: every varied one). Perturbing
        two, with the others still drawn at random, measures how tangled the basins
        are along that pair of coordinates, as the paper's 2-D density plots show.
    - `unresolved`: "basin" (an unresolved end is a basin of its own, as
        Attractors.jl counts it) or "drop" (pairs with one left out, which biases f
        low where the unresolved points sit on the boundary).
    - `seed`: the pairs' key (as `basin_stability`'s).
    - `progress`: a progress bar.
    - `**settings`: as for `basin_stability` (ODEModel only).

    **Returns:** a Dataset over `epsilon` with `uncertain` (share of uncertain pairs),
    `pairs` (pairs with both ends on an attractor), `fitted` (the sizes with
    `defaults.UNCERTAIN_MIN_PAIRS`+ uncertain pairs, the window), `alpha` (the slope of
    log f on log eps, weighted by the binomial variance of f: the sizes' pairs are
    independent), `alpha_stderr` (with the model error: scaled by sqrt(chi^2/dof)
    where one power law fits worse than its errors), `alpha_stderr_stat`,
    `chi2_per_dof` and `fit_pvalue` (the test of one power law), `local_alpha` and
    `local_alpha_stderr` over `epsilon_mid` (slopes between neighbouring sizes) and
    `dimension` = d - alpha, d the number of varied coordinates;
    `attrs["summary"]` says it in one line with the window.
    """
    names = system.names if isinstance(system, ODEModel) else tuple(ranges or {})
    low, high = check_ranges(ranges, names)
    if not (high > low).any():
        raise ValueError("`ranges` holds every coordinate fixed: there is nothing to perturb.")
    pairs = check_positive_int(pairs, "pairs", minimum=10)
    seed = check_seed(seed)
    eps = np.asarray(epsilons, float)
    if (eps.ndim != 1 or len(np.unique(eps)) < 3 or len(np.unique(eps)) != len(eps)
            or not ((eps > 0) & (eps < 1)).all()):  # fmt: skip
        raise ValueError(f"`epsilons` must hold at least 3 distinct sizes in (0, 1); got {eps}.")
    eps = np.sort(eps)
    if unresolved not in UNRESOLVED_CHOICES:
        raise ValueError(f"`unresolved` must be one of {UNRESOLVED_CHOICES}; got {unresolved!r}.")
    varied = coordinate_mask(perturb, names, allowed=high > low)
    label = _labeller(system, names, progress, settings, unresolved)
    start, partner = _pairs(seed, pairs, low, high, eps, varied)
    d = start.shape[-1]
    both, share = label(np.concatenate([start.reshape(-1, d), partner.reshape(-1, d)]))
    if share > defaults.FAILED_SHARE:
        warn_user(
            f"{share:.1%} of the pairs' ends are unresolved; they are "
            + ("left out" if unresolved == "drop" else "a basin of their own")
            + " (`unresolved=`): settle them (a finer step, a longer budget) first."
        )
    a, b = both[: start[..., 0].size], both[start[..., 0].size :]
    a, b = a.reshape(len(eps), pairs), b.reshape(len(eps), pairs)
    ok = (a >= 0) & (b >= 0)
    used = ok.sum(axis=1)
    uncertain = ((a != b) & ok).sum(axis=1)
    f = uncertain / np.maximum(used, 1)
    fitted = uncertain >= defaults.UNCERTAIN_MIN_PAIRS
    gap = np.full(max(int(fitted.sum()) - 1, 0), np.nan)
    fit, local = {"alpha": np.nan, "alpha_stderr": np.nan}, {"local": gap, "local_se": gap}
    if fitted.sum() >= 3:
        cov = powerlaw.binomial_cov(uncertain[fitted], used[fitted])
        fit, local = powerlaw.fit_exponent(eps[fitted], f[fitted], cov)
    else:  # the shares measured are kept: the user sees them and no work is lost
        fit.update(alpha_stderr_stat=np.nan, chi2_per_dof=np.nan, fit_pvalue=np.nan, fit_dof=0)
        warn_user(
            f"alpha is NaN: only {int(fitted.sum())} size(s) gave "
            f"{defaults.UNCERTAIN_MIN_PAIRS}+ uncertain "
            f"pairs ({uncertain.tolist()} of {used.tolist()}); use larger `epsilons` or "
            "more `pairs`."
        )
    fit.update(fitted=fitted, local=local)
    extra = {"pairs": ("epsilon", used, {"long_name": "pairs with both ends on an attractor"})}
    d_varied = int((high > low).sum())
    ds = _exponent_dataset(
        "epsilon", eps, f, fit=fit, d=d_varied, method="random pairs", extra=extra
    )
    ds.attrs.update(seed=seed, pairs_per_size=pairs, perturbed=" ".join(np.array(names)[varied]),
                    unresolved=unresolved, unresolved_share=share)  # fmt: skip
    return ds
