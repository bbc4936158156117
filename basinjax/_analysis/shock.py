"""The minimal fatal shock: the smallest kick that sends a state on an attractor to
another attractor (Halekotte and Feudel 2020, Sci. Rep. 10, 11783; Attractors.jl's
`minimal_fatal_shock`).

Vectorised search: every round classifies `directions` x `SHOCK_RADII` kicked states in one
engine run. The first round scans each of many random directions (and the coordinate
axes) out to `radius`; later rounds cut each direction's bracket (the last harmless
radius, the first fatal one) into `SHOCK_RADII` pieces, so the bracket shrinks 16-fold a
round. Then new directions are drawn around the best one, ever closer, and searched
the same way. Every reported shock is a kicked state that was integrated and reached
another attractor: an upper bound on the true minimum, which it approaches to
`tolerance` where the basin is star-shaped along the search directions (a filament
of another basin thinner than `radius / defaults.SHOCK_RADII` between scan points can be missed).

Each run holds the unkicked state too, and a kick is fatal when its label differs
from that state's in the same run (names are per run), is not `unresolved`, and
is not a saddle (`stable` 0: a kick that lands exactly on an unstable
equilibrium stays there, but no neighbouring kick does). The reported `origin` and
`destination` come from one last run of the state and the shock together, with the
destination's representative state (`destination_state`), which identifies it across
runs whose names differ.
"""

import jax.random as jr
import numpy as np
import xarray as xr

from .. import defaults
from .._float64 import float64
from .._model import ODEModel
from .._run import driver
from .._run.basin_stability import check_model, resolve_settings
from .._status import DIVERGED, UNRESOLVED
from .._validate import check_positive_int, check_seed, coordinate_mask, is_real


def _search(model, state, dirs, top: float, rounds: int, settings):
    """Bracket the first fatal radius along each direction in (0, top]: (lower, upper,
    destination, origin); upper is inf where no kick up to `top` is fatal. `lower` is
    a kick that was integrated and found harmless (0 where none was needed)."""
    D = len(dirs)
    lo, hi = np.zeros(D), np.full(D, float(top))
    live, dest, rows = np.ones(D, bool), np.full(D, "", dtype=object), np.arange(D)
    for _ in range(rounds):
        radii = (
            lo[:, None]
            + (hi - lo)[:, None] * np.arange(1, defaults.SHOCK_RADII + 1) / defaults.SHOCK_RADII
        )
        kicked = (state + radii[..., None] * dirs[:, None, :]).reshape(-1, len(state))
        labels, saddles, _ = _classified(model, np.concatenate([state[None], kicked]), settings)
        origin, labels = labels[0], labels[1:].reshape(radii.shape)
        fatal = (labels != origin) & ~np.isin(labels, [UNRESOLVED, *saddles])
        first = np.argmax(fatal, axis=1)
        found = fatal.any(axis=1) & live
        lo = np.where(found & (first > 0), radii[rows, first - 1], lo)
        hi = np.where(found, radii[rows, first], hi)
        dest = np.where(found, labels[rows, first], dest)
        live = found
        if not live.any():
            break
    return lo, np.where(live, hi, np.inf), dest, origin


def _classified(model, points: np.ndarray, settings):
    """(label per point, names of the saddles found, representative state by name)."""
    s = resolve_settings(model, settings)
    out = driver.run(model, s, lambda idx: points[idx], len(points), progress=False)
    names = np.array(out.names, dtype=object)
    saddles = [n for n, d in zip(out.names, out.descs, strict=True) if d and d.stable == 0]
    return names[out.label], saddles, dict(zip(out.names, out.representative, strict=True))


def _directions(key, count: int, moved: np.ndarray, around=None, spread=None) -> np.ndarray:
    g = np.asarray(jr.normal(key, (count, len(moved)), dtype="float64")) * moved
    if around is not None:
        g = around + spread * g / np.sqrt(max(moved.sum() - 1, 1))
        g[0] = around
    return g / np.linalg.norm(g, axis=1, keepdims=True)


@float64
def minimal_fatal_shock(
    model: ODEModel,
    state,
    radius: float,
    *,
    perturb=None,
    directions: int = defaults.SHOCK_DIRECTIONS,
    tolerance: float = defaults.SHOCK_TOLERANCE,
    seed: int = 0,
    **settings,
) -> xr.Dataset:
    """The smallest kick (Euclidean norm, in state units) from `state` to another
    attractor, searched up to `radius`.

    **Arguments:**

    - `model`: an `ODEModel`.
    - `state`: a state on the attractor, ordered as `model.names`, e.g.
        `res.representative.sel(attractor="I")` (for a forced model it is at the
        forcing phase the trials start from).
    - `radius`: the largest kick searched.
    - `perturb`: the coordinates that may be kicked (default all), e.g. velocities
        only for an impulse.
    - `directions`: directions searched at once (default `defaults.SHOCK_DIRECTIONS`).
    - `tolerance`: the search stops when the best bracket is narrower than this, in
        state units (default `defaults.SHOCK_TOLERANCE`).
    - `**settings`: as for `basin_stability`.

    **Returns:** a Dataset with `shock` (over `state`: the kick), `size` (its norm),
    `lower` (the largest harmless kick found along the same direction), `destination`
    (the attractor it reaches), `destination_state` (a state on it: names are given
    per run, the state identifies it in any other) and `origin` (the attractor of
    `state`, named in the same run); `size` is inf and `shock` NaN when no kick up to
    `radius` is fatal. Kicks onto a saddle (an unstable equilibrium) are not fatal.
    """
    check_model(model)
    y = np.asarray(state, float).reshape(-1)
    if y.shape != (model.dim,) or not np.isfinite(y).all():
        raise ValueError(f"`state` must be {model.dim} finite numbers ordered as {model.names}.")
    if not (is_real(radius) and np.isfinite(radius) and radius > 0):
        raise ValueError(f"`radius` must be a positive number; got {radius!r}.")
    if not (is_real(tolerance) and 0 < tolerance < radius):
        raise ValueError(f"`tolerance` must be in (0, radius); got {tolerance!r}.")
    directions = check_positive_int(directions, "directions", minimum=2)
    key = jr.key(check_seed(seed))
    moved = coordinate_mask(perturb, model.names)
    axes = np.concatenate([np.eye(model.dim)[moved], -np.eye(model.dim)[moved]])
    random = _directions(jr.fold_in(key, 0), max(directions - len(axes), 1), moved)
    dirs = np.concatenate([axes, random])  # the axes, both ways, always
    rounds = int(np.ceil(np.log(radius / tolerance) / np.log(defaults.SHOCK_RADII)))
    lo, hi, dest, origin = _search(model, y, dirs, radius, rounds, settings)
    if origin in (UNRESOLVED, DIVERGED):
        raise ValueError(
            f"`state` is not on an attractor: a trial from it ends {origin}. Pass a state "
            "a run settled on, e.g. `res.representative.sel(attractor=...)`."
        )
    best = int(np.argmin(hi))
    if not np.isfinite(hi[best]):
        kick = np.full(model.dim, np.nan)
        return _result(model, y, kick, np.inf, radius=radius, to="", origin=origin)
    direction, size, low, to = dirs[best], hi[best], lo[best], dest[best]
    for r, spread in enumerate(
        defaults.SHOCK_SPREADS
    ):  # directions ever closer around the best one
        near = _directions(jr.fold_in(key, r + 1), directions, moved, direction, spread)
        lo2, hi2, dest2, _ = _search(model, y, near, size, rounds, settings)
        k = int(np.argmin(hi2))
        if hi2[k] < size:
            direction, size, low, to = near[k], hi2[k], lo2[k], dest2[k]
    if size < tolerance:  # a stable attractor's basin holds a ball around it
        raise ValueError(
            f"a kick of {size:.3g}, below `tolerance`={tolerance:g}, already leads from `state` "
            f"to {to}: `state` is not on a stable attractor (an unstable equilibrium or "
            "orbit, or a point on a basin boundary). Pass a state a run settled on."
        )
    # Both names from one run, with the destination's state (names are per run).
    labels, _, reps = _classified(model, np.stack([y, y + direction * size]), settings)
    origin, to = labels
    kick = direction * size
    return _result(model, y, kick, size, radius=radius, to=to, origin=origin, low=low,
                   reached=reps[to])  # fmt: skip


def _result(model, y, kick, size, *, radius, to, origin, low=np.nan, reached=None):
    reached = np.full(model.dim, np.nan) if reached is None else reached
    return xr.Dataset(
        {
            "shock": ("state", kick, {"long_name": "the smallest fatal kick found"}),
            "destination_state": ("state", reached, {
                "long_name": "a state on the attractor the kick leads to"}),
            "size": ((), float(size), {"long_name": "Euclidean norm of the kick"}),
            "lower": ((), float(low), {"long_name": "largest harmless kick, same direction"}),
            "destination": ((), to, {"long_name": "attractor the kick leads to"}),
            "origin": ((), origin, {"long_name": "attractor of the unkicked state"}),
        },
        coords={"state": np.array(model.names, dtype=object)},
        attrs={"radius": radius, "start": y.tolist(),
               "method": "minimal_fatal_shock (Halekotte and Feudel 2020)"},
    )  # fmt: skip
