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
import numpy as np
from tqdm.auto import tqdm

from . import attractors, identify, integrate, linear, orbit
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
    initial: np.ndarray  # (trial, state) initial conditions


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
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
        count = max(len(devices), cores or 1)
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
    """Groups finished trials into attractors and keeps the per-trial data.

    Labels come from matching against the online table. Each attractor's description
    and representative state come from its lowest-index trial, whatever the order in
    which trials finished, so that a resumed or re-chunked run describes it exactly
    as an uninterrupted one does.
    """

    def __init__(self, model, s, n, dtype, batch: int):
        n_feat, n_disc = identify.feature_sizes(integrate.Layout.of(model))
        K = s.max_attractors
        self.table = (
            np.full((K, n_feat), np.nan, dtype),
            np.zeros((K, n_disc), np.int32),
            np.zeros((), np.int32),
        )
        self.tol = tuple(np.asarray(v, dtype) for v in (s.cluster_tol, s.stat_z, s.settle_tol))
        self.split = identify.regular_size(integrate.Layout.of(model))
        self.batch = batch  # `group` always sees this many trials: compiled once
        self.cpu = jax.devices("cpu")[0]
        self._compiling = None
        self.label = np.full(n, -1, np.int64)
        self.status = np.full(n, integrate.UNRESOLVED, np.int64)
        self.blocks = np.zeros(n, np.int64)
        self.done = np.zeros(n, bool)
        self.rep: dict[int, tuple] = {}  # label -> (trial, features, disc, final state)

    def precompile(self, executor) -> None:
        """Compile `group` on another thread while the engine compiles: the first
        run of a model then waits for one compilation at a time, not two in a row."""
        feats = np.zeros((self.batch, self.table[0].shape[1]), self.table[0].dtype)
        disc = np.zeros((self.batch, self.table[1].shape[1]), np.int32)
        args = (feats, disc, np.zeros(self.batch, bool), *self.table, *self.tol)
        args = jax.device_put(args, self.cpu)  # as `_group` passes them: same cache entry
        lower = lambda: identify.group.lower(*args, split=self.split).compile()  # noqa: E731
        self._compiling = executor.submit(lower)

    def __call__(self, out) -> int:
        """Take a batch of finished trials (a `Finished`, or the same as numpy)."""
        c = int(out.count)
        if c == 0:
            return 0
        idx = np.asarray(out.idx)[:c]
        status = np.asarray(out.status)[:c]
        feats, disc = np.asarray(out.features)[:c], np.asarray(out.disc)[:c]
        lab = np.concatenate(
            [self._group(feats[i : i + self.batch], disc[i : i + self.batch],
                         status[i : i + self.batch]) for i in range(0, c, self.batch)]
        )  # fmt: skip
        self.label[idx], self.status[idx] = lab, status
        self.blocks[idx] = np.asarray(out.blocks)[:c]
        self.done[idx] = True
        final = np.asarray(out.final)[:c]
        for k in np.unique(lab[lab >= 0]):
            members = np.flatnonzero(lab == k)
            j = members[np.argmin(idx[members])]
            if int(k) not in self.rep or idx[j] < self.rep[int(k)][0]:
                self.rep[int(k)] = (int(idx[j]), feats[j], disc[j], final[j])
        return c

    def _group(self, feats, disc, status):
        """`identify.group` on one batch, padded to `self.batch` trials."""
        if self._compiling is not None:
            self._compiling.result()
            self._compiling = None
        c, pad = len(feats), self.batch - len(feats)
        valid = np.pad(status == integrate.SETTLED, (0, pad))
        feats = np.pad(feats, ((0, pad), (0, 0)))
        disc = np.pad(disc, ((0, pad), (0, 0)))
        args = jax.device_put((feats, disc, valid, *self.table, *self.tol), self.cpu)
        lab, *self.table = identify.group(*args, split=self.split)
        return np.asarray(lab)[:c]


def _queues(pending: np.ndarray, size: int) -> list[np.ndarray]:
    return [pending[i : i + size] for i in range(0, len(pending), size)]


def _padded(idx: np.ndarray, Q: int, initial, dtype):
    full = np.zeros(Q, np.int64)
    full[: len(idx)] = idx
    return full.astype(np.int32), initial(full).astype(dtype), np.int32(len(idx))


def _task(model, s_run, initial, idx, Q, dtype):
    """One queue on a cluster worker: a fresh lane pool, run until every trial is done."""
    pool = integrate.empty_pool(model, s_run, dtype)
    qi, y0, nq = _padded(idx, Q, initial, dtype)
    _, out = integrate.run_queue(model, s_run, pool, qi, y0, nq, np.bool_(True))
    return jax.device_get(out)


def _run_on_cluster(client, model, s_run, initial, queues, Q, dtype, take, bar):
    """Queues as Dask tasks; results taken in queue order, as a local run takes them."""
    futures = client.map(
        _task,
        [model] * len(queues),
        [s_run] * len(queues),
        [initial] * len(queues),
        queues,
        [Q] * len(queues),
        [dtype] * len(queues),
        pure=False,
    )
    for f in futures:
        bar.update(take(f.result()))


def run(
    model: ODEModel,
    s: Settings,
    initial: Callable[[np.ndarray], np.ndarray],
    n: int,
    *,
    progress: bool = True,
    description: str = "trials",
    store=None,
    client=None,
) -> Outcome:
    """Integrate trials 0..n-1 (initial conditions from `initial(indices)`).

    Queues of trials go round-robin to the workers, each with its own lane pool; the
    finished trials are grouped in queue order. With a `store` (a `store.Store`),
    trials it already holds are read back instead of integrated, and every batch of
    finished trials is written to it before it is counted. With a Dask `client`, each
    queue is a task on the cluster, with a lane pool of its own.
    """
    dtype = integrate.as_dtype(s.dtype)
    devices = worker_devices(s)
    lanes, Q = shapes(s, n, len(devices))
    s_run = s.replace(lanes=lanes)
    collect = _Collector(model, s, n, dtype, batch=Q + lanes)
    if store is not None:
        for part in store.parts():
            collect(part)
    pending = np.flatnonzero(~collect.done)
    y0_all = np.full((n, model.dim), np.nan, dtype)

    def take(out) -> int:
        if store is not None:  # on disk before it counts: a crash loses no counted trial
            store.write(out)
        return collect(out)

    queues = _queues(pending, Q)
    with tqdm(total=n, desc=description, unit="trial", disable=not progress, leave=False) as bar:
        bar.update(int(collect.done.sum()))
        if client is not None:
            _run_on_cluster(client, model, s_run, initial, queues, Q, dtype, take, bar)
        elif queues:
            _run_local(model, s_run, initial, queues, Q, dtype, devices, y0_all, take, bar, collect)
    return _finish(model, s, collect, _fill(y0_all, initial, Q, dtype))


def _run_local(model, s_run, initial, queues, Q, dtype, devices, y0_all, take, bar, collect):
    """Queues round-robin to one lane pool per worker thread, taken in queue order."""
    pools = [jax.device_put(integrate.empty_pool(model, s_run, dtype), d) for d in devices]

    def work(w, idx):
        qi, y0, nq = _padded(idx, Q, initial, dtype)
        y0_all[idx] = y0[: len(idx)]
        args = jax.device_put((qi, y0, nq, np.bool_(len(idx) == 0)), devices[w])
        pools[w], out = integrate.run_queue(model, s_run, pools[w], *args)
        return jax.device_get(out)

    W = len(devices)
    with ThreadPoolExecutor(W + 1) as ex:
        collect.precompile(ex)
        for r in range(0, len(queues), W):
            futures = [ex.submit(work, w, q) for w, q in enumerate(queues[r : r + W])]
            for f in futures:
                bar.update(take(f.result()))
        # Flush: an empty queue runs each pool until all its lanes are idle.
        for f in [ex.submit(work, w, np.zeros(0, np.int64)) for w in range(W)]:
            bar.update(take(f.result()))


def _fill(y0_all, initial, Q, dtype):
    """Initial conditions not drawn during the run (read from a store, or drawn on a
    cluster), drawn here in queues of the same length: no new compilation."""
    for idx in _queues(np.flatnonzero(np.isnan(y0_all[:, 0])), Q):
        y0_all[idx] = _padded(idx, Q, initial, dtype)[1][: len(idx)]
    return y0_all


def _same_orbit(model, s, descs: list[dict], orbits: list) -> list[int]:
    """Per table entry, the first entry that is the same orbit (itself if none).

    Hybrid models record one event state per surface and block, so two trials on an
    orbit with two impacts on one side in quick succession can see different sets of
    them and enter the table twice. With a Poincare section each entry's orbit is
    refined by Newton onto the section: entries with the same period, the same events
    per period and a refined state on the other's section points (to `period_tol`)
    are one orbit."""
    same = list(range(len(descs)))
    if model.section is None:
        return same
    lay = integrate.Layout.of(model)
    for k, d in enumerate(descs):
        for j in range(k):
            o, dj = orbits[j], descs[j]
            if same[j] != j or not o or "section_states" not in o or "refined_state" not in d:
                continue
            if d["period"] != dj["period"] or d.get("events") != dj.get("events"):
                continue
            gap = np.asarray(
                identify._wrap_angles(lay, o["section_states"] - np.array(d["refined_state"]))
            )
            if np.min(np.max(np.abs(gap), axis=1)) < s.period_tol:
                same[k] = j
                break
    return same


def _finish(model, s, c: _Collector, y0: np.ndarray) -> Outcome:
    label, status = c.label, c.status
    n_used = int(np.asarray(c.table[2]))
    overflow = (status == integrate.SETTLED) & (label < 0)
    if overflow.any():
        warnings.warn(
            f"{overflow.sum()} settled trials found no room in the attractor table "
            f"(max_attractors={s.max_attractors}); they are counted as unresolved.",
            stacklevel=3,
        )
        status = np.where(overflow, integrate.UNRESOLVED, status)
    orbits: list = [None] * n_used
    if model.section is not None and n_used:
        orbits = orbit.characterise(model, s, np.stack([c.rep[k][3] for k in range(n_used)]))
    descs = [
        attractors.describe(model, s, c.rep[k][1], c.rep[k][2], orbits[k]) for k in range(n_used)
    ]
    if s.linear_stability:
        descs = [linear.analyse(model, s, d, c.rep[k][3], orbits[k]) for k, d in enumerate(descs)]
    same = _same_orbit(model, s, descs, orbits)
    canon = [k for k in range(n_used) if same[k] == k]
    names, canon_index = attractors.name_table(model, [descs[k] for k in canon])
    index = np.array([canon_index[canon.index(same[k])] for k in range(n_used)], np.int64)
    n_att = len(names)
    all_names = names + [attractors.UNRESOLVED, attractors.DIVERGED]
    out_label = np.where(
        status == integrate.SETTLED, index[np.maximum(label, 0)] if n_used else 0, 0
    )
    out_label = np.where(status == integrate.UNRESOLVED, n_att, out_label)
    out_label = np.where(status == integrate.DIVERGED, n_att + 1, out_label)
    merged_descs: list[dict | None] = [None] * len(all_names)
    rep = np.full((len(all_names), model.dim), np.nan)
    # Entries merged under one name (by a template) are described by the entry whose
    # representative trial has the lowest index.
    for k in sorted(range(n_used), key=lambda k: c.rep[k][0]):
        j = int(index[k])
        if merged_descs[j] is None:
            merged_descs[j] = descs[k]
            rep[j] = c.rep[k][3]
    return Outcome(out_label, status, c.blocks, all_names, merged_descs, rep, y0)
