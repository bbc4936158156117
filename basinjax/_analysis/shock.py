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

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.random as jr
import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from .. import defaults
from .._engine import step
from .._float64 import float64
from .._model import ODEModel
from .._run import driver
from .._run.basin_stability import check_model, resolve_settings
from .._status import DIVERGED, UNRESOLVED
from .._validate import check_positive_int, check_seed, coordinate_mask, is_real


class _Search(NamedTuple):
    """What every round of one search shares."""

    model: ODEModel
    settings: dict
    moved: np.ndarray  # the coordinates that may be kicked
    weights: np.ndarray
    key: object
    directions: int
    rounds: int
    bar: object  # the progress bar


def _search(c: _Search, points, rays, top):
    """Bracket the first fatal radius along each ray (its start `rays[0]`, an index
    into `points`, and its direction `rays[1]`, a kick per unit of size) in (0, top]:
    (lower, upper, destination, origin of each point); upper is inf where no kick up
    to `top` is fatal. A ray is refined while its bracket can still beat the best
    one (`lower` below the smallest `upper`): the others cannot win, so the best
    ray's bracket is the one a search of all rays would give."""
    which, dirs = rays
    m, P, R = len(points), len(which), defaults.SHOCK_RADII
    lo, hi = np.zeros(P), np.full(P, float(top))
    alive, active, dest = np.ones(P, bool), np.ones(P, bool), np.full(P, "", dtype=object)
    origin = None
    for _ in range(c.rounds):
        c.bar.update()
        rows = np.flatnonzero(active)
        radii = lo[rows, None] + (hi - lo)[rows, None] * np.arange(1, R + 1) / R
        kicked = points[which[rows]][:, None] + radii[..., None] * dirs[rows][:, None]
        kicked = np.concatenate([points, kicked.reshape(-1, points.shape[1])])
        labels, saddles, _ = _classified(c.model, kicked, c.settings)
        origin, labels = labels[:m], labels[m:].reshape(radii.shape)
        fatal = (labels != origin[which[rows], None]) & ~np.isin(labels, [UNRESOLVED, *saddles])
        first, found = np.argmax(fatal, axis=1), fatal.any(axis=1)
        here = np.arange(len(rows))
        lo[rows] = np.where(found & (first > 0), radii[here, first - 1], lo[rows])
        hi[rows] = np.where(found, radii[here, first], hi[rows])
        dest[rows] = np.where(found, labels[here, first], dest[rows])
        alive[rows] = found
        best = hi[alive].min() if alive.any() else -np.inf
        active = alive & (lo < best)
        if not active.any():
            break
    return lo, np.where(alive, hi, np.inf), dest, origin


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


@eqx.filter_jit
def _trace(model: ODEModel, s, y, count: int):
    """The state at the end of each of `count` blocks from `y`."""

    def body(y, k):
        y1, _ = step.integrate_block(model, s, k, y)
        return y1, y1

    return jax.lax.scan(body, y, jnp.arange(count))[1]


def _along(model: ODEModel, settings, y: np.ndarray, count: int, span) -> np.ndarray:
    """`count` states on the attractor through `y`: `y` and the states `span`/`count`
    apart in time after it (autonomous); `y` and its images one forcing period apart,
    repeats dropped (forced: the trials start at forcing phase 0, so the kicks do)."""
    s = resolve_settings(model, settings)
    if model.period is None:
        s = s.replace(sample_dt=span / count, dt=min(s.dt, span / count))
    ys = np.concatenate([y[None], np.asarray(_trace(model, s, jnp.asarray(y), count - 1))])
    if model.period is None:
        return ys
    keep = [0]
    for i in range(1, len(ys)):
        if np.abs(ys[keep] - ys[i]).max(axis=1).min() > 10 * s.settle_tol:
            keep.append(i)
    return ys[keep]


def _first_scan(c: _Search, points, radius):
    """Every point's rays: the coordinate axes both ways and random directions."""
    moved, key, directions = c.moved, c.key, c.directions
    axes = np.concatenate([np.eye(len(moved))[moved], -np.eye(len(moved))[moved]])
    each = max(directions // len(points), len(axes) + 2)
    dirs = [np.concatenate([axes, _directions(jr.fold_in(key, 1000 + i), each - len(axes), moved)])
            if len(points) > 1 else np.concatenate([axes, _directions(
                jr.fold_in(key, 0), max(directions - len(axes), 1), moved)])
            for i in range(len(points))]  # fmt: skip
    which = np.concatenate([np.full(len(d), i) for i, d in enumerate(dirs)])
    dirs = np.concatenate(dirs)
    lo, hi, dest, origin = _search(c, points, (which, dirs / c.weights), radius)
    return which, dirs, lo, hi, dest, origin


def _refine(c: _Search, points, best):
    """Directions ever closer around each chosen point's best one (`best`: point ->
    (direction, size, lower, destination)); the best of all at the end."""
    for r, spread in enumerate(defaults.SHOCK_SPREADS):
        top = min(v[1] for v in best.values())
        each = max(c.directions // len(best), 2)
        near = {i: _directions(jr.fold_in(c.key, r + 1 + 7919 * i), each, c.moved, v[0], spread)
                for i, v in best.items()}  # fmt: skip
        which = np.concatenate([np.full(len(d), i) for i, d in near.items()])
        dirs = np.concatenate(list(near.values()))
        lo, hi, dest, _ = _search(c, points, (which, dirs / c.weights), top)
        for i in best:
            k = np.flatnonzero(which == i)[np.argmin(hi[which == i])]
            if hi[k] < best[i][1]:
                best[i] = (dirs[k], hi[k], lo[k], dest[k])
    i = min(best, key=lambda i: best[i][1])
    return i, best[i]


def _check(model, state, *, radius, tolerance, weights, along, span):
    y = np.asarray(state, float).reshape(-1)
    if y.shape != (model.dim,) or not np.isfinite(y).all():
        raise ValueError(f"`state` must be {model.dim} finite numbers ordered as {model.names}.")
    if not (is_real(radius) and np.isfinite(radius) and radius > 0):
        raise ValueError(f"`radius` must be a positive number; got {radius!r}.")
    if not (is_real(tolerance) and 0 < tolerance < radius):
        raise ValueError(f"`tolerance` must be in (0, radius); got {tolerance!r}.")
    w = np.ones(model.dim) if weights is None else np.asarray(weights, float).reshape(-1)
    if w.shape != (model.dim,) or not (np.isfinite(w) & (w > 0)).all():
        raise ValueError(f"`weights` must be {model.dim} positive numbers ordered as "
                         f"{model.names}; got {weights!r}.")  # fmt: skip
    along = check_positive_int(along, "along")
    if along > 1 and model.period is None and not (is_real(span) and 0 < span < np.inf):
        raise ValueError(
            f"`span` must be a positive time for `along`={along} on an autonomous model (the "
            f"orbit's period, e.g. `res.period_time.sel(attractor=...)`); got {span!r}."
        )
    if span is not None and model.period is not None:
        raise ValueError(
            "`span` is for an autonomous model: a forced model's points along its attractor "
            "are one forcing period apart (`along` of them); pass span=None."
        )
    return y, w, along


@float64
def minimal_fatal_shock(
    model: ODEModel,
    state,
    radius: float,
    *,
    perturb=None,
    weights=None,
    along: int = 1,
    span: float | None = None,
    directions: int = defaults.SHOCK_DIRECTIONS,
    tolerance: float = defaults.SHOCK_TOLERANCE,
    seed: int = 0,
    progress: bool = True,
    **settings,
) -> xr.Dataset:
    """The smallest kick (in the `weights` norm) from a state on an attractor, or from
    any of `along` points of it, to another attractor, searched up to `radius`.

    **Arguments:**

    - `model`: an `ODEModel`.
    - `state`: a state on the attractor, ordered as `model.names`, e.g.
        `res.representative.sel(attractor="I")` (for a forced model it is at the
        forcing phase the trials start from).
    - `radius`: the largest kick searched.
    - `perturb`: the coordinates that may be kicked (default all), e.g. velocities
        only for an impulse.
    - `weights`: per coordinate; a kick's size is sqrt(sum (w_i k_i)^2), so coordinates
        of different units compare (e.g. 1 / each coordinate's range). Default 1.
    - `along`: points of the attractor searched from (default 1: `state` alone). An
        autonomous model's points are `state` and the states `span / along` apart in
        time after it (pass `span` = the orbit's period, `res.period_time`, for a limit
        cycle; a long time for a chaotic set); a forced model's are `state`'s images
        one forcing period apart (the points of a period-k orbit or of a chaotic set at
        the phase the trials start from: other forcing phases are not searched).
    - `span`: the time `along`'s points of an autonomous model spread over.
    - `directions`: rays searched at once (default `defaults.SHOCK_DIRECTIONS`), shared
        among the points; the best `defaults.SHOCK_REFINED_POINTS` points are refined.
    - `tolerance`: the search stops when the best bracket is narrower than this, in
        the units of the kick's size (default `defaults.SHOCK_TOLERANCE`).
    - `seed`: the random directions' key.
    - `progress`: a progress bar over the search's rounds.
    - `**settings`: as for `basin_stability`.

    **Returns:** a Dataset with `shock` (over `state`: the kick), `size` (its norm),
    `lower` (the largest harmless kick found along the same direction), `start` (the
    point of the attractor it is applied at), `destination` (the attractor it
    reaches), `destination_state` (a state on it: names are given per run, the state
    identifies it in any other) and `origin` (the attractor of `state`, named in the
    same run); over `point`, the points searched from (`points`) and the smallest
    fatal kick found from each (`point_size`, an upper bound from its share of the
    directions, refined only for the best points: inf where its few directions found
    none). `size` is inf and `shock` NaN when no kick
    up to `radius` is fatal. Kicks onto a saddle (an unstable equilibrium) are not fatal.
    """
    check_model(model)
    y, w, along = _check(model, state, radius=radius, tolerance=tolerance, weights=weights,
                         along=along, span=span)  # fmt: skip
    directions = check_positive_int(directions, "directions", minimum=2)
    key = jr.key(check_seed(seed))
    moved = coordinate_mask(perturb, model.names)
    rounds = int(np.ceil(np.log(radius / tolerance) / np.log(defaults.SHOCK_RADII)))
    points = _along(model, settings, y, along, span) if along > 1 else y[None]
    total = rounds * (1 + len(defaults.SHOCK_SPREADS))
    with tqdm(total=total, desc="minimal fatal shock", unit="round", disable=not progress,
              leave=False) as bar:  # fmt: skip
        c = _Search(model, settings, moved, w, key, directions, rounds, bar)
        which, dirs, lo, hi, dest, origin = _first_scan(c, points, radius)
        if origin[0] in (UNRESOLVED, DIVERGED) or (origin != origin[0]).any():
            raise ValueError(
                f"`state` is not on an attractor: a trial from it (or from a point along it) "
                f"ends {origin[0]}. Pass a state a run settled on, e.g. "
                "`res.representative.sel(attractor=...)`."
            )
        per_point = np.array([hi[which == i].min() for i in range(len(points))])
        if not np.isfinite(per_point).any():
            kick = np.full(model.dim, np.nan)
            return _result(model, y, kick, np.inf, radius=radius, to="", origin=origin[0],
                           points=points, per_point=per_point)  # fmt: skip
        chosen = np.argsort(per_point)[: defaults.SHOCK_REFINED_POINTS]
        best = {}
        for i in chosen[np.isfinite(per_point[chosen])]:
            k = np.flatnonzero(which == i)[np.argmin(hi[which == i])]
            best[int(i)] = (dirs[k], hi[k], lo[k], dest[k])
        i, (direction, size, low, to) = _refine(c, points, best)
        per_point[list(best)] = [v[1] for v in best.values()]
    if size < tolerance:  # a stable attractor's basin holds a ball around it
        raise ValueError(
            f"a kick of {size:.3g}, below `tolerance`={tolerance:g}, already leads from `state` "
            f"to {to}: `state` is not on a stable attractor (an unstable equilibrium or "
            "orbit, or a point on a basin boundary). Pass a state a run settled on."
        )
    # Both names from one run, with the destination's state (names are per run).
    kick = direction / w * size
    labels, _, reps = _classified(model, np.stack([points[i], points[i] + kick]), settings)
    origin, to = labels
    return _result(model, y, kick, size, radius=radius, to=to, origin=origin, low=low,
                   reached=reps[to], start=points[i], points=points,
                   per_point=per_point)  # fmt: skip


def _result(model, y, kick, size, *, radius, to, origin, points, per_point, low=np.nan,
            reached=None, start=None):  # fmt: skip
    nan = np.full(model.dim, np.nan)
    return xr.Dataset(
        {
            "shock": ("state", kick, {"long_name": "the smallest fatal kick found"}),
            "start": ("state", nan if start is None else start, {
                "long_name": "the point of the attractor the kick is applied at"}),
            "destination_state": ("state", nan if reached is None else reached, {
                "long_name": "a state on the attractor the kick leads to"}),
            "size": ((), float(size), {"long_name": "norm of the kick (in `weights`)"}),
            "lower": ((), float(low), {"long_name": "largest harmless kick, same direction"}),
            "destination": ((), to, {"long_name": "attractor the kick leads to"}),
            "origin": ((), origin, {"long_name": "attractor of the unkicked state"}),
            "points": (("point", "state"), points, {"long_name": "points searched from"}),
            "point_size": ("point", per_point, {
                "long_name": "smallest fatal kick found from each point (an upper bound)"}),
        },
        coords={"state": np.array(model.names, dtype=object), "point": np.arange(len(points))},
        attrs={"radius": radius, "start": y.tolist(),
               "method": "minimal_fatal_shock (Halekotte and Feudel 2020)"},
    )  # fmt: skip
