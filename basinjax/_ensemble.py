"""The host-side driver: queues of trials through the lane pool, grouping, bookkeeping.

Shared by `basin_stability` (random initial conditions) and `basins_grid` (a grid):
both hand it a function from trial indices to initial conditions, so both go through
the same integration and identification code path.
"""

import dataclasses
import warnings
from collections.abc import Callable

import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from . import attractors, identify, integrate
from .model import ODEModel
from .settings import Settings


@dataclasses.dataclass
class Outcome:
    """Per-trial results (numpy) and the attractor table, named and ordered."""

    label: np.ndarray  # (trial,) index into `names`
    status: np.ndarray  # (trial,) integrate.SETTLED / UNRESOLVED / DIVERGED
    blocks: np.ndarray  # (trial,) blocks integrated
    names: list[str]  # attractors, then "unresolved", "diverged"
    descs: list[dict | None]  # per name; None for the two failure labels
    representative: np.ndarray  # (name, state) final state of a trial on it


def _pow2_at_least(n: int) -> int:
    return 1 << max(0, int(n - 1).bit_length())


def shapes(s: Settings, n: int) -> tuple[int, int]:
    """(lanes, queue length) for `n` trials: never more lanes than ~trials/4."""
    lanes = min(s.lanes, _pow2_at_least(max(1, n // 4)))
    queue = min(s.chunk_size, _pow2_at_least(n))
    return lanes, max(queue, lanes)


def run(
    model: ODEModel,
    s: Settings,
    initial: Callable[[np.ndarray], np.ndarray],
    n: int,
    *,
    progress: bool = True,
    description: str = "trials",
) -> Outcome:
    """Integrate trials 0..n-1 (initial conditions from `initial(indices)`)."""
    dtype = integrate.as_dtype(s.dtype)
    lanes, Q = shapes(s, n)
    s_run = s.replace(lanes=lanes)
    lay = integrate.Layout.of(model)
    n_feat, n_disc = identify.feature_sizes(lay)
    K = s.max_attractors
    table = (
        jnp.full((K, n_feat), jnp.nan, dtype),
        jnp.zeros((K, n_disc), jnp.int32),
        jnp.zeros((), jnp.int32),
    )
    label = np.full(n, -1, np.int64)
    status = np.full(n, integrate.UNRESOLVED, np.int64)
    blocks = np.zeros(n, np.int64)
    rep_state: dict[int, np.ndarray] = {}
    pool = integrate.empty_pool(model, s_run, dtype)
    tol = jnp.asarray(s.cluster_tol, dtype)

    def collect(out):
        nonlocal table
        valid = (out.status == integrate.SETTLED) & (jnp.arange(out.idx.shape[0]) < out.count)
        lab, tf, td, n_used = identify.group(out.features, out.disc, valid, *table, tol)
        table = (tf, td, n_used)
        c = int(out.count)
        idx = np.asarray(out.idx[:c])
        lab = np.asarray(lab[:c])
        label[idx], status[idx], blocks[idx] = (
            lab,
            np.asarray(out.status[:c]),
            np.asarray(out.blocks[:c]),
        )
        final = np.asarray(out.final[:c])
        for k in np.unique(lab[lab >= 0]):
            rep_state.setdefault(int(k), final[np.argmax(lab == k)])
        return c

    with tqdm(total=n, desc=description, unit="trial", disable=not progress, leave=False) as bar:
        for start in range(0, n, Q):
            idx = np.arange(start, start + Q)
            n_queue = min(Q, n - start)
            y0 = jnp.asarray(initial(np.minimum(idx, n - 1)), dtype)
            pool, out = integrate.run_queue(
                model,
                s_run,
                pool,
                jnp.asarray(idx, jnp.int32),
                y0,
                jnp.asarray(n_queue, jnp.int32),
                jnp.asarray(False),
            )
            bar.update(collect(out))
        empty = jnp.zeros((Q,), jnp.int32), jnp.zeros((Q, lay.dim), dtype)
        pool, out = integrate.run_queue(
            model, s_run, pool, *empty, jnp.asarray(0, jnp.int32), jnp.asarray(True)
        )
        bar.update(collect(out))
    return _finish(model, s, table, label, status, blocks, rep_state)


def _finish(model, s, table, label, status, blocks, rep_state) -> Outcome:
    tf, td, n_used = (np.asarray(a) for a in table)
    n_used = int(n_used)
    overflow = (status == integrate.SETTLED) & (label < 0)
    if overflow.any():
        warnings.warn(
            f"{overflow.sum()} settled trials found no room in the attractor table "
            f"(max_attractors={s.max_attractors}); they are counted as unresolved.",
            stacklevel=3,
        )
        status = np.where(overflow, integrate.UNRESOLVED, status)
    descs = [attractors.describe(model, s, tf[k], td[k]) for k in range(n_used)]
    names, index = attractors.name_table(model, descs)
    n_att = len(names)
    all_names = names + [attractors.UNRESOLVED, attractors.DIVERGED]
    out_label = np.where(
        status == integrate.SETTLED, index[np.maximum(label, 0)] if n_used else 0, 0
    )
    out_label = np.where(status == integrate.UNRESOLVED, n_att, out_label)
    out_label = np.where(status == integrate.DIVERGED, n_att + 1, out_label)
    merged_descs: list[dict | None] = [None] * len(all_names)
    rep = np.full((len(all_names), model.dim), np.nan)
    for k in range(n_used):  # the first table entry of a name describes it
        j = int(index[k])
        if merged_descs[j] is None:
            merged_descs[j] = descs[k]
            rep[j] = rep_state.get(k, np.nan)
    return Outcome(out_label, status, blocks, all_names, merged_descs, rep)
