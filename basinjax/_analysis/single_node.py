"""Single-node basin stability of a network: perturb one node at a time from its
synchronous state and count the trials that return to it (Menck, Heitzig, Kurths,
Schellnhuber 2014, "How dead ends undermine power grid stability", Nat. Commun. 5,
3969: each node's (phi_i, w_i) drawn uniformly from [-pi, pi] x [-15, 15], the other
nodes left at the synchronous state).

All nodes' trials go through the engine in one run (one compilation, one lane pool),
with the reference state itself as trial 0: the attractor it is on names the
synchronous state, whatever the identification calls it.
"""

import json
import numbers
import re
from collections.abc import Mapping, Sequence

import numpy as np
import xarray as xr

from .. import defaults
from .._engine import sampling
from .._engine.step import as_dtype
from .._float64 import float64
from .._io.intervals import interval, probability_vars
from .._io.results import provenance
from .._linear.capture import region as capture_region
from .._model import ODEModel
from .._run import driver
from .._run.basin_stability import after_run, check_model, resolve_settings
from .._run.collect import per_trial_bytes
from .._validate import (
    INT32_MAX,
    check_memory,
    check_positive_int,
    check_seed,
    check_state,
    is_real,
)
from .survivability import check_time, region_bounds, survived


def _pair(spec, where: str) -> tuple[float, float]:
    """(low, high) of a perturbation range; a single number holds the coordinate."""
    if is_real(spec):
        return float(spec), float(spec)
    try:
        lo, hi = (float(v) for v in spec)
    except (TypeError, ValueError):
        raise TypeError(f"`{where}` must be (low, high) or a number; got {spec!r}.") from None
    if not (np.isfinite([lo, hi]).all() and lo <= hi):
        raise ValueError(f"`{where}` needs finite low <= high; got ({lo}, {hi}).")
    return lo, hi


def _by_prefix(names, ranges: Mapping) -> list[tuple[object, dict]]:
    """Every node i that has a coordinate `prefix + str(i)` for each given prefix."""
    found: dict[int, dict] = {}
    for prefix, spec in ranges.items():
        pattern = re.compile(re.escape(str(prefix)) + r"(\d+)$")
        hits = {int(m.group(1)): i for i, n in enumerate(names) if (m := pattern.match(n))}
        if not hits:
            raise ValueError(
                f"`ranges` key {prefix!r} names no node coordinate ({prefix}0, {prefix}1, "
                f"...) of the state {names}."
            )
        pair = _pair(spec, f"ranges[{prefix!r}]")
        for node, index in hits.items():
            found.setdefault(node, {})[index] = pair
    complete = [k for k, v in sorted(found.items()) if len(v) == len(ranges)]
    return [(k, found[k]) for k in complete]


def _per_node(names, ranges: Sequence) -> list[tuple[object, dict]]:
    """One dict {coordinate: (low, high)} per node, nodes numbered from 0."""
    out = []
    for k, spec in enumerate(ranges):
        if not isinstance(spec, Mapping) or not spec:
            raise TypeError(
                f"`ranges[{k}]` must be a dict coordinate -> (low, high); got {spec!r}."
            )
        unknown = [c for c in spec if c not in names]
        if unknown:
            raise ValueError(
                f"`ranges[{k}]` has unknown coordinate(s) {unknown}; the state is {names}."
            )
        out.append((k, {names.index(c): _pair(v, f"ranges[{k}][{c!r}]") for c, v in spec.items()}))
    return out


def _nodes(model: ODEModel, ranges, nodes) -> list[tuple[object, dict]]:
    """[(node label, {coordinate index: (low, high)})], the nodes to perturb."""
    if isinstance(ranges, Mapping):
        found = _by_prefix(model.names, ranges)
    elif isinstance(ranges, Sequence) and not isinstance(ranges, str):
        found = _per_node(model.names, ranges)
    else:
        raise TypeError(
            "`ranges` must be a dict prefix -> (low, high), e.g. {'phi': (-pi, pi), 'w': "
            f"(-15, 15)}}, or one dict per node; got {ranges!r}."
        )
    if nodes is not None:
        labels = [k for k, _ in found]
        wanted = list(nodes)
        missing = [k for k in wanted if k not in labels]
        if missing or not wanted:
            raise ValueError(f"`nodes` must be some of {labels}; got {nodes!r}.")
        found = [found[labels.index(k)] for k in wanted]
    if not found:
        raise ValueError(f"`ranges` perturbs no node of the state {model.names}.")
    return found


def _initial(state, found, n: int, seed: int) -> np.ndarray:
    """(1 + nodes * n, state): the reference state, then each node's n trials; trial
    j (from 0, over all nodes) draws from `fold_in(key(seed), j)`."""
    blocks = [state[None]]
    for k, (_, box) in enumerate(found):
        low, high = state.copy(), state.copy()
        for i, (lo, hi) in box.items():
            low[i], high[i] = lo, hi
        index = np.arange(k * n, (k + 1) * n)
        blocks.append(np.asarray(sampling.draw(seed, index, low, high), np.float64))
    return np.concatenate(blocks)


@float64
def single_node_basin_stability(
    model: ODEModel,
    state,
    ranges,
    n: int,
    *,
    nodes=None,
    seed: int = 0,
    progress: bool = True,
    survival: Mapping | None = None,
    survival_time: float | None = None,
    capture: bool = defaults.CAPTURE,
    **settings,
) -> xr.Dataset:
    """Single-node basin stability: for each node in turn, the share of random
    perturbations of that node alone from `state` after which the system returns to
    the attractor `state` is on (Menck et al. 2014).

    **Arguments:**

    - `model`: an `ODEModel`, e.g. `basinjax.models.network(A, "swing", ...)`.
    - `state`: the reference state (e.g. `basinjax.models.synchronous_state(model)`,
        an `Orbit`, or its `.state`), ordered as `model.names`.
    - `ranges`: what a perturbation draws, uniformly, *replacing* the node's
        coordinates (the other nodes stay at `state`): a dict prefix -> (low, high)
        for every node, `{"phi": (-pi, pi), "w": (-15, 15)}` perturbing `phi{i}` and
        `w{i}` of node i; or a list of dicts, one per node, `{coordinate: (low,
        high)}`. A single number holds a coordinate at that value.
    - `n`: trials per node.
    - `nodes`: which nodes (labels as in `ranges`); default all.
    - `seed`: trial j (numbered over all nodes, node by node) draws from
        `fold_in(key(seed), j)`.
    - `survival`, `survival_time`: also the survivability of each node (Hellmann et
        al. 2016): the share of its trials whose trajectory stays in the desirable
        region `survival` (`{coordinate or prefix: (low, high)}`, e.g. `{"w": (-1, 1)}`
        bounds every node's frequency) for the first `survival_time` time units
        (rounded up to whole blocks: `sample_dt`, or forcing periods), checked
        between steps for autonomous models; a trial that starts outside it has not
        survived.
    - `capture`: settle a trial on `state`'s attractor once it is inside a region
        around `state` where the field was checked to point inward (a sublevel set of
        the linearisation's Lyapunov function, `_linear/capture.py`), instead of
        waiting for the settle test: a power grid's returning trials finish in about a
        third of the blocks. Only where `state` is a linearly stable fixed point
        (shift symmetries left out); `attrs["capture"]` says whether it was used, and
        why not; `attrs["captured"]` counts the trials it settled. A swing network
        also gets the region its energy function proves (`_linear/energy.py`,
        `attrs["capture_energy"]`): on the 100-node test grid its returning trials
        finished in half the blocks again.
    - `progress`: a progress bar.
    - `**settings`: as for `basin_stability`. Unless given here, `max_attractors` is
        `MAX_ATTRACTORS` plus `MAX_ATTRACTORS_PER_NODE` entries per node perturbed
        (every node can have attractors of its own), as far as `TABLE_BYTES` allows,
        and never less than the model's own setting.

    **Returns:** an `xarray.Dataset` with dims `node`, `attractor` and `trial`:
    coordinates on (node, trial) hold each trial's drawn values, named by the
    `ranges` prefixes (`phi`, `w`; `coord0`, ... for a list of dicts);
    `basin_stability` (node), the share returning to `state`'s attractor (named in
    `attrs["synchronous"]`); `count`, `probability`, `stderr`, `ci_low`, `ci_high`
    (node, attractor; Clopper-Pearson at `CONFIDENCE`); `kind` (attractor);
    `label` (node, trial), an index along `attractor`; `blocks` (node, trial), the
    blocks each trial was integrated for. With `survival`:
    `survivability`, `survivability_ci_low`, `survivability_ci_high` (node) and
    `survived` (node, trial).

    **Raises:** `ValueError` naming the argument; also when `state` itself settles on
    no attractor (it is not a stable state of the model).
    """
    check_model(model)
    if not isinstance(capture, bool):
        raise TypeError(f"`capture` must be True or False; got {capture!r}.")
    state = check_state(getattr(state, "state", state), model.dim, "state")
    found = _nodes(model, ranges, nodes)
    n = check_positive_int(n, "n", maximum=(INT32_MAX - 1) // len(found))
    seed = check_seed(seed)
    s = resolve_settings(model, settings)
    if "max_attractors" not in settings:  # the call's own value stands as given
        s = s.replace(max_attractors=_table_size(model, s, len(found)))
    if survival is not None or survival_time is not None:
        survival_time = check_time(survival_time)
        region_bounds(model, survival)
    dtype = as_dtype(s.dtype)
    model.check_vector_field(dtype)
    # nodes x n trials, each its initial state twice over (here and in the run's record)
    check_memory(len(found) * n, per_trial_bytes(model, True) + 16 * model.dim, True)
    y0 = _initial(state, found, n, seed)
    region, about = capture_region(model, s, state) if capture else (None, {"capture": "off"})
    out = driver.run(
        model, s, lambda idx: np.asarray(y0[idx], dtype), len(y0), progress=progress,
        description=f"{model.name}, {len(found)} nodes", capture=region,
    )  # fmt: skip
    attrs = {
        **about,
        "captured": out.captured,
        "method": "single_node_basin_stability",
        "n": n,
        "seed": seed,
        "ranges": json.dumps(_described(model, found)),
        "reference_state": json.dumps([float(v) for v in state]),
    }
    out, attrs = after_run(model, s, out, len(y0), attrs)
    slots = [str(k) for k in ranges] if isinstance(ranges, Mapping) else None
    ds = _dataset(model, s, out, found, attrs)
    if survival is not None:
        ds = _with_survival(model, s, ds, y0[1:], survival, survival_time)
    return ds.assign_coords(_drawn(model, y0[1:].reshape(len(found), n, -1), found, slots))


def _table_size(model: ODEModel, s, nodes: int) -> int:
    """The attractor table of a single-node run: room for `MAX_ATTRACTORS_PER_NODE`
    attractors a node, within `TABLE_BYTES` for the grouping's comparison of a batch
    (2 x lanes trials, the lanes of a full pool at this dimension) against the table,
    and never less than the model's own."""
    want = defaults.MAX_ATTRACTORS + defaults.MAX_ATTRACTORS_PER_NODE * nodes
    lanes = driver.lanes_for(s, INT32_MAX, 1, model.dim)  # a full pool's, for this dim
    fits = defaults.TABLE_BYTES // (8 * 2 * lanes * model.dim)
    return max(s.max_attractors, min(want, fits))


def _with_survival(model: ODEModel, s, ds: xr.Dataset, y0, region, time: float) -> xr.Dataset:
    """`ds` with each node's survivability and its exact interval."""
    ok = survived(model, s, y0, region, time).reshape(ds.sizes["node"], -1)
    n = ok.shape[1]
    lo, hi = interval(ok.sum(1), n)
    region_text = json.dumps({str(k): [float(v) for v in pair] for k, pair in region.items()})
    what = f"staying in {region_text} for t <= {time:g}"
    return ds.assign(
        survivability=("node", ok.mean(1), {"long_name": f"share of trials {what}"}),
        survivability_ci_low=("node", lo, {"long_name": "survivability, interval low"}),
        survivability_ci_high=("node", hi, {"long_name": "survivability, interval high"}),
        survived=(("node", "trial"), ok, {"long_name": f"trial {what}"}),
    ).assign_attrs(survival=region_text, survival_time=time)


def _drawn(model: ODEModel, y0, found, slots) -> dict:
    """The drawn coordinates of each trial, on (node, trial): named by the `ranges`
    prefix (`phi`, `w`), or `coord0`, `coord1`, ... in each node's dict order (NaN
    where a node has fewer)."""
    width = max(len(box) for _, box in found)
    slots = slots or [f"coord{j}" for j in range(width)]
    values = np.full((len(slots), *y0.shape[:2]), np.nan)
    for k, (_, box) in enumerate(found):
        for j, i in enumerate(box):
            values[j, k] = y0[k, :, i]
    return {
        name: (("node", "trial"), values[j], {"long_name": f"perturbed {name} (drawn)"})
        for j, name in enumerate(slots)
    }


def _described(model: ODEModel, found) -> dict:
    return {str(k): {model.names[i]: list(pair) for i, pair in box.items()} for k, box in found}


def _dataset(model: ODEModel, s, out, found, attrs: dict) -> xr.Dataset:
    names = list(out.names)
    sync = int(out.label[0])
    descs = out.descs
    if descs[sync] is None:
        raise ValueError(
            f"`state` reaches no attractor ({names[sync]}): it is not a stable state of "
            f"{model.name}; give its synchronous state (e.g. models.synchronous_state)."
        )
    labels = np.asarray(out.label[1:]).reshape(len(found), -1)
    n = labels.shape[1]
    counts = np.stack([np.bincount(row, minlength=len(names)) for row in labels])
    data = probability_vars(counts, n, ("node", "attractor"))
    p = counts[:, sync] / n
    data["basin_stability"] = (
        "node", p, {"long_name": f"share of single-node perturbations returning to {names[sync]}"}
    )  # fmt: skip
    data["count"] = (("node", "attractor"), counts, {"long_name": "trials"})
    kinds = [name if d is None else d.kind.value for name, d in zip(names, descs, strict=True)]
    data["kind"] = ("attractor", np.array(kinds, dtype=object), {"long_name": "kind"})
    data["label"] = (("node", "trial"), labels, {"long_name": "attractor reached (index)"})
    blocks = np.asarray(out.blocks[1:]).reshape(labels.shape)
    data["blocks"] = (("node", "trial"), blocks, {"long_name": "blocks integrated"})
    nodes = [k if isinstance(k, numbers.Integral) else str(k) for k, _ in found]
    return xr.Dataset(
        data,
        coords={"node": nodes, "attractor": names},
        attrs={**provenance(model, s, attrs), "synchronous": names[sync]},
    )
