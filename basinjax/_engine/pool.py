"""The lane pool: many trials integrated to their attractors side by side.

Trials run in a *lane pool*: `lanes` trials under `vmap`, block after block
(`_engine.step`). Each block's `BlockRecord` goes into the trial's ring of the last
`window` records; every `judge_every` blocks the settle test (`_identify.settle`)
and the irregular-motion observer (`_identify.irregular`) decide whether it is done.
A lane whose trial settles (or diverges, or runs out of blocks) writes its result and
takes the next trial from the queue, so the batch never waits for its slowest trial.
The pool is carried from one queue to the next and flushed once at the end.
"""

import functools as ft
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from .._identify import irregular as motion
from .._identify import record, settle
from .._identify.record import IRREGULAR, BlockRecord, Features, Layout
from .._model import ODEModel
from .._settings import EngineSettings
from .._status import Status
from . import capture as capture_region
from .capture import Capture
from .step import integrate_blocks, record_shapes


class Pool(NamedTuple):
    """Trials in flight: global trial index (-1: idle lane), state, block count, ring,
    and the statistics of the current observation span (`motion.observe`)."""

    idx: Int[Array, " lane"]
    y: Float[Array, "lane state"]
    k: Int[Array, " lane"]
    ring: BlockRecord  # (lane, window, ...); circular: slot clock % window is the newest
    acc: motion.Accumulator
    clock: Int[Array, ""]  # blocks integrated by the pool (mod judge_every x window)


class Finished(NamedTuple):
    """Trials finished during one call, packed at the front; `idx` -1 past `count`."""

    idx: Int[Array, " slot"]
    status: Int[Array, " slot"]
    blocks: Int[Array, " slot"]
    features: Features  # leading axis: slot
    final: Float[Array, "slot state"]
    count: Int[Array, ""]


def empty_pool(model: ODEModel, s: EngineSettings, lanes: int, dtype) -> Pool:
    """A pool of `lanes` idle lanes (numpy: eager jnp calls would each compile)."""
    lay = Layout.of(model)
    L = lanes
    one = motion.empty_accumulator(lay, s, dtype)
    return Pool(
        idx=np.full((L,), -1, dtype=np.int32),
        y=np.zeros((L, lay.dim), dtype),
        k=np.zeros((L,), np.int32),
        ring=record.blank(record_shapes(model, s, dtype), (L, s.window)),
        acc=motion.Accumulator(*(np.broadcast_to(a, (L, *a.shape)).copy() for a in one)),
        clock=np.zeros((), np.int32),
    )


def _diverged(lay: Layout, y, bound):
    plain = jnp.array(lay.plain, dtype=int)
    big = jnp.any(jnp.abs(y[plain]) > bound) if lay.plain else False
    return ~jnp.all(jnp.isfinite(y)) | big


class Queue(NamedTuple):
    """Trials waiting for a lane: global indices and initial states (padded to a fixed
    length), and how many are real. `limit`: the blocks after which a trial stops,
    unresolved (`max_blocks`, or fewer: a pilot's, `_run/pilot.py`); a value, not a
    setting, so it compiles nothing more."""

    idx: Int[Array, " queue"]
    y0: Float[Array, "queue state"]
    count: Int[Array, ""]
    limit: Int[Array, ""]


class Verdict(NamedTuple):
    """The settle test and the irregular-motion observer on every lane at one block;
    `captured`: settled by entering the capture region (`capture`), not by the test."""

    settled: Bool[Array, " lane"]
    irregular: Bool[Array, " lane"]
    features: Features  # leading axis: lane
    captured: Bool[Array, " lane"] | None  # None: the run has no capture region


def _empty_finished(shapes: Features, slots: int, dim: int, dtype) -> Finished:
    return Finished(
        idx=jnp.full((slots,), -1, jnp.int32),
        status=jnp.zeros((slots,), jnp.int32),
        blocks=jnp.zeros((slots,), jnp.int32),
        features=jax.tree.map(jnp.asarray, record.blank(shapes, (slots,))),
        final=jnp.full((slots, dim), jnp.nan, dtype),
        count=jnp.zeros((), jnp.int32),
    )


def refill(pool: Pool, queue: Queue, qpos):
    """Idle lanes take the next trials of the queue, from its position `qpos`."""
    free = pool.idx < 0
    rank = jnp.cumsum(free) - 1
    src = qpos + rank
    take = free & (src < queue.count)
    src = jnp.clip(src, 0, queue.idx.shape[0] - 1)
    pool = pool._replace(
        idx=jnp.where(take, queue.idx[src], pool.idx),
        y=jnp.where(take[:, None], queue.y0[src], pool.y),
        k=jnp.where(take, 0, pool.k),
        ring=record.clear(pool.ring, take),
        # acc: reset by `accumulate` when a trial's first span begins
    )
    return pool, qpos + jnp.sum(take, dtype=jnp.int32)


@ft.partial(jax.jit, static_argnums=(0, 1))
def _features(lay: Layout, s: EngineSettings, chrono: BlockRecord, acc, k):
    """(settled, irregular, Features, accumulator) of every lane from its ring. Jitted
    (inlined into the engine): `trial_feature_shapes` traces it for the engine's lane
    count first, and the engine's own trace then reuses that trace."""
    settled, regular, disc, residual = jax.vmap(lambda r: settle.judge(lay, s, r))(chrono)
    acc = jax.vmap(lambda *a: motion.accumulate(lay, s, *a))(
        acc, k, chrono.end[:, -s.judge_every :]
    )
    acc, irregular, value, error = jax.vmap(lambda *a: motion.observe(lay, s, *a))(acc, k, residual)
    irregular = irregular & ~settled  # the settle test decides first (`_status`)
    # One set of features for both kinds, NaN where they do not apply.
    nan_where = lambda m, a: jnp.where(record.lead(m, a.ndim), jnp.nan, a)  # noqa: E731
    regular = jax.tree.map(ft.partial(nan_where, irregular), regular)
    value, error = nan_where(~irregular, value), nan_where(~irregular, error)
    disc = {
        key: jnp.where(record.lead(irregular, a.ndim), IRREGULAR if key == "period" else 0, a)
        for key, a in disc.items()
    }
    return settled, irregular, Features(regular, value, error, disc), acc


def verdict(lay: Layout, s: EngineSettings, ring: BlockRecord, acc, k, newest):
    """Judge every lane: `(Verdict, accumulator)`."""
    settled, irregular, features, acc = _features(
        lay, s, record.chronological(ring, newest), acc, k
    )
    return Verdict(settled, irregular, features, None), acc


def captured(lay: Layout, cap: Capture, v: Verdict, y, judged) -> Verdict:
    """`v` with the lanes that are in the capture region at a judged block (and not
    settled by the test) settled there, with the features of the region they are in."""
    no = lambda y: (jnp.zeros(y.shape[:1], bool), jnp.zeros(y.shape[:1], jnp.int32))  # noqa: E731
    into, which = jax.lax.cond(judged, ft.partial(capture_region.inside, lay, cap), no, y)
    into = into & ~v.settled
    ref = lambda f, a: jnp.where(record.lead(into, a.ndim), f[which], a)  # noqa: E731
    features = jax.tree.map(ref, cap.features, v.features)
    return Verdict(v.settled | into, v.irregular & ~into, features, into)


def feature_shapes(lay: Layout, s: EngineSettings, ring: BlockRecord, acc) -> Features:
    """The shapes of one lane's `Features` (abstract: nothing is computed)."""
    k = jnp.zeros(ring.end.shape[:1], jnp.int32)
    out = jax.eval_shape(lambda r, a: _features(lay, s, r, a, k)[2], ring, acc)
    return jax.tree.map(lambda a: jax.ShapeDtypeStruct(a.shape[1:], a.dtype), out)


_FEATURE_SHAPES: dict = {}


def trial_feature_shapes(model: ODEModel, s: EngineSettings, dtype, lanes: int) -> Features:
    """The shapes of one trial's `Features` for this model, as the engine makes them
    (traced once per layout, settings, dtype and lanes: as the engine will call
    `_features`, whose trace it then reuses)."""
    key = (Layout.of(model), s, np.dtype(dtype), lanes)
    if key not in _FEATURE_SHAPES:  # one lane's arrays, the engine's lanes' shapes
        one = empty_pool(model, s, 1, dtype)
        wide = lambda a: jax.ShapeDtypeStruct((lanes, *a.shape[1:]), a.dtype)  # noqa: E731
        ring, acc = jax.tree.map(wide, (one.ring, one.acc))
        _FEATURE_SHAPES[key] = feature_shapes(key[0], s, ring, acc)
    return _FEATURE_SHAPES[key]


@eqx.filter_jit
def rest_features(model: ODEModel, s: EngineSettings, y) -> tuple[Bool[Array, ""], Features]:
    """(settled, features) of a trial at rest at `y` (state,), as the settle test
    sees it: a ring full of the record of one block from `y`. The features a
    `Capture` gives the trials it settles; `settled` false: `y` is not at rest."""
    lay = Layout.of(model)
    _, rec = integrate_blocks(model, s, jnp.zeros((1,), jnp.int32), y[None], chained=True)
    ring = jax.tree.map(lambda a: jnp.repeat(a[:, None], s.window, axis=1), rec)
    one = motion.empty_accumulator(lay, s, y.dtype)
    acc = jax.tree.map(lambda a: jnp.asarray(a)[None], one)
    k = jnp.full((1,), max(s.min_blocks, s.window), jnp.int32)
    settled, _, features, _ = _features(lay, s, ring, acc, k)
    return settled[0], jax.tree.map(lambda a: a[0], features)


def no_verdict(blank: Features, ring: BlockRecord, acc, k, newest):
    """What `verdict` returns on blocks where nothing is judged: `blank` features
    (one row a lane) and nothing settled."""
    no = jnp.zeros(ring.end.shape[:1], bool)
    return Verdict(no, no, blank, None), acc


def write(out: Finished, done, rows: Finished) -> Finished:
    """Append the `rows` of the lanes that are `done` to the finished trials, packed
    at the front (`rows`: one per lane, its `count` unused)."""
    slots = out.idx.shape[0]
    pos = jnp.where(done, out.count + jnp.cumsum(done, dtype=jnp.int32) - 1, slots)
    put = lambda o, x: o.at[pos].set(x, mode="drop")  # noqa: E731
    fields = jax.tree.map(put, out._replace(count=None), rows._replace(count=None))
    return fields._replace(count=out.count + jnp.sum(done, dtype=jnp.int32))


def _status(lay: Layout, s: EngineSettings, pool: Pool, v: Verdict, k, y, *, limit):
    """(done, status) of every lane after a block (`limit`: `Queue.limit`)."""
    diverged = jax.vmap(lambda y: _diverged(lay, y, s.divergence_bound))(y)
    settled = v.settled & (k >= s.min_blocks) & ~diverged
    # A trial the settle test passes is never irregular, even before `min_blocks`
    # (it waits to finish as settled); nothing finishes before `min_blocks`.
    irregular = v.irregular & ~v.settled & (k >= s.min_blocks) & ~diverged
    stop = jnp.minimum(limit, s.max_blocks)
    done = (pool.idx >= 0) & (settled | irregular | diverged | (k >= stop))
    status = jnp.where(
        diverged,
        Status.DIVERGED,
        jnp.where(settled | irregular, Status.SETTLED, Status.UNRESOLVED),
    )
    if v.captured is not None:
        status = jnp.where(settled & v.captured, Status.CAPTURED, status)
    return done, status


def _block(model: ODEModel, s: EngineSettings, queue: Queue, blank: Features, cap, carry):
    """One block of the whole pool: refill, integrate, record, judge, write. `blank`:
    the features of lanes not judged at this block; `cap`: a `Capture`, or None."""
    lay = Layout.of(model)
    J, W = s.judge_every, s.window
    pool, qpos, out, it = carry
    # Trials start only every J blocks and are judged when their block count is a
    # multiple of J: a trial's result depends on its initial state alone, never on
    # the lane or the moment it entered the pool.
    pool, qpos = jax.lax.cond(pool.clock % J == 0, refill, lambda *a: a[::2], pool, queue, qpos)
    y, rec = integrate_blocks(model, s, pool.k, pool.y, chained=True)  # `Layout.chained`
    slot = pool.clock % W
    ring = record.write(pool.ring, rec, slot)
    k = pool.k + 1
    judged = (pool.clock + 1) % J == 0
    judge = ft.partial(verdict, lay, s)
    v, acc = jax.lax.cond(judged, judge, ft.partial(no_verdict, blank), ring, pool.acc, k, slot)
    if cap is not None:
        v = captured(lay, cap, v, y, judged)
    done, status = _status(lay, s, pool, v, k, y, limit=queue.limit)
    rows = Finished(pool.idx, status.astype(jnp.int32), k, v.features, y, None)
    out = jax.lax.cond(jnp.any(done), write, lambda out, *_: out, out, done, rows)
    clock = (pool.clock + 1) % (J * W)
    pool = Pool(idx=jnp.where(done, -1, pool.idx), y=y, k=k, ring=ring, acc=acc, clock=clock)
    return pool, qpos, out, it + 1


@eqx.filter_jit
def run_queue(
    model: ODEModel,
    s: EngineSettings,
    pool: Pool,
    queue: Queue,
    *,
    flush: Bool[Array, ""],
    qpos: Int[Array, ""],
    budget: Int[Array, ""],
    capture: Capture | None = None,
) -> tuple[Pool, Int[Array, ""], Finished]:
    """Feed a queue of trials through the lane pool, from its position `qpos`.

    Returns when the queue is exhausted (or, with `flush`, when every lane is idle),
    or after `budget` blocks, with the pool still holding the trials in flight, the
    queue position reached and the trials finished in this call. Calling it again
    with that position goes on exactly where it stopped: splitting a queue into calls
    changes no result, and keeps each call short (Ctrl-C, progress). Compiled once
    per model, engine settings (`Settings.engine`), lanes and queue length (and
    once more with a `capture` region: trials entering it are settled on its fixed
    point, `Status.CAPTURED`).
    """
    lay, slots = Layout.of(model), queue.idx.shape[0] + pool.idx.shape[0]
    shapes = feature_shapes(lay, s, pool.ring, pool.acc)
    out = _empty_finished(shapes, slots, lay.dim, pool.y.dtype)

    def cond(c):
        pool, qpos, _, it = c
        return ((qpos < queue.count) | (flush & jnp.any(pool.idx >= 0))) & (it < budget)

    start = (pool, jnp.asarray(qpos, jnp.int32), out, jnp.zeros((), jnp.int32))
    blank = jax.tree.map(jnp.asarray, record.blank(shapes, pool.idx.shape))
    body = ft.partial(_block, model, s, queue, blank, capture)
    pool, qpos, out, _ = jax.lax.while_loop(cond, body, start)
    return pool, qpos, out


def joined(parts: list) -> Finished:
    """Host rows (`finished_rows`) of several calls, one after another."""
    rows = [p._replace(count=None) for p in parts]
    out = jax.tree.map(lambda *a: np.concatenate([np.asarray(x) for x in a]), *rows)
    return out._replace(count=np.int32(len(out.idx)))


def subset(rows: Finished, keep) -> Finished:
    """The host rows `keep` (a mask, or indices in the order wanted) of `rows`."""
    part = jax.tree.map(lambda a: np.asarray(a)[keep], rows._replace(count=None))
    return part._replace(count=np.int32(len(part.idx)))


def finished_rows(out: Finished) -> Finished:
    """The finished rows of one call's output (on the host): only they travel on,
    copied (a slice would keep the whole call's output alive while the collector
    waits for a batch: ~157 MB a call for a 100-node grid)."""
    c = int(out.count)
    rows = jax.tree.map(lambda a: np.array(a[:c]), out._replace(count=None))
    return rows._replace(count=out.count)


def queue_done(pool: Pool, qpos, n_queue, flush) -> bool:
    """On the host: whether `run_queue` has nothing left to do for this queue."""
    return bool(qpos >= n_queue) and not (bool(flush) and bool(np.any(np.asarray(pool.idx) >= 0)))
