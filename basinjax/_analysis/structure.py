"""How tangled basins are, measured on a grid of labels (`basins_grid`, or any int array).

- `basin_entropy`: Daza et al. (2016), Sci. Rep. 6, 31416. The grid is cut into boxes
  of `box` points a side; each box's Gibbs entropy over the basins it holds is
  averaged over all boxes (`Sb`, uncertainty per unit of phase space) and over the
  boxes that hold two basins or more (`Sbb`, uncertainty on the boundary). `Sbb >
  log 2` is sufficient for a fractal boundary.
- `fractal_test`: Puy et al. (2021), Commun. Nonlinear Sci. Numer. Simul. 95, 105588.
  `Sbb` from random balls, against its value for a smooth boundary.
- `uncertainty_exponent_grid`: the share f of pairs of points eps apart that lie in
  different basins scales as eps^alpha (Grebogi, McDonald, Ott, Yorke 1983); the
  boundary's box-counting dimension is D = d - alpha. alpha = 1 for smooth
  boundaries, < 1 for fractal ones.
  `basinjax.uncertainty.uncertainty_exponent` measures it from random pairs, no grid.
- `wada_test`: Daza et al. (2018), Sci. Rep. 8, 9954, the merging method. Each basin
  against all the others merged has a boundary; the basins are Wada when these
  boundaries are one and the same set, seen at a resolution of `radius` points. A
  screen: the verdict by refinement is `basinjax.wada_refinement` (`wada.py`).

Points labelled `unresolved` on a `basins_grid` result count as a basin of their own
by default (`unresolved="basin"`, as Attractors.jl counts them; `wada_test` excepted,
see there): where the method
failed on a boundary, leaving them out (`unresolved="drop"`) would hide the boundary
and bias `Sbb` and alpha low. Every result says how many there were
(`attrs["unresolved_share"]`), with a warning above `defaults.FAILED_SHARE`.
`diverged` always counts as a basin (escape is a final state).
"""

import numpy as np
import xarray as xr

from .. import defaults
from .._status import UNRESOLVED
from .._validate import warn_user

# Boundary basin entropy of a smooth boundary between two basins, seen in random
# balls (Puy et al. 2021, Table 1, d = 1 ... 5); beyond 5 their fit 0.898 d^-0.4995.
SMOOTH_SBB = (0.499999, 0.4395093, 0.39609176, 0.36319428, 0.33722572)


UNRESOLVED_CHOICES = ("basin", "drop")


def _labels(grid, check: bool = True, unresolved: str = "basin"):
    """(int labels with -1 where there is no basin, the names if the grid has them, the
    share of unresolved points); `unresolved` "basin" keeps them as a label of their
    own, "drop" makes them -1; `check`: refuse a grid with no basin at all."""
    if unresolved not in UNRESOLVED_CHOICES:
        raise ValueError(f"`unresolved` must be one of {UNRESOLVED_CHOICES}; got {unresolved!r}.")
    if isinstance(grid, xr.DataArray):
        values = np.asarray(grid.values)
        names = grid.attrs.get("flag_meanings", "").split() or None
    else:
        values, names = np.asarray(grid), None
    if values.ndim < 1 or values.size == 0 or not np.issubdtype(values.dtype, np.integer):
        raise TypeError(
            "`grid` must be a non-empty int array of labels or a `basins_grid` result; "
            f"got dtype {values.dtype}, shape {values.shape}."
        )
    values = values.astype(np.int64)
    share = 0.0
    if names is not None and UNRESOLVED in names:
        here = values == names.index(UNRESOLVED)
        share = float(here.mean())
        if unresolved == "drop":
            values = np.where(here, -1, values)
        if check and share > defaults.FAILED_SHARE:
            warn_user(
                f"{share:.1%} of the grid's points are unresolved; they are "
                + ("left out of" if unresolved == "drop" else "a basin of their own in")
                + " the measure (`unresolved=`). Where they sit on a boundary the measure "
                "changes with that choice: settle them (a finer step, a longer budget) first."
            )
    if check and ((values < 0).all() or share == 1.0):
        raise ValueError("`grid` has no point on an attractor (all unresolved or negative).")
    return values, names, share


def _check_size(value, name: str, most: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"`{name}` must be a positive int; got {value!r}.")
    if value > most:
        raise ValueError(f"`{name}` = {value} is larger than the grid allows ({most}).")
    return int(value)


def _boxes(labels: np.ndarray, box: int) -> np.ndarray:
    """(boxes, box**d) labels: the grid cut into whole boxes (a ragged edge dropped)."""
    d = labels.ndim
    whole = tuple(s // box for s in labels.shape)
    trimmed = labels[tuple(slice(0, w * box) for w in whole)]
    split = trimmed.reshape(sum(((w, box) for w in whole), ()))
    order = tuple(range(0, 2 * d, 2)) + tuple(range(1, 2 * d, 2))
    return split.transpose(order).reshape(int(np.prod(whole)), box**d)


def _entropy(cells: np.ndarray) -> np.ndarray:
    """Gibbs entropy (nats) of each row's labels; cells labelled -1 are left out."""
    codes = np.unique(cells[cells >= 0])
    if not len(codes):
        return np.full(len(cells), np.nan)
    counts = np.stack([(cells == c).sum(axis=1) for c in codes], axis=1).astype(float)
    total = counts.sum(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = counts / total
        h = -np.where(p > 0, p * np.log(p), 0.0).sum(axis=1)
    return np.where(total[:, 0] > 0, h, np.nan)


def basin_entropy(
    grid, box: int = defaults.ENTROPY_BOX, *, unresolved: str = "basin"
) -> xr.Dataset:
    """Basin entropy `Sb` and boundary basin entropy `Sbb` (Daza et al. 2016).

    **Arguments:**

    - `grid`: a `basins_grid` result (1-3 dims) or an int array of labels.
    - `box`: the side of a box, in grid points (default `defaults.ENTROPY_BOX`).
        Values compare between grids only at the same box size in state units.
    - `unresolved`: "basin" (unresolved points a basin of their own) or "drop".

    **Returns:** a Dataset with `Sb`, `Sbb` (nats; at most log of the number of
    basins), `boundary_share` (share of boxes on the boundary: `Sb = boundary_share *
    Sbb`) and `fractal` (`Sbb > log 2`, the sufficient condition; False does not
    prove a smooth boundary, see `fractal_test`).
    """
    labels, _, share = _labels(grid, unresolved=unresolved)
    box = _check_size(box, "box", min(labels.shape))
    h = _entropy(_boxes(labels, box))
    h = h[np.isfinite(h)]
    boundary = h > 0
    sbb = float(h[boundary].mean()) if boundary.any() else 0.0
    return xr.Dataset(
        {
            "Sb": ((), float(h.mean()), {"long_name": "basin entropy (nats)"}),
            "Sbb": ((), sbb, {"long_name": "boundary basin entropy (nats)"}),
            "boundary_share": ((), float(boundary.mean()), {"long_name": "boxes on a boundary"}),
            "fractal": ((), bool(sbb > np.log(2)), {"long_name": "Sbb > log 2"}),
        },
        attrs={
            "box": box,
            "boxes": len(h),
            "method": "basin_entropy (Daza et al. 2016)",
            "unresolved": unresolved,
            "unresolved_share": share,
        },  # fmt: skip
    )


def smooth_sbb(d: int) -> float:
    """Boundary basin entropy of a smooth two-basin boundary in random d-balls."""
    return SMOOTH_SBB[d - 1] if d <= len(SMOOTH_SBB) else 0.898 * d**-0.4995


def _ball(d: int, radius: int) -> np.ndarray:
    """Integer offsets within `radius` of the origin, (points, d)."""
    axes = np.meshgrid(*[np.arange(-radius, radius + 1)] * d, indexing="ij")
    offsets = np.stack([a.ravel() for a in axes], axis=1)
    return offsets[(offsets**2).sum(axis=1) <= radius**2]


def fractal_test(
    grid,
    radius: int = defaults.FRACTAL_RADIUS,
    balls: int = defaults.FRACTAL_BALLS,
    seed: int = 0,
    *,
    unresolved: str = "basin",
) -> xr.Dataset:
    """Is the boundary fractal at this scale? (Puy et al. 2021.)

    Balls of `radius` grid points are dropped at random until `balls` of them hold
    two basins or more; their mean entropy `Sbb` is compared with its value for a
    smooth boundary, `smooth_Sbb`. The boundary is called fractal when `Sbb` lies
    outside [smooth_Sbb - se, smooth_Sbb + se + bias], with se the standard error of
    the mean and bias = 0.224 radius^-1.006 the pixelation bias of a ball (both from
    Puy et al.). The answer may depend on `radius`: structure shows only above it.

    **Returns:** a Dataset with `Sbb`, `stderr`, `smooth_Sbb` and `fractal` (bool).
    """
    labels, _, share = _labels(grid, unresolved=unresolved)
    radius = _check_size(radius, "radius", (min(labels.shape) - 1) // 2)
    balls = _check_size(balls, "balls", 10**7)
    d = labels.ndim
    offsets = _ball(d, radius)
    rng = np.random.default_rng(seed)
    high = np.array(labels.shape) - radius
    found, attempts = [], 0
    while sum(len(f) for f in found) < balls:
        if attempts > 1000 * balls:
            raise ValueError("`grid` has (almost) no boundary: no ball held two basins.")
        centres = rng.integers(radius, high, size=(4 * balls, d))
        idx = centres[:, None, :] + offsets[None]
        h = _entropy(labels[tuple(idx[..., k] for k in range(d))])
        found.append(h[h > 0])
        attempts += len(centres)
    h = np.concatenate(found)[:balls]
    mean, se = float(h.mean()), float(h.std(ddof=1) / np.sqrt(len(h)))
    smooth = smooth_sbb(d)
    bias = 0.224 * radius**-1.006
    fractal = mean < smooth - se or mean > smooth + se + bias
    return xr.Dataset(
        {
            "Sbb": ((), mean, {"long_name": "boundary basin entropy in random balls (nats)"}),
            "stderr": ((), se, {"long_name": "standard error of Sbb"}),
            "smooth_Sbb": ((), smooth, {"long_name": "Sbb of a smooth boundary"}),
            "fractal": ((), bool(fractal), {"long_name": "fractal at this radius"}),
        },
        attrs={"radius": radius, "balls": balls, "seed": seed, "unresolved": unresolved,
               "unresolved_share": share, "method": "fractal_test (Puy et al. 2021)"},
    )  # fmt: skip


def uncertainty_exponent_grid(grid, steps=None, *, unresolved: str = "basin") -> xr.Dataset:
    """Uncertainty exponent alpha and boundary dimension D = d - alpha, on a grid.

    The pairs are grid points `k` steps apart along each axis (the perturbation of
    McDonald, Grebogi, Ott, Yorke 1985, Physica D 17, 125), so each pair is exact at
    any k: counting boxes that hold two basins instead misses structure finer than
    the grid in small boxes and overestimates alpha (0.69 for the Newton fractal on
    512 x 512 points, where these pairs give 0.557 and the published value is 0.58).

    **Arguments:**

    - `grid`: a `basins_grid` result or an int array of labels.
    - `steps`: pair separations in grid steps (default 1, 2, 4, ... up to a
        sixteenth of the grid's shortest side, at least 1 to 8).
    - `unresolved`: as for `uncertainty_exponent`.

    **Returns:** a Dataset over `step` with `uncertain` (the share f of pairs whose
    ends lie in different basins), `alpha` (the slope of log f on log step, by
    generalised least squares with the covariance of log f from a block bootstrap:
    grid pairs share points, so they are not independent), `alpha_stderr` (with the
    model error), `alpha_stderr_stat`, `chi2_per_dof`, `fit_pvalue`, the local slopes
    `local_alpha` (+ `_stderr`) over `step_mid`, and `dimension`, as
    `uncertainty_exponent` returns them. A step in state units is the grid spacing
    times `step`.
    """
    labels, _, share = _labels(grid, unresolved=unresolved)
    if steps is None:
        steps = [2**i for i in range(max(4, int(np.log2(min(labels.shape) / 16)) + 1))]
    steps = [_check_size(k, "steps", min(labels.shape) // 2) for k in steps]
    if len(set(steps)) < 3 or len(set(steps)) != len(steps):
        raise ValueError(f"`steps` must hold at least 3 distinct separations; got {steps}.")
    steps = sorted(steps)
    from . import powerlaw

    blocks = powerlaw.block_counts(labels, steps, defaults.BOOTSTRAP_BLOCKS)
    counts = blocks.sum(axis=0)
    f = counts[:, 0] / np.maximum(counts[:, 1], 1)
    if (f <= 0).any():
        raise ValueError("`grid` has no two neighbouring points in different basins.")
    cov = powerlaw.bootstrap_cov(blocks)
    if cov is None:  # the boundary lies in too few blocks for their spread to show
        warn_user(
            "the boundary lies in too few of the bootstrap's blocks for their spread to "
            "show; alpha's error is the binomial one, which treats grid pairs as independent."
        )
        cov = powerlaw.binomial_cov(counts[:, 0], counts[:, 1])
    fit, local = powerlaw.fit_exponent(np.array(steps, float), f, cov)
    fit.update(fitted=np.ones(len(steps), bool), local=local)
    ds = _exponent_dataset("step", np.array(steps), f, fit=fit, d=labels.ndim,
                           method="grid pairs, block bootstrap")  # fmt: skip
    return ds.assign_attrs(unresolved=unresolved, unresolved_share=share)


def _exponent_dataset(dim, scale, f, *, fit, d, method, extra=None) -> xr.Dataset:
    """The Dataset of an uncertainty exponent: the shares `f` over `dim` (= `scale`),
    the fit (`powerlaw.fit_exponent`'s alpha, errors, chi^2 and local slopes, over the
    sizes `fit["fitted"]`), and the dimension `d - alpha`; `attrs["summary"]` says it
    in a line, with the window."""
    from . import powerlaw

    fit = dict(fit)  # the caller's dict stays as it was
    fitted = np.asarray(fit.pop("fitted"), bool)
    local = fit.pop("local")
    alpha = fit["alpha"]
    ds = xr.Dataset(
        {
            "uncertain": (dim, f, {"long_name": "share of uncertain boxes or pairs"}),
            **(extra or {}),
            "alpha": ((), alpha, {"long_name": "uncertainty exponent"}),
            **powerlaw.fit_variables(dim, scale, fitted, fit, local),
            "dimension": ((), d - alpha, {"long_name": "box-counting dimension of the boundary"}),
        },
        coords={dim: scale},
        attrs={"phase_space_dimension": d, "method": f"uncertainty exponent ({method})"},
    )
    window = np.asarray(scale, float)[fitted]
    summary = powerlaw.summary(dim, scale, fitted, fit) if fitted.sum() >= 3 else "alpha = NaN"
    return ds.assign_attrs(fit_window=[float(window.min()), float(window.max())] if fitted.any()
                           else [np.nan, np.nan], summary=summary)  # fmt: skip


def wada_test(
    grid, max_radius: int = defaults.WADA_MAX_RADIUS, *, unresolved: str = "drop"
) -> xr.Dataset:
    """The Wada property by the merging method (Daza et al. 2018).

    Merge all basins but one: the boundary of what is left is the set of points within
    `r` grid points (a cube) of both that basin and another. The basins are Wada when
    these boundaries coincide, i.e. when every point near two basins is near all of
    them. `mismatch[r]` is the share of boundary points that see fewer than all basins
    within `r`. On a grid it falls slowly with r for Wada basins (the Newton fractal:
    0.40 at r = 1, 0.06 at 5, 0.03 at 10, the same at 256 to 1024 points a side) and
    stays near 1 for boundaries that meet only at junctions (0.98 at 10); a value in
    between is the share of the boundary that is not Wada. The basins are called
    Wada when `mismatch` at `max_radius` is below `defaults.WADA_MISMATCH`. Points
    within `r` of the grid's edge are left out (their neighbourhood is cut).

    `unresolved` is "drop" here by default: unresolved points lie on boundaries, so
    counted as a basin they would be near every boundary point and make any two
    basins look Wada; their share is in the attrs all the same.

    **Returns:** a Dataset over `radius` with `mismatch`, and `wada` (bool) and
    `basins` (how many were tested). Needs three basins or more.

    This is a screen on a fixed grid: `WADA_MISMATCH` was set on the Newton fractal.
    For a verdict, use `basinjax.wada_refinement` (the grid method of Daza et al.
    2015), which refines the boundary with the system itself and reads the verdict
    from how the shares converge.
    """
    from scipy import ndimage  # here, not at `import basinjax`

    labels, names, share = _labels(grid, unresolved=unresolved)
    max_radius = _check_size(max_radius, "max_radius", (min(labels.shape) - 1) // 2)
    codes = np.unique(labels[labels >= 0])
    if len(codes) < 3:
        raise ValueError(f"`grid` has {len(codes)} basin(s); the Wada test needs 3 or more.")
    radii = np.arange(1, max_radius + 1)
    mismatch = []
    for r in radii:
        near = np.stack(
            [ndimage.maximum_filter(labels == c, size=2 * r + 1, mode="constant") for c in codes]
        ).sum(axis=0)
        inner = near[tuple(slice(r, s - r) for s in labels.shape)]
        boundary = inner >= 2
        mismatch.append(float((inner[boundary] < len(codes)).mean()) if boundary.any() else 1.0)
    mismatch = np.array(mismatch)
    tested = [names[c] for c in codes] if names else [str(c) for c in codes]
    return xr.Dataset(
        {
            "mismatch": ("radius", mismatch, {"long_name": "boundary share not near every basin"}),
            "wada": ((), bool(mismatch[-1] < defaults.WADA_MISMATCH), {"long_name": "Wada basins"}),
            "basins": ((), len(codes), {"long_name": "basins tested"}),
        },
        coords={"radius": radii},
        attrs={
            "tested": " ".join(tested),
            "method": "wada_test (merging, Daza et al. 2018)",
            "unresolved": unresolved,
            "unresolved_share": share,
        },  # fmt: skip
    )
