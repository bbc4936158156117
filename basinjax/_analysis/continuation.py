"""Continuation of basin stability across a parameter, with attractors matched.

`sweep` matches attractors by name, which is arbitrary for unnamed ones (two fixed
points are `FPa` and `FPb` in whatever order). `continuation` follows each attractor
from one parameter value to the next, as Attractors.jl's `AttractorSeedContinueMatch`:

1. **Seed.** At each value the `n` random trials (the same initial conditions at every
   value, as `basin_stability` with that seed draws them) are joined by `seeds` trials
   started on the attractors found at the previous value, so an attractor whose basin
   shrinks below what `n` trials can hit is still found. Seeds are not counted.
2. **Match.** Each attractor is summarised by its extent, the box [orbit_min,
   orbit_max] in units of each coordinate's range, and its sense of rotation (never
   matched to the opposite sense). A coordinate held fixed in `ranges` (width 0) is
   measured in the span of its fixed value and of every attractor's extent in it over
   the whole continuation (in raw units, as before, an attractor's steps in it broke
   its identity). Attractors at consecutive values are paired to minimise the summed
   Chebyshev distance between boxes (the Hungarian method,
   `scipy.optimize.linear_sum_assignment`); a pair farther apart than
   `match_distance` is no pair. A matched attractor keeps its identity; an unmatched
   one at the new value is born there; an unmatched one at the old value dies.
   Identities are never reused: an attractor that vanishes and reappears is new.
3. **Splits.** When a second newborn is as near an old attractor as its match
   (within `defaults.SPLIT_TOLERANCE` of the distance), and nearer it than any other
   old one, the old attractor has split, as a symmetric attractor into a mirror pair
   at a symmetry-breaking pitchfork: giving its identity to one half would break the
   symmetry by chance, so the parent dies and every half is born. An attractor that
   changes into a single one keeps its identity through a change of kind or period:
   at a period doubling the identity continues and its `period` doubles. A chaotic
   transient (kind `transient`: trials still on a chaotic saddle when judged) is not an
   attractor and is never matched to one: at a boundary crisis the transient below it
   dies and the chaotic attractor above it is born, one step apart.
4. **Templates.** Where the model's templates name an attractor, the template's name
   is its identity at every value where it matches (born the first time, dead where
   no attractor matches it, the same identity again if it comes back); only the
   attractors with generated names (`FPa`, `LC1`, ...) are matched by extent, to
   those of the previous value.

Every value runs the same number of trials through the same engine and only `args`
change, so the whole continuation compiles the engine once. (The analyses of the
attractors compile once per model too, except the Floquet map, once per period it
meets, and the Lyapunov scan, at the first irregular attractor.) Values run one
after the other: seeding needs the previous value's attractors.
"""

import json
from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr

from .. import defaults
from .._engine.step import as_dtype
from .._float64 import float64
from .._identify.outcome import Outcome
from .._io import results
from .._io.intervals import probability_vars
from .._model import ODEModel
from .._run import driver
from .._run.basin_stability import (
    admissible_volume,
    after_run,
    initial_conditions,
    resolve_settings,
)
from .._run.collect import per_trial_bytes
from .._status import FAILURES
from .._validate import (
    check_memory,
    check_positive_int,
    check_ranges,
    check_seed,
    is_real,
)
from .sweep import model_builder, models_at, parameter_values


def _run(model, s, initial, n: int, seeds: np.ndarray, *, progress: bool, label: str):
    """One value: n counted trials and the seed trials; the result of the n, without
    its per-trial data (V values of it would grow with n times V)."""

    def with_seeds(index):
        y = np.array(initial(index))  # a copy: jax's arrays are read-only
        extra = index >= n
        y[extra] = seeds[index[extra] - n]
        return y

    out = driver.run(model, s, with_seeds, n + len(seeds), progress=progress, description=label)
    # The post-run passes of `basin_stability` (`features` are refused here, the
    # diagnosis left out: it explains only, at a run's cost): unresolved trials placed
    # by proximity, irregular verdicts rechecked on their own trials. Without them a
    # chaotic saddle (Lorenz below its crisis) was reported as the run alone called it:
    # `limit_cycle`, or `chaotic`, never `transient`.
    out, _ = after_run(model, s.replace(diagnose=False), out, n + len(seeds), {}, label=label)
    counted = Outcome(
        counts=np.bincount(out.label[:n], minlength=len(out.names)), names=out.names,
        descs=out.descs, representative=out.representative, label=out.label[:n],
        status=out.status[:n], blocks=out.blocks[:n], initial=out.initial[:n],
    )  # fmt: skip
    return results.build(model, s, counted, {}).drop_dims("trial")


def _extent(res: xr.Dataset, scale: np.ndarray) -> tuple[list[str], np.ndarray]:
    """The attractors found (not the failure labels), each as its box in range units
    and its sense of rotation per angle (+-1, 0: none) times `MATCH_OPPOSED`: a rotating
    angle's box is 0, and mirror-image rotations may differ only in their sense."""
    names = [a for a in res.attractor.values if a not in FAILURES]
    at = res.sel(attractor=names)
    turns = [
        np.sign(np.nan_to_num(at[v].values)) for v in res.data_vars if v.startswith("winding_")
    ]
    transient = (at.kind.values == "transient").astype(float)
    columns = [
        at.orbit_min.values / scale,
        at.orbit_max.values / scale,
        *[defaults.MATCH_OPPOSED * t[:, None] for t in turns],
        defaults.MATCH_OPPOSED * transient[:, None],  # a transient is not an attractor
    ]
    return names, np.concatenate(columns, axis=1)


def _distances(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """Chebyshev distances between boxes, (before, after); inf where undefined."""
    dist = np.nanmax(np.abs(before[:, None, :] - after[None, :, :]), axis=2)
    return np.where(np.isfinite(dist), dist, np.inf)


def match(before: np.ndarray, after: np.ndarray, limit: float) -> dict[int, tuple[int, float]]:
    """Optimal pairing of attractor boxes: {index after: (index before, distance)},
    less the pairs whose old attractor split (`_split`)."""
    from scipy.optimize import linear_sum_assignment  # here: 0.4 s off `import basinjax`

    if not len(before) or not len(after):
        return {}
    dist = _distances(before, after)
    cost = np.where(dist <= limit, dist, 1e6 + dist.clip(max=1e6))  # too far: last resort
    rows, cols = linear_sum_assignment(cost)
    pairs = {int(c): (int(r), float(dist[r, c])) for r, c in zip(rows, cols, strict=True)
             if dist[r, c] <= limit}  # fmt: skip
    return {j: pair for j, pair in pairs.items() if not _split(dist, pairs, j, limit)}


def _split(dist: np.ndarray, pairs: dict, j: int, limit: float) -> bool:
    """Whether the old attractor paired with new `j` split: another new attractor,
    paired with none and nearer to it than to any other old one, is as near to it as
    `j` (within `defaults.SPLIT_TOLERANCE`), as the two halves of a broken symmetry."""
    i, d = pairs[j]
    near = min(limit, d * (1 + defaults.SPLIT_TOLERANCE))
    return any(k not in pairs and dist[i, k] <= near and int(np.argmin(dist[:, k])) == i
               for k in range(dist.shape[1]) if k != j)  # fmt: skip


def _scales(steps: list, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Each coordinate's unit of extent: its range's width where sampled; where held
    fixed, the span of its fixed value and every attractor's extent at every value
    (1.0 where that is 0 too: the coordinate then tells no attractor apart)."""
    lo, hi = low.copy(), high.copy()
    for res in steps:
        names = [a for a in res.attractor.values if a not in FAILURES]
        if names:
            at = res.sel(attractor=names)
            lo = np.fmin(lo, np.fmin.reduce(at.orbit_min.values, axis=0))
            hi = np.fmax(hi, np.fmax.reduce(at.orbit_max.values, axis=0))
    span = np.where(high > low, high - low, hi - lo)
    return np.where(span > 0, span, 1.0)


def _seed_states(res: xr.Dataset, count: int, fallback: np.ndarray) -> np.ndarray:
    """`count` initial conditions on the attractors of `res`, taken in turn."""
    names = [a for a in res.attractor.values if a not in FAILURES]
    reps = res.representative.sel(attractor=names).values if names else fallback
    return reps[np.arange(count) % len(reps)]


@float64
def continuation(
    model: ODEModel | Callable[[float], ODEModel],
    name: str,
    values: Sequence[float],
    ranges: dict,
    n: int,
    *,
    seed: int = 0,
    seeds: int = defaults.CONTINUATION_SEEDS,
    match_distance: float = defaults.MATCH_DISTANCE,
    progress: bool = True,
    **settings,
) -> xr.Dataset:
    """Basin stability across a parameter, each attractor followed by identity.

    **Arguments:**

    - `model`, `name`, `values`: as for `sweep` (values in the order to follow).
    - `ranges`, `n`, `seed`, `**settings`: as for `basin_stability`; every value uses
        the same `n` initial conditions.
    - `seeds`: trials per value started on the previous value's attractors (default
        `defaults.CONTINUATION_SEEDS`); not counted in the probabilities.
    - `match_distance`: the largest Chebyshev distance, in shares of each coordinate's
        range, between an attractor's extent at two consecutive values for it to be
        the same attractor (default `defaults.MATCH_DISTANCE`).
    - `progress`: a progress bar over the values.

    **Returns:** a Dataset over (`name`, `attractor`), `attractor` being matched
    identities (template names where the model's templates name the attractor, else
    named after the attractor's name where it was born), then `unresolved`
    and `diverged`: `count`, `probability`, `stderr`, `ci_low`, `ci_high`; `local_name`
    (its name in a `basin_stability` run at that value, "" where absent), `kind`,
    `period`, `distance` (to its match at the previous value), `orbit_min`,
    `orbit_max` (with `state`); and per attractor `born` and `died` (the first value
    where it is present, and the first after it where it is gone; NaN: never).
    """
    values = parameter_values(values)
    models = models_at(model_builder(model, name), values, name)
    first = models[0]
    low, high = check_ranges(ranges, first.names)
    n = check_positive_int(n, "n")
    seeds = check_positive_int(seeds, "seeds")
    seed = check_seed(seed)
    if not (is_real(match_distance) and match_distance > 0):
        raise ValueError(f"`match_distance` must be a positive number; got {match_distance!r}.")
    check_memory(n + seeds, per_trial_bytes(first, True), True)
    if first.features is not None:
        raise ValueError(
            "`continuation` follows attractors by their own identity and does not read a "
            "model's `features`; use `sweep` or `basin_stability` for them."
        )
    s = resolve_settings(first, settings)
    dtype = as_dtype(s.dtype)
    low_j, high_j = np.asarray(low, dtype), np.asarray(high, dtype)
    if first.constrained:  # a constraint nothing meets: said before the first run
        admissible_volume(first, seed, low_j, high_j)

    steps, start = [], None
    for k, (v, m) in enumerate(zip(values, models, strict=True)):
        s_v = resolve_settings(m, settings)
        m.check_vector_field(as_dtype(s_v.dtype))
        initial = initial_conditions(m, seed, low, high, dtype)
        if not steps:  # nothing to seed from: more random trials, never counted
            start = initial(np.arange(n, n + seeds))
            seeded = start
        else:
            seeded = _seed_states(steps[-1], seeds, start)
        label = f"{name}={v:g} ({k + 1}/{len(values)})"
        steps.append(_run(m, s_v, initial, n, seeded, progress=progress, label=label))
    extra = {"method": "continuation", "parameter": name, "seed": seed, "seeds": seeds,
             "match_distance": match_distance, "n": n, "values": json.dumps(values)}  # fmt: skip
    attrs = {"schema": results.SCHEMA, **results.provenance(first, s, extra)}
    attrs.pop(f"param_{name}", None)
    templated = frozenset(t.name for m in models for t in m.templates)
    return _assemble(steps, values, _scales(steps, low, high), name=name, limit=match_distance,
                     n=n, states=first.names, attrs=attrs, templated=templated)  # fmt: skip


def _identities(steps, scale, limit, templated=frozenset()):
    """Per value: {local name: (identity, distance to its match)}; identities in order.
    A template's name is its own identity; the other attractors are matched."""
    order, used, chains, last = [], set(templated), [], ([], np.zeros((0, 0)), [])
    for res in steps:
        names, boxes = _extent(res, scale)
        free = [j for j, a in enumerate(names) if a not in templated]
        was = [i for i, a in enumerate(last[0]) if a not in templated]
        pairs = {free[j]: (was[i], d) for j, (i, d) in
                 match(last[1][was], boxes[free], limit).items()}  # fmt: skip
        here = {}
        for j, local in enumerate(names):
            if j in pairs:
                i, dist = pairs[j]
                here[local] = (last[2][i], dist)
            elif local in templated:  # named by its template wherever it matches it
                if local not in order:
                    order.append(local)
                before = last[0].index(local) if local in last[0] else None
                dist = np.nan if before is None else _distances(last[1][[before]], boxes[[j]])
                here[local] = (local, float(np.squeeze(dist)))
            else:  # born here: named after itself, never after one that died
                ident, bump = local, 2
                while ident in used:
                    ident, bump = f"{local}#{bump}", bump + 1
                used.add(ident)
                order.append(ident)
                here[local] = (ident, np.nan)
        chains.append(here)
        last = (names, boxes, [here[a][0] for a in names])
    return chains, order


def _assemble(steps, values, scale, *, name, limit, n, states, attrs, templated) -> xr.Dataset:
    """The continuation's Dataset from the per-value results `steps`."""
    chains, order = _identities(steps, scale, limit, templated)
    ids = order + list(FAILURES)
    V, A, D = len(values), len(ids), len(scale)
    count = np.zeros((V, A), np.int64)
    local = np.full((V, A), "", dtype=object)
    kind = np.full((V, A), "", dtype=object)
    period = np.full((V, A), -1, np.int64)
    dist = np.full((V, A), np.nan)
    lo, hi = np.full((V, A, D), np.nan), np.full((V, A, D), np.nan)
    for k, (res, chain) in enumerate(zip(steps, chains, strict=True)):
        for a in res.attractor.values:
            ident, d = chain.get(a, (a, np.nan))
            j = ids.index(ident)
            r = res.sel(attractor=a)
            count[k, j], local[k, j], kind[k, j] = int(r["count"]), a, str(r["kind"].values)
            period[k, j], dist[k, j] = int(r["period"]), d
            lo[k, j], hi[k, j] = r.orbit_min.values, r.orbit_max.values
    present = local != ""
    born = np.array([values[int(np.argmax(present[:, j]))] for j in range(A)])
    died = np.full(A, np.nan)
    for j in range(A):
        last = V - 1 - int(np.argmax(present[::-1, j]))
        if last < V - 1:
            died[j] = values[last + 1]
    dims = (name, "attractor")
    data = {
        "count": (dims, count, {"long_name": "trials"}),
        **probability_vars(count, np.full((V, 1), n), dims),
        "local_name": (dims, local, {"long_name": "name in a basin_stability run at the value"}),
        "kind": (dims, kind, {"long_name": "kind of attractor"}),
        "period": (dims, period, {"long_name": "period (-1: absent)"}),
        "distance": (dims, dist, {"long_name": "Chebyshev distance to its match at the "
                                  "previous value, in shares of the ranges"}),
        "orbit_min": ((*dims, "state"), lo, {"long_name": "minimum over the orbit"}),
        "orbit_max": ((*dims, "state"), hi, {"long_name": "maximum over the orbit"}),
        "born": ("attractor", born, {"long_name": f"first {name} where present"}),
        "died": ("attractor", died, {"long_name": f"first {name} where gone again (NaN: never)"}),
    }  # fmt: skip
    return xr.Dataset(
        data,
        coords={name: np.asarray(values), "attractor": np.array(ids, dtype=object),
                "state": np.array(states, dtype=object)},
        attrs=attrs,
    )  # fmt: skip
