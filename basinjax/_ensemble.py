"""The host-side driver: queues of trials through the lane pool, grouping, bookkeeping.

Shared by `basin_stability` (random initial conditions) and `basins_grid` (a grid):
both hand it a function from trial indices to initial conditions, so both go through
the same integration and identification code path.
"""

import dataclasses
import os
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import jax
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


def worker_devices(s: Settings) -> list:
    """One device per worker. On CPU, one worker per core, all on the CPU device: XLA
    runs concurrent executions on separate threads (measured 2.1x on 2 cores, where
    sharding over two host devices gave ~1.2x). On accelerators, one per device."""
    devices = jax.devices()
    if s.workers is not None:
        count = s.workers
    elif devices[0].platform == "cpu":
        count = max(len(devices), len(os.sched_getaffinity(0)))
    else:
        count = len(devices)
    return [devices[w % len(devices)] for w in range(count)]


def shapes(s: Settings, n: int, workers: int) -> tuple[int, int]:
    """(lanes, queue length) for `n` trials: never more lanes than ~trials/4 a worker."""
    per_worker = max(1, -(-n // workers))
    lanes = min(s.lanes, _pow2_at_least(max(1, per_worker // 4)))
    queue = min(s.chunk_size, _pow2_at_least(per_worker))
    return lanes, max(queue, lanes)


class _Collector:
    """Groups finished trials into attractors, in a fixed order, and keeps per-trial data."""

    def __init__(self, model, s, n, dtype):
        n_feat, n_disc = identify.feature_sizes(integrate.Layout.of(model))
        K = s.max_attractors
        self.table = (
            jnp.full((K, n_feat), jnp.nan, dtype),
            jnp.zeros((K, n_disc), jnp.int32),
            jnp.zeros((), jnp.int32),
        )
        self.tol = jnp.asarray(s.cluster_tol, dtype)
        self.label = np.full(n, -1, np.int64)
        self.status = np.full(n, integrate.UNRESOLVED, np.int64)
        self.blocks = np.zeros(n, np.int64)
        self.rep_state: dict[int, np.ndarray] = {}

    def __call__(self, out) -> int:
        c = int(out.count)
        valid = (out.status == integrate.SETTLED) & (jnp.arange(out.idx.shape[0]) < c)
        cpu = jax.devices("cpu")[0]
        args = jax.device_put((out.features, out.disc, valid, *self.table, self.tol), cpu)
        lab, *self.table = identify.group(*args)
        idx, lab = np.asarray(out.idx[:c]), np.asarray(lab[:c])
        self.label[idx] = lab
        self.status[idx] = np.asarray(out.status[:c])
        self.blocks[idx] = np.asarray(out.blocks[:c])
        final = np.asarray(out.final[:c])
        for k in np.unique(lab[lab >= 0]):
            self.rep_state.setdefault(int(k), final[np.argmax(lab == k)])
        return c


def run(
    model: ODEModel,
    s: Settings,
    initial: Callable[[np.ndarray], np.ndarray],
    n: int,
    *,
    progress: bool = True,
    description: str = "trials",
) -> Outcome:
    """Integrate trials 0..n-1 (initial conditions from `initial(indices)`).

    Queues of trials go round-robin to the workers, each with its own lane pool; the
    finished trials are grouped in queue order, so the result does not depend on
    which worker finished first.
    """
    dtype = integrate.as_dtype(s.dtype)
    devices = worker_devices(s)
    lanes, Q = shapes(s, n, len(devices))
    s_run = s.replace(lanes=lanes)
    pools = [jax.device_put(integrate.empty_pool(model, s_run, dtype), d) for d in devices]
    collect = _Collector(model, s, n, dtype)

    def work(w, start):
        idx = np.arange(start, start + Q)
        n_queue = max(0, min(Q, n - start))
        y0 = initial(np.clip(idx, 0, n - 1)).astype(dtype)
        args = jax.device_put(
            (idx.astype(np.int32), y0, np.int32(n_queue), np.bool_(n_queue == 0)), devices[w]
        )
        pools[w], out = integrate.run_queue(model, s_run, pools[w], *args)
        return jax.block_until_ready(out)

    starts = list(range(0, n, Q))
    W = len(devices)
    with (
        tqdm(total=n, desc=description, unit="trial", disable=not progress, leave=False) as bar,
        ThreadPoolExecutor(W) as ex,
    ):
        for r in range(0, len(starts), W):
            futures = [ex.submit(work, w, st) for w, st in enumerate(starts[r : r + W])]
            for f in futures:
                bar.update(collect(f.result()))
        # Flush: an empty queue (start past n) runs each pool until all lanes idle.
        for f in [ex.submit(work, w, n) for w in range(W)]:
            bar.update(collect(f.result()))
    return _finish(model, s, collect)


def _finish(model, s, c: _Collector) -> Outcome:
    label, status, blocks, rep_state = c.label, c.status, c.blocks, c.rep_state
    tf, td, n_used = (np.asarray(a) for a in c.table)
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
