"""Workers: queues of trials through one lane pool per worker thread (or as Dask
tasks), finished trials handed to the host in queue order, Ctrl-C at a safe point."""

import dataclasses
import functools as ft
import itertools
import queue as queue_mod
import signal
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import jax
import numpy as np

from .. import defaults
from .._engine import pool as engine
from .._engine.capture import Capture
from .._float64 import float64
from .._model import ODEModel
from .._settings import EngineSettings
from .collect import Done


@dataclasses.dataclass(frozen=True)
class Job:
    """What every worker of one run shares: the model, the compiled engine's settings,
    the initial conditions of trial indices, and the shapes. `lanes` and `width` (the
    length every queue's arrays are padded to) come from the settings, not from the
    number of trials, so runs of any n reuse one compiled engine; `queue` (trials per
    queue) splits the work evenly between the workers. `capture`: a verified region
    around a known fixed point (`_engine/capture`), or None. `limit`: trials stop,
    unresolved, after this many blocks (a pilot's: `Queue.limit`); None: `max_blocks`."""

    model: ODEModel
    engine: EngineSettings
    initial: Callable[[np.ndarray], np.ndarray]
    lanes: int
    queue: int
    width: int
    dtype: Any
    capture: Capture | None = None
    limit: int | None = None


def pow2_at_least(n: int) -> int:
    return 1 << max(0, int(n - 1).bit_length())


def queue_length(chunk_size: int, n: int, workers: int, lanes: int) -> int:
    """Trials a queue: n split evenly between the workers, in queues that are a
    multiple of the lanes and at most `chunk_size` (or the lanes)."""
    per_worker = max(1, _ceil_div(n, workers))
    queues = _ceil_div(per_worker, chunk_size)  # per worker
    queue = _ceil_div(_ceil_div(per_worker, queues), lanes) * lanes
    return min(max(queue, lanes), max(chunk_size, lanes))


def _ceil_div(a: int, b: int) -> int:
    return -(-a // b)


def queues_of(done: Done, size: int) -> Iterator[np.ndarray]:
    """The unfinished trials, in index order, in queues of `size` (the last one
    shorter), made as they are needed from windows of indices: a store or a pilot
    that finished some trials leaves no short queue in the middle (one worker would
    then wait for the other at the end)."""
    held = np.zeros(0, np.int64)
    for first in range(0, done.n, size):
        held = np.concatenate([held, done.pending(first, min(first + size, done.n))])
        if len(held) >= size:
            yield held[:size]
            held = held[size:]
    if len(held):
        yield held


def pending_queues(done: Done, chunk_size: int, workers: int, lanes: int) -> tuple[int, Iterator]:
    """(queue length, the queues) of the trials not finished yet (none read from a
    store, or finished by a pilot), split evenly between the workers."""
    size = queue_length(chunk_size, max(done.n - done.count(), 1), workers, lanes)
    return size, queues_of(done, size)


def padded(job: Job, idx: np.ndarray):
    """A queue as the engine takes it: indices, initial conditions, valid count, the
    arrays padded to `job.width` whatever the queue's length (one compilation)."""
    full = np.zeros(job.width, np.int64)
    full[: len(idx)] = idx
    y0 = job.initial(full).astype(job.dtype)
    limit = job.engine.max_blocks if job.limit is None else job.limit
    return engine.Queue(full.astype(np.int32), y0, np.int32(len(idx)), np.int32(limit))


def _calls(job: Job, pool, queue, flush: bool, device=None, stop=None):
    """Run one queue (`padded` arrays) through `pool` in calls of `CALL_BLOCKS`
    blocks; yields `(pool, finished)` after each call, until the queue is done or
    `stop` is set."""
    nq, flushing = queue.count, np.bool_(flush)
    if device is not None:
        queue, flushing = jax.device_put((queue, flushing), device)
    qpos, budget = np.int32(0), np.int32(defaults.CALL_BLOCKS)
    run = ft.partial(
        engine.run_queue, job.model, job.engine, flush=flushing, budget=budget,
        capture=job.capture,
    )  # fmt: skip
    while not engine.queue_done(pool, qpos, nq, flush):
        if stop is not None and stop.is_set():
            return
        pool, qpos, out = run(pool, queue, qpos=qpos)
        qpos = np.int32(qpos)  # on the host, as the first call's: one compiled signature
        yield pool, engine.finished_rows(jax.device_get(out))


def empty_pool(job: Job):
    return engine.empty_pool(job.model, job.engine, job.lanes, job.dtype)


@float64  # on a cluster worker, in its own thread
def _task(job: Job, idx: np.ndarray):
    """One queue on a cluster worker: a fresh lane pool, run until every trial is done."""
    return [out for _, out in _calls(job, empty_pool(job), padded(job, idx), flush=True)]


def run_on_cluster(client, job: Job, queues: list, take, bar) -> None:
    """Queues as Dask tasks; results taken in queue order, as a local run takes them."""
    futures = client.map(_task, [job] * len(queues), queues, pure=False)
    for f in futures:
        for out in f.result():
            bar.update(take(out))


_END = object()  # a worker's output stream: the end of one queue


class _Threads:
    """One worker thread per device, each with its own lane pool, fed queues through an
    inbox and handing finished trials back through an unbounded outbox (a worker never
    waits for the host). Worker 0's first call compiles the engine; the others start
    when it is back, so that two threads never compile the same program at once."""

    def __init__(self, job: Job, devices: list, y0_all):
        self.job, self.devices, self.y0_all = job, devices, y0_all
        self.pools = [jax.device_put(empty_pool(job), d) for d in devices]
        self.inbox = [queue_mod.Queue() for _ in devices]
        self.outbox = [queue_mod.Queue() for _ in devices]
        self.stop, self.compiled = threading.Event(), threading.Event()
        self.threads = [
            threading.Thread(target=float64(self._work), args=(w,), daemon=True)
            for w in range(len(devices))
        ]
        for t in self.threads:
            t.start()

    def _work(self, w: int) -> None:
        try:
            if w:
                self.compiled.wait()
            while (item := self.inbox[w].get()) is not None:
                self._queue(w, *item)
        except BaseException as e:  # handed to the main thread, raised there
            self.outbox[w].put(e)
        finally:
            self.compiled.set()  # worker 0 stopping (done, failed) never blocks the others

    def _queue(self, w: int, idx: np.ndarray, flush: bool) -> None:
        q = padded(self.job, idx)
        if self.y0_all is not None:
            self.y0_all[idx] = q.y0[: len(idx)]
        for pool, out in _calls(self.job, self.pools[w], q, flush, self.devices[w], self.stop):
            self.pools[w] = pool
            self.outbox[w].put(out)
            self.compiled.set()
        self.outbox[w].put(_END)

    def give(self, w: int, idx: np.ndarray, flush: bool = False) -> None:
        self.inbox[w].put((idx, flush))

    def drain(self, w: int, take, bar, interrupted: threading.Event) -> None:
        """Take worker w's finished trials until the end of its current queue."""
        while True:
            if interrupted.is_set():
                raise KeyboardInterrupt
            try:
                out = self.outbox[w].get(timeout=0.1)
            except queue_mod.Empty:
                continue
            if out is _END:
                return
            if isinstance(out, BaseException):
                raise out
            bar.update(take(out))

    def salvage(self, take) -> None:
        """After an interrupt: take (and store) what the workers finished, as they stop."""
        self.stop.set()
        self.close(join=False)
        alive = lambda: any(t.is_alive() for t in self.threads)  # noqa: E731
        while alive() or any(not b.empty() for b in self.outbox):
            for b in self.outbox:
                try:
                    out = b.get(timeout=0.05)
                except queue_mod.Empty:
                    continue
                if out is not _END and not isinstance(out, BaseException):
                    take(out)

    def close(self, join: bool = True) -> None:
        for box in self.inbox:
            box.put(None)
        for t in self.threads if join else ():
            t.join()


def _rounds(threads: _Threads, queues, take, bar, interrupted) -> None:
    """Queues round-robin to the workers, one round handed out ahead (no worker waits
    for the host), taken in queue order; then a flush empties every pool."""
    W = len(threads.devices)
    rounds = iter(lambda: list(itertools.islice(queues, W)), [])
    current = next(rounds, None)
    for w, idx in enumerate(current or []):
        threads.give(w, idx)
    while current:
        ahead = next(rounds, None)
        for w, idx in enumerate(ahead or []):
            threads.give(w, idx)
        for w in range(len(current)):
            threads.drain(w, take, bar, interrupted)
        current = ahead
    for w in range(W):  # an empty queue runs each pool until all its lanes are idle
        threads.give(w, np.zeros(0, np.int64), flush=True)
    for w in range(W):
        threads.drain(w, take, bar, interrupted)


def run_local(job: Job, queues, devices: list, *, y0_all, take, bar, collect, ahead=None) -> None:
    """Queues round-robin to one lane pool per worker thread, taken in queue order.

    The main thread writes and groups the finished trials in queue order while the
    workers go on. Ctrl-C (or any error) sets `stop`: each worker returns after its
    current call, the trials finished so far are still taken (and stored), and the
    interrupt is raised. `ahead` (what the run's end will compile, where that is known)
    runs on the compiling thread after `group`; the run returns once both are done. An
    error there is left to the run's end, which calls the same code and raises it."""
    first = next(queues, None)
    if first is None:  # a complete store: nothing to integrate, nothing to compile
        return
    threads = _Threads(job, devices, y0_all)
    compiler = ThreadPoolExecutor(1)
    # Ctrl-C sets a flag that `drain` turns into KeyboardInterrupt at a safe point:
    # raised by Python's own handler it can land in a destructor, where it is ignored
    # (seen once in ten runs), and the run would go on.
    interrupted = threading.Event()
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda *a: interrupted.set()) if main else None
    early = None
    try:
        collect.precompile(compiler)
        early = compiler.submit(float64(ahead)) if ahead is not None else None
        _rounds(threads, itertools.chain([first], queues), take, bar, interrupted)
    except BaseException:
        if early is not None:  # not needed now, if it has not started
            early.cancel()
        if main:  # a second Ctrl-C stops the salvage too
            signal.signal(signal.SIGINT, previous)
        threads.salvage(take)
        raise
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
        threads.close()
        compiler.shutdown()
