"""The Wada property by refinement: the grid method of Daza, Wagemakers, Sanjuán and
Yorke (2015), "Testing for basins of Wada", Sci. Rep. 5, 16579.

A grid of labels says which basins a boundary box sees at the grid's own scale; the
Wada property is about every scale. Each boundary box (a grid point with a neighbour
in another basin) starts with the basins among its 3^d neighbours. Where it sees
fewer than all of them, the segment from the point to that neighbour is refined:
step q labels, with the system itself, the 2^(q-1) new points j/2^q of the way along
(j odd), so the spacing halves each step, and the box gains every basin they reach.
`W_m(q)`, the share of boundary boxes that see m basins after q steps, is kept for
every q: the verdict follows from how it converges, not from a threshold tuned on
a test case (`wada_refinement`). `structure.wada_test` (merging, on a fixed grid) is
the cheap screen that needs no system; this is the one that gives a verdict.
"""

from collections.abc import Callable

import numpy as np
import xarray as xr

from .. import defaults
from .._model import ODEModel
from .._validate import check_positive_float, check_positive_int, warn_user
from .structure import _labels
from .uncertainty import _integer_labels

CITATION = "Daza, Wagemakers, Sanjuan, Yorke (2015), Testing for basins of Wada, Sci. Rep. 5, 16579"
VERDICTS = ("wada", "partially wada", "not wada", "undecided")


def _offsets(d: int) -> np.ndarray:
    """The 3^d - 1 neighbour offsets, faces first (then edges, corners): a box's
    segment goes to its nearest neighbour of another basin, one grid step if any."""
    axes = np.meshgrid(*[np.arange(-1, 2)] * d, indexing="ij")
    off = np.stack([a.ravel() for a in axes], axis=1)
    off = off[np.abs(off).sum(axis=1) > 0]
    return off[np.argsort(np.abs(off).sum(axis=1), kind="stable")]


def boundary_boxes(labels: np.ndarray, k: int):
    """Boxes of a grid of codes 0..k-1 (-1: no basin): (centre indices (n, d), the
    first neighbour in another basin (n, d), bool (n, k) basins among the 3^d points).

    A box is a point on a basin with a neighbour on another basin; a neighbour with
    no basin (-1) or off the grid counts for nothing."""
    d = labels.ndim
    padded = np.pad(labels, 1, constant_values=-1)
    seen = np.stack([labels == c for c in range(k)], axis=-1)
    partner = np.full(labels.shape + (d,), 0)
    found = np.zeros(labels.shape, bool)
    for off in _offsets(d):
        view = padded[
            tuple(slice(1 + o, s + 1 + o) for o, s in zip(off, labels.shape, strict=True))
        ]
        seen |= np.stack([view == c for c in range(k)], axis=-1)
        other = (view >= 0) & (view != labels) & (labels >= 0) & ~found
        partner[other] = off
        found |= other
    centre = np.argwhere(found)
    return centre, centre + partner[found], seen[found]


def _anchors(labels: np.ndarray, k: int) -> np.ndarray:
    """(k, d) grid indices, one deep inside each basin (farthest from any other
    label): relabelled with every batch, they tie the system's codes to the grid's."""
    from scipy import ndimage  # here, not at `import basinjax`

    out = []
    for c in range(k):
        depth = ndimage.distance_transform_edt(np.pad(labels == c, 1))
        out.append(np.unravel_index(np.argmax(depth), depth.shape))
    return np.array(out) - 1


def _grid_of(system, grid, coords):
    """(codes 0..k-1 with -1 for no basin, the axes, basin names, unresolved share,
    points (m, d) -> what `system` takes) from a `basins_grid` or labels + coords."""
    if isinstance(grid, xr.DataArray):
        if coords is not None:
            raise ValueError("`coords` is taken from the `basins_grid` result; pass None.")
        axes = [np.asarray(grid[dim].values, float) for dim in grid.dims]
    elif isinstance(system, ODEModel):
        raise TypeError("With an ODEModel, `grid` must be a `basins_grid` result.")
    else:
        axes = _check_coords(coords, np.shape(grid))
    raw, names, share = _labels(grid, unresolved="drop")
    if raw.ndim > 3:
        raise ValueError(f"`grid` must have 1 to 3 dims; got {raw.ndim}.")
    present = np.unique(raw[raw >= 0])
    if len(present) < 3:
        raise ValueError(f"`grid` has {len(present)} basin(s); the Wada test needs 3 or more.")
    codes = np.searchsorted(present, raw)
    codes = np.where(raw >= 0, codes, -1)
    tested = [names[c] if names else str(c) for c in present]
    return codes, axes, tested, share, _state_of(system, grid)


def _check_coords(coords, shape) -> list:
    """One increasing, finite 1-D array per axis of the labels, of its length."""
    if coords is None:
        raise ValueError("`coords` must give the grid's coordinates (one array per axis).")
    axes = [np.asarray(c, float) for c in coords]
    if len(axes) != len(shape):
        raise ValueError(f"`coords` must hold {len(shape)} arrays (one per axis); got {len(axes)}.")
    for i, (a, n) in enumerate(zip(axes, shape, strict=True)):
        if a.shape != (n,) or not np.isfinite(a).all() or (np.diff(a) <= 0).any():
            raise ValueError(
                f"`coords[{i}]` must be {n} finite, increasing values (axis {i} of `grid`)."
            )
    return axes


def _state_of(system, grid):
    """points on the grid's axes (m, d) -> the states `system` takes."""
    if not isinstance(system, ODEModel):
        return lambda p: p
    import json

    fixed = json.loads(grid.attrs.get("fixed", "{}"))
    missing = [n for n in system.names if n not in grid.dims and n not in fixed]
    unknown = [n for n in grid.dims if n not in system.names]
    if missing or unknown:
        raise ValueError(
            f"`grid` does not fit `system`: coordinates {unknown} are not in its state "
            f"{system.names}, and {missing} have no value on the grid nor in attrs['fixed']."
        )

    def state(p):
        cols = {n: p[:, i] for i, n in enumerate(grid.dims)}
        return np.stack([cols.get(n, np.full(len(p), fixed.get(n, 0.0))) for n in system.names], 1)

    return state


def _labeller(system, progress: bool, settings: dict) -> Callable:
    """states (m, n) -> int labels, -1 for no attractor (unresolved ones included)."""
    if isinstance(system, ODEModel):
        from .grids import classify

        def label(states):
            da = classify(system, states, progress=progress, **settings)
            return _labels(da, check=False, unresolved="drop")[0]

        return label
    if not callable(system):
        raise TypeError(
            f"`system` must be an ODEModel or a function points -> labels; got {system!r}."
        )
    if settings:
        raise TypeError(f"settings {sorted(settings)} apply to an ODEModel only.")
    return lambda states: _integer_labels(system(states), len(states))


def _to_codes(raw: np.ndarray, anchor: np.ndarray, where) -> np.ndarray:
    """The system's labels as the grid's codes, by the labels it gives the anchors;
    a label no anchor has (another basin, or none) is -1."""
    if (anchor < 0).any() or len(np.unique(anchor)) < len(anchor):
        raise ValueError(
            "`system` does not label the grid's basins as the grid does: points deep "
            f"inside its basins ({where.tolist()}) got labels {anchor.tolist()} (one "
            "distinct label each expected). Pass the system that made the grid."
        )
    out = np.full(raw.shape, -1)
    for code, value in enumerate(anchor):
        out[raw == value] = code
    return out


def _judge(counts: np.ndarray, k: int, z: float) -> tuple[bool, str]:
    """(stop, verdict) from the basins each box has seen after every step so far,
    (steps, boxes). u is the share of boxes that see fewer than all `k` basins and
    se = sqrt(u (1 - u) / boxes) its binomial standard error:

    - u <= z se (at most ~z^2 boxes short): nothing is left that the boxes can
      tell from none, "wada";
    - else, settled when u changed over the last two steps by at most z se: u has
      stopped at a positive value. "partially wada" when the refinement raised the
      share that sees all basins by more than z se above what the grid itself
      showed (Wada points below the grid's scale), "not wada" when it did not (all
      basins meet only where the grid shows them: junctions, or nowhere);
    - otherwise "undecided" (still falling: refine further).
    """
    n = counts.shape[1]
    u = (counts < k).mean(axis=1)
    se = np.sqrt(u[-1] * (1 - u[-1]) / n)
    if u[-1] <= z * se:
        return True, "wada"
    if len(u) < 3 or u[-3] - u[-1] > z * se:
        return False, "undecided"
    return True, "partially wada" if u[0] - u[-1] > z * se else "not wada"


def _point(axes: list, index: np.ndarray) -> np.ndarray:
    """Coordinates (n, d) of grid indices (n, d)."""
    return np.stack([axes[i][index[:, i]] for i in range(len(axes))], axis=1)


def _refine(label, state, boxes, k: int, limits: tuple):
    """The refinement loop: (basins seen by each box after each step (steps, n),
    points labelled per step, refined points on no grid basin, stop, verdict)."""
    p1, p2, seen, anchors, anchor_points = boxes
    max_steps, max_points, z = limits
    counts, points, lost = [seen.sum(axis=1)], [0], 0
    stop, verdict = _judge(np.array(counts), k, z)
    for q in range(1, max_steps + 1):
        active = np.flatnonzero(seen.sum(axis=1) < k)
        if stop or len(active) * 2 ** (q - 1) > max_points:
            break
        t = np.arange(1, 2**q, 2) / 2**q  # the new points of step q: j / 2^q, j odd
        new = p1[active, None, :] + t[None, :, None] * (p2 - p1)[active, None, :]
        batch = np.concatenate([new.reshape(-1, p1.shape[1]), anchor_points])
        raw = label(state(batch))  # one call a step, the anchors last
        got = _to_codes(raw[: -len(anchors)], raw[-len(anchors) :], anchors)
        got = got.reshape(len(active), len(t))
        lost += int((got < 0).sum())
        seen[active] |= np.stack([(got == c).any(axis=1) for c in range(k)], axis=1)
        counts.append(seen.sum(axis=1))
        points.append(len(batch) - len(anchors))
        stop, verdict = _judge(np.array(counts), k, z)
    return np.array(counts), np.array(points), lost, stop, verdict


def wada_refinement(
    system: ODEModel | Callable,
    grid,
    coords=None,
    *,
    max_steps: int = defaults.WADA_MAX_STEPS,
    max_points: int = defaults.WADA_MAX_POINTS,
    settle_se: float = defaults.WADA_SETTLE_SE,
    progress: bool = False,
    **settings,
) -> xr.Dataset:
    """Are the basins Wada? The grid method of Daza et al. (2015), by refinement.

    Each boundary box of `grid` (a point with a neighbour in another basin) starts
    with the basins among its 3^d neighbours. Step q labels, with `system`, the
    2^(q-1) new points j/2^q of the way to that neighbour (j odd; all boxes' points
    in one call) for every box that sees fewer than all k basins. `fraction[q, m]`
    is W_m(q), the share of boxes that see m basins after q steps. The verdict
    follows from how W converges (`defaults.WADA_SETTLE_SE` justifies the rule), u
    the share that sees fewer than k and se its binomial standard error:

    - "wada": u fell to `settle_se` standard errors or less (~`settle_se`^2 boxes);
    - u settled above that, having changed by at most `settle_se` standard errors
      over the last two steps: "partially wada" if the refinement found all basins
      in boxes where the grid did not show them (Wada points below the grid scale;
      `wada_fraction` is their share), "not wada" if not (junctions only);
    - "undecided": u still falling at `max_steps` or `max_points`.

    **What it guarantees:** every box counted as seeing all basins holds points of
    each within one grid step, as `system` labels them. **What it does not:** one
    segment per box can miss a basin off it, so u is an upper bound at each step;
    and "settled" speaks of the scales refined (down to a grid step / 2^steps),
    not of all scales: no numerical test proves the Wada property.

    **Arguments:**

    - `system`: an `ODEModel` (new points labelled by `basinjax.classify` with
        `**settings`: use the grid's), or a function points (m, d) -> int labels,
        -1 for no attractor, d the grid's axes in order.
    - `grid`: a `basins_grid` result (its coordinates, and for an ODEModel its
        `attrs["fixed"]`, place the points), or an int array of labels with
        `coords` (a function `system` only). Unresolved points count as no basin:
        as a basin of their own they would let every box near them see "all".
    - `coords`: for an array `grid`, one increasing 1-D array per axis.
    - `max_steps`, `max_points`: refine at most this many steps (default
        `defaults.WADA_MAX_STEPS`), and stop before a step that would label more
        points than `max_points` (`defaults.WADA_MAX_POINTS`). Step q labels
        2^(q-1) points for each box still short of a basin.
    - `settle_se`: standard errors of the rule (default `defaults.WADA_SETTLE_SE`).
    - `progress`: a progress bar over the steps.
    - `**settings`: as for `basin_stability` (ODEModel only).

    **Returns:** a Dataset over `step` (q; 0 is the grid alone) and `basins_seen`
    (m) with `fraction` (W_m(q)), `sees_all` (W_k(q)), its `stderr`, `points`
    (labelled per step), `verdict`, `wada` (verdict == "wada"), `wada_fraction`
    (W_k at the last step), `refined_gain` (W_k(last) - W_k(0)), `settled`, `boxes`
    and `basins`; attrs name the method, its citation and the basins tested.
    Needs three basins or more.
    """
    max_steps = check_positive_int(max_steps, "max_steps", minimum=2, maximum=40)
    max_points = check_positive_int(max_points, "max_points")
    settle_se = check_positive_float(settle_se, "settle_se")
    codes, axes, tested, share, state = _grid_of(system, grid, coords)
    label = _labeller(system, progress, settings)
    k = int(codes.max()) + 1
    centre, partner, seen = boundary_boxes(codes, k)
    if not len(centre):
        raise ValueError("`grid` has no two neighbouring points in different basins.")
    anchors = _anchors(codes, k)
    boxes = (_point(axes, centre), _point(axes, partner), seen, anchors, _point(axes, anchors))
    counts, points, lost, settled, verdict = _refine(
        label, state, boxes, k, (max_steps, max_points, settle_se)
    )
    if not settled and len(points) <= max_steps:
        warn_user(
            f"`wada_refinement` stopped at step {len(points) - 1}: the next step would "
            f"label more than `max_points` = {max_points:,} points. The verdict is "
            "'undecided'; raise `max_points` or use a coarser grid."
        )
    if lost > defaults.FAILED_SHARE * max(points.sum(), 1):
        warn_user(
            f"{lost:,} of the {int(points.sum()):,} refined points reached no basin of "
            "the grid (no attractor, unresolved, or a basin the grid misses): they "
            "count for nothing, so boxes may see fewer basins than they touch."
        )
    attrs = {"tested": " ".join(tested), "unresolved_share": share, "settle_se": settle_se,
             "refined_without_basin": lost, "max_steps": max_steps}  # fmt: skip
    return _dataset(counts, k, points, verdict, settled, attrs)


def _dataset(counts, k: int, points, verdict: str, settled: bool, attrs: dict) -> xr.Dataset:
    """The result of `wada_refinement` from the basins each box saw after each step."""
    n = counts.shape[1]
    m = np.arange(2, k + 1)
    fraction = (counts[:, :, None] == m[None, None, :]).mean(axis=1)
    all_ = fraction[:, -1]
    return xr.Dataset(
        {
            "fraction": (("step", "basins_seen"), fraction,
                         {"long_name": "W_m(q): share of boundary boxes that see m basins"}),
            "sees_all": ("step", all_, {"long_name": "share of boxes that see all basins"}),
            "stderr": ("step", np.sqrt(all_ * (1 - all_) / n), {"long_name": "its binomial error"}),
            "points": ("step", points, {"long_name": "points labelled at this step"}),
            "verdict": ((), verdict, {"long_name": f"one of {VERDICTS}"}),
            "wada": ((), verdict == "wada", {"long_name": "Wada basins"}),
            "wada_fraction": ((), float(all_[-1]), {"long_name": "W_k at the last step"}),
            "refined_gain": ((), float(all_[-1] - all_[0]),
                             {"long_name": "share that saw all basins only after refinement"}),
            "settled": ((), settled, {"long_name": "a verdict other than undecided"}),
            "boxes": ((), n, {"long_name": "boundary boxes"}),
            "basins": ((), k, {"long_name": "basins tested"}),
        },
        coords={"step": np.arange(len(counts)), "basins_seen": m},
        attrs={**attrs, "method": "wada_refinement (grid method, Daza et al. 2015)",
               "citation": CITATION, "unresolved": "drop"},
    )  # fmt: skip
