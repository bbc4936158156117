"""The host-side driver: queues of trials through the lane pool, grouping, bookkeeping.

Shared by `basin_stability` (random initial conditions) and `basins_grid` (a grid):
both hand it a function from trial indices to initial conditions, so both go through
the same integration and identification code path.
"""

import dataclasses
import os
from collections.abc import Callable

import jax
import numpy as np
from tqdm.auto import tqdm

from .. import defaults
from .._engine import pool as engine
from .._engine.step import as_dtype, in_dtype
from .._identify import symmetry
from .._identify.outcome import Outcome
from .._linear import kinds
from .._model import ODEModel
from .._settings import Settings
from . import memory, pilot
from .collect import Collector
from .finish import finish
from .workers import (
    Job,
    padded,
    pending_queues,
    pow2_at_least,
    queue_length,
    run_local,
    run_on_cluster,
)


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


def lanes_for(s: Settings, n: int, workers: int, dim: int = 1, cpu: bool | None = None) -> int:
    """Lanes of each worker's pool: `s.lanes` (on a CPU, at most `LANE_STATE / dim`, a
    power of two, for a high-dimensional model, and half that again where several
    pools share the CPU: `cpu` None asks JAX's default backend), unless a worker has
    fewer than half that many trials; then an eighth (or a 64th) of it. So the lanes,
    and with them the compiled
    engine, are the same for every n from ~lanes/2 trials a worker up (n >= 512 at the
    defaults on two cores), and small runs (tests, probes) do not integrate hundreds
    of idle lanes; at most three engines per model."""
    per_worker = max(1, -(-n // workers))
    lanes = s.lanes
    if jax.default_backend() == "cpu" if cpu is None else cpu:  # a cache-sized pool
        fits = 1 << max(0, (defaults.LANE_STATE // max(dim, 1)).bit_length() - 1)
        if fits < lanes and workers > 1:  # cache-bound already, and pools side by side
            fits //= defaults.LANE_STATE_SHARED
        lanes = min(lanes, max(fits, defaults.LANES_MIN))
    for _ in range(2):
        if per_worker < lanes // 2 and lanes // 8 >= 8:
            lanes //= 8
    return lanes


def job_for(model: ODEModel, s: Settings, initial, n: int, workers: int, cpu=None) -> Job:
    """The run's shapes: lanes (above), queues of equal length (a multiple of the
    lanes, at most `chunk_size`) so that the round robin gives every worker the same
    share (n = 10,000 on two workers once went as 8,192 and 1,808), and queue arrays
    of one length fixed by the settings."""
    lanes = lanes_for(s, n, workers, model.dim, cpu)
    width = max(s.chunk_size, lanes)
    queue = queue_length(s.chunk_size, n, workers, lanes)
    dtype = as_dtype(s.dtype)
    return Job(model, s.engine, initial, lanes, queue, pow2_at_least(width), dtype)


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
    keep_trials: bool = True,
    capture=None,
) -> Outcome:
    """Integrate trials 0..n-1 (initial conditions from `initial(indices)`).

    Queues of trials go round-robin to the workers, each with its own lane pool; the
    finished trials are grouped in queue order. With a `store` (a `store.Store`),
    trials it already holds are read back instead of integrated, and every batch of
    finished trials is written to it before it is counted. With a Dask `client`, each
    queue is a task on the cluster, with a lane pool of its own. Without
    `keep_trials`, only counts are kept: memory does not grow with n. With a
    `capture` (`_engine.capture.Capture`), trials entering its region settle there.
    """
    memory.release_if_needed()  # hundreds of models in one process: before the crash
    model = in_dtype(symmetry.resolve(model), as_dtype(s.dtype))  # before any tracing
    devices = worker_devices(s)
    # A cluster's workers may be GPUs whatever this process runs on: lanes as set.
    job = job_for(model, s, initial, n, len(devices), cpu=False if client is not None else None)
    if capture is not None:
        job = dataclasses.replace(job, capture=capture)
    # `group` sees batches of 2 x lanes: about what one call finishes (compiled once).
    shapes = engine.trial_feature_shapes(model, job.engine, job.dtype, job.lanes)
    collect = Collector(
        s, n, shapes, batch=2 * job.lanes, keep_trials=keep_trials, angles=model.angle_index,
        keep_finals=model.features is not None,
    )  # fmt: skip
    if store is not None:
        for part in store.parts():
            collect(part)
    y0_all = np.full((n, model.dim), np.nan, job.dtype) if keep_trials else None

    def take(out) -> int:
        if store is not None:  # on disk before it counts: a crash loses no counted trial
            store.write(out)
        return collect(out)

    about = pilot.plan(model, s, n, collect.done.count()) if capture is None else {}
    with tqdm(total=n, desc=description, unit="trial", disable=not progress, leave=False) as bar:
        bar.update(collect.done.count())
        ahead = (lambda: kinds.prepare(model, s)) if s.linear_stability else None
        if about is None:  # the pilot, then the rest of the trials with its capture
            job, about, queues = pilot.run(
                model, s, job, devices, shapes, y0_all=y0_all, take=take, bar=bar,
                collect=collect, ahead=ahead,
            )  # fmt: skip
            ahead = None
        else:  # the trials a store holds left out, and the rest split evenly
            size, queues = pending_queues(collect.done, s.chunk_size, len(devices), job.lanes)
            job = dataclasses.replace(job, queue=size)
        if client is not None:
            run_on_cluster(client, job, list(queues), take, bar)
        else:
            run_local(
                job, queues, devices, y0_all=y0_all, take=take, bar=bar, collect=collect,
                ahead=ahead,
            )  # fmt: skip
    if store is not None:
        store.compact()  # a few files, not one per batch
    if keep_trials:
        _fill(y0_all, job)
    return dataclasses.replace(finish(model, s, collect, y0_all), capture=about)


def _fill(y0_all: np.ndarray, job: Job) -> None:
    """Initial conditions not drawn during the run (read from a store, or drawn on a
    cluster), drawn here in queues of the same length: no new compilation."""
    missing = np.flatnonzero(np.isnan(y0_all[:, 0]))
    for i in range(0, len(missing), job.queue):
        idx = missing[i : i + job.queue]
        y0_all[idx] = padded(job, idx).y0[: len(idx)]
