"""Conditional probabilities: how basin stability depends on one or two initial coordinates.

From a result of `basin_stability`, without integrating again: bin the trials by one
initial coordinate (the others stay random), Fig. 2 and 4 of Brzeski et al. (2018), or
by two (Fig. 3, 5, 7, 8), and give each attractor's probability per bin with counts
and Clopper-Pearson intervals. Binning is `numpy.histogramdd` over (label, coordinates), so a
result with millions of trials, or loaded from disk, bins in one vectorised pass.

**Roughness, the paper's reading as a number.** The paper reads a histogram that is
*scattered* from bin to bin as the sign of a fractal, non-compact basin, and a clear
trend as that of a compact one. `dispersion` compares each bin with the mean of its
two neighbours, in units of the binomial noise of that difference:

    z_i = (p_i - (p_{i-1} + p_{i+1}) / 2) / sqrt(v_i + (v_{i-1} + v_{i+1}) / 4),

with v the binomial variance of each bin. A smooth curve (any trend, even a steep one,
is locally linear) gives z ~ N(0, 1): `roughness` = mean(z^2) ~ 1. Scatter beyond
sampling noise (the conditional probability jumping between neighbouring bins) gives
`roughness` >> 1. It can only see structure larger than the noise: with few trials
per bin every histogram looks smooth, so read it together with `trials`.
"""

import json

import numpy as np
import xarray as xr

from .. import defaults
from .._io.intervals import probability_vars


def _range_of(res: xr.Dataset, coord: str) -> tuple[float, float]:
    """The sampled range of `coord` (from the provenance), else the data's extent."""
    ranges = json.loads(res.attrs.get("ranges", "{}"))
    if coord in ranges and ranges[coord][0] < ranges[coord][1]:
        return tuple(ranges[coord])
    values = res[coord].values
    return float(values.min()), float(np.nextafter(values.max(), np.inf))


def _check(res, coords, bins):
    if not isinstance(res, xr.Dataset) or "attractor" not in res.coords:
        raise TypeError("`res` must be a result Dataset of basinjax.basin_stability.")
    if "label" not in res:
        raise ValueError(
            "`res` holds counts only (run with keep_trials=False): histograms and density "
            "plots need the per-trial data. Run again with keep_trials=True (with the "
            "same store, nothing is integrated again)."
        )
    for c in coords:
        if c not in res.coords or res[c].dims != ("trial",):
            initial = [k for k in res.coords if res[k].dims == ("trial",) and k != "trial"]
            raise ValueError(f"`{c}` is not an initial coordinate of `res`; it has {initial}.")
        lo, hi = _range_of(res, c)
        if not lo < hi:
            raise ValueError(f"`{c}` was held fixed in `res`: there is nothing to bin.")
    for b in bins:
        if isinstance(b, bool) or not isinstance(b, int | np.integer) or b < 1:
            raise ValueError(f"`bins` must be positive ints; got {b!r}.")


def _binned(res: xr.Dataset, coords: tuple[str, ...], bins: tuple[int, ...]) -> xr.Dataset:
    names = res.attractor.values
    edges = [np.linspace(*_range_of(res, c), b + 1) for c, b in zip(coords, bins, strict=True)]
    sample = [res.label.values] + [res[c].values for c in coords]
    label_edges = np.arange(len(names) + 1) - 0.5
    counts, _ = np.histogramdd(sample, bins=[label_edges, *edges])
    counts = counts.astype(np.int64)
    trials = counts.sum(axis=0)
    dims = ("attractor", *(f"{c}_bin" for c in coords))
    data = {
        "count": (dims, counts, {"long_name": "trials reaching the attractor"}),
        "trials": (dims[1:], trials, {"long_name": "trials in the bin"}),
        **probability_vars(counts, trials, dims),
        "overall": ("attractor", res.probability.values, {"long_name": "overall probability"}),
    }
    coords_out = {"attractor": names}
    for c, e in zip(coords, edges, strict=True):
        attrs = dict(res[c].attrs)
        coords_out[f"{c}_bin"] = (f"{c}_bin", (e[:-1] + e[1:]) / 2, attrs)
        coords_out[f"{c}_low"] = (f"{c}_bin", e[:-1])
        coords_out[f"{c}_high"] = (f"{c}_bin", e[1:])
    attrs = {k: v for k, v in res.attrs.items()}
    attrs["binned"] = json.dumps(list(coords))
    return xr.Dataset(data, coords=coords_out, attrs=attrs)


def histogram_1d(res: xr.Dataset, coord: str, bins: int = defaults.HISTOGRAM_BINS) -> xr.Dataset:
    """Probability of each attractor per bin of one initial coordinate (Fig. 2, 4).

    **Arguments:**

    - `res`: a result of `basin_stability` (or one loaded with `open_result`).
    - `coord`: the initial coordinate to bin, e.g. `"phi"`.
    - `bins`: equal bins over the sampled range (default 42, as in the paper).

    **Returns:** a Dataset with dims (`attractor`, `<coord>_bin`): `probability`,
    `stderr`, `ci_low`, `ci_high`, `count` per attractor and bin, `trials` per bin,
    `overall` per attractor, `dispersion` (z of each bin against its neighbours) and
    `roughness` (mean z^2 per attractor; ~1 smooth, >>1 scattered; see module doc).
    Bin centres are the `<coord>_bin` coordinate, edges `<coord>_low`/`<coord>_high`.
    """
    _check(res, (coord,), (bins,))
    out = _binned(res, (coord,), (bins,))
    z = _dispersion(out.probability.values, out.trials.values)
    out["dispersion"] = (out.probability.dims, z, {"long_name": "z against neighbour mean"})
    finite = np.isfinite(z)
    with np.errstate(invalid="ignore", divide="ignore"):  # attractors never reached: NaN
        rough = np.where(finite, z**2, 0).sum(axis=1) / finite.sum(axis=1)
    out["roughness"] = ("attractor", rough, {"long_name": "mean squared dispersion"})
    return out


def compactness(res: xr.Dataset, bins: int = defaults.HISTOGRAM_BINS) -> xr.Dataset:
    """The paper's compactness reading as numbers: `roughness` of every attractor's
    1-D histogram along every sampled coordinate (`histogram_1d`).

    ~1: the probability varies smoothly with that coordinate (a compact basin in that
    direction, Brzeski et al. 2018's "clear trend"); >> 1: it jumps from bin to bin
    beyond sampling noise (a scattered, fractal-like basin). Basin entropy and the
    uncertainty exponent (`basinjax.structure`, `basinjax.uncertainty`) measure the
    same tangling directly; roughness needs no grid and no new integration.

    **Returns:** a Dataset over (`attractor`, `coordinate`) with `roughness`, and
    `trials_per_bin` (below ~100 roughness cannot see structure: read it with that).
    """
    _check(res, (), (bins,))
    ranges = json.loads(res.attrs.get("ranges", "{}"))
    coords = [c for c, (lo, hi) in ranges.items() if lo < hi and c in res.coords]
    if not coords:
        raise ValueError("`res` has no sampled coordinate (its `ranges` attr is missing).")
    rough = [histogram_1d(res, c, bins)["roughness"] for c in coords]
    out = xr.concat(rough, dim=xr.DataArray(coords, dims="coordinate", name="coordinate"))
    return xr.Dataset(
        {
            "roughness": out.transpose("attractor", "coordinate"),
            "trials_per_bin": ((), res.sizes["trial"] / bins, {"long_name": "mean trials a bin"}),
        },
        attrs={"bins": bins, "method": "compactness (histogram roughness)"},
    )


def _dispersion(p: np.ndarray, trials: np.ndarray) -> np.ndarray:
    """z of each interior bin against the mean of its neighbours (NaN at the ends)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        v = p * (1 - p) / trials
        # A bin with p = 0 or 1 has zero estimated variance; use the neighbours' p
        # for the noise estimate so that such bins do not give infinite z.
        mid = (p[:, :-2] + p[:, 2:]) / 2
        v_mid = mid * (1 - mid) / trials[1:-1]
        noise = np.maximum(v[:, 1:-1], v_mid) + (v[:, :-2] + v[:, 2:]) / 4
        z = (p[:, 1:-1] - mid) / np.sqrt(noise)
    z = np.where(noise > 0, z, np.nan)
    edge = np.full((p.shape[0], 1), np.nan)
    return np.concatenate([edge, z, edge], axis=1) if p.shape[1] >= 3 else np.full_like(p, np.nan)


def blank_cells(dens: xr.Dataset, min_trials: int = defaults.MIN_CELL_TRIALS) -> int:
    """Cells of a `density_2d` result that plots mask (fewer than `min_trials`)."""
    return int((dens.trials < min_trials).sum())


def density_bins(n: int) -> int:
    """Bins per axis for `n` trials: ~`DENSITY_TRIALS_PER_CELL` a cell, 4 to
    `DENSITY_BINS`."""
    per_axis = int(np.sqrt(n / defaults.DENSITY_TRIALS_PER_CELL))
    return int(np.clip(per_axis, 4, defaults.DENSITY_BINS))


def density_2d(res: xr.Dataset, coords: tuple[str, str], bins=None) -> xr.Dataset:
    """Conditional probability of each attractor per cell of two initial coordinates
    (Fig. 3, 5, 8): P(attractor | cell), not a density of trials.

    **Arguments:**

    - `res`: a result of `basin_stability`.
    - `coords`: two initial coordinates, e.g. `("phi", "phidot")`.
    - `bins`: an int for both, or a pair; default: chosen from the trials
        (`density_bins`: ~25 trials a cell, at most 30 x 30).

    **Returns:** a Dataset with dims (`attractor`, `<a>_bin`, `<b>_bin`) holding
    `probability`, `stderr`, `ci_low`, `ci_high`, `count`, and `trials` per cell, so
    that sparse cells can be masked (`probability.where(trials >= 20)`).
    """
    if isinstance(coords, str) or len(coords) != 2 or coords[0] == coords[1]:
        raise ValueError(f"`coords` must be two different coordinate names; got {coords!r}.")
    if bins is None:
        bins = density_bins(res.sizes.get("trial", 0))
    bins = (bins, bins) if isinstance(bins, int | np.integer) else tuple(bins)
    if len(bins) != 2:
        raise ValueError(f"`bins` must be an int or a pair of ints; got {bins!r}.")
    _check(res, tuple(coords), bins)
    return _binned(res, tuple(coords), bins)
