"""Where the engine's time goes on Case 1: one core, one lane pool, warm.

    taskset -c 0 python benchmarks/breakdown.py

Each line is the lane pool (`_engine.pool.run_queue`, 512 lanes, 200 blocks a call,
three calls, best of them) with a part knocked out or its cadence changed, and last
the bare RK4 loop (`_engine.step._steps_batch` in a `fori_loop`): the limit the pool
approaches. Figures are lane-steps per second (a lane-step: one RK4 step of one
lane, busy or idle). Timings only: nothing is asserted.
"""

import time

import jax
import jax.numpy as jnp
import numpy as np

import basinjax as bj
from basinjax._engine import pool, step
from basinjax._identify import settle
from basinjax.models import duffing

MODEL = bj.models.duffing_pendulum(**duffing.CASES[1])
BLOCKS, QUEUE = 200, 100_000


JUDGE = settle.judge


def _no_judge(lay, s, ring):
    """The settle test's outputs, shaped as its own, with nothing computed."""
    _, regular, disc, _ = jax.eval_shape(lambda r: JUDGE(lay, s, r), ring)
    x = ring.end[-1, 0]
    regular = jax.tree.map(lambda a: jnp.full(a.shape, x, a.dtype), regular)
    disc = jax.tree.map(lambda a: jnp.zeros(a.shape, a.dtype), disc)
    return jnp.asarray(False), regular, disc, x


def pool_rate(s: bj.Settings) -> float:
    rng = np.random.default_rng(0)
    qy, qidx = rng.uniform(-1, 1, (QUEUE, 4)), np.arange(QUEUE, dtype=np.int32)
    lanes = pool.empty_pool(MODEL, s.engine, s.lanes, np.float64)
    queue = pool.Queue(qidx, qy, jnp.asarray(QUEUE), np.int32(s.max_blocks))

    def call(lanes, qpos):
        return pool.run_queue(
            MODEL, s.engine, lanes, queue, flush=jnp.asarray(False), qpos=qpos,
            budget=jnp.asarray(BLOCKS),
        )  # fmt: skip

    lanes, qpos, out = call(lanes, jnp.asarray(0))
    jax.block_until_ready(out)
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        lanes, qpos, out = call(lanes, qpos)
        jax.block_until_ready(out)
        best = min(best, time.perf_counter() - t)
    return BLOCKS * s.lanes * step.block_steps(MODEL, s).steps / best


def bare_rate(s: bj.Settings) -> float:
    Y = jnp.asarray(np.random.default_rng(0).uniform(-1, 1, (s.lanes, 4)))
    advance = lambda k, y: step._steps_batch(MODEL, s, 0.0, y)[0]  # noqa: E731
    run = jax.jit(lambda Y: jax.lax.fori_loop(0, 100, advance, Y))
    run(Y).block_until_ready()
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        run(Y).block_until_ready()
        best = min(best, time.perf_counter() - t)
    return 100 * s.lanes * step.block_steps(MODEL, s).steps / best


def main():
    with jax.enable_x64(True):
        rows = [
            (f"pool, judge_every={j}", pool_rate(bj.Settings(judge_every=j))) for j in (8, 4, 1)
        ]
        settle.judge = _no_judge
        try:
            # max_period only feeds the judge (replaced): a new compilation, same cadence
            rows.append(
                ("pool, no settle test (nothing finishes)", pool_rate(bj.Settings(max_period=7)))
            )
        finally:
            settle.judge = JUDGE
        rows.append(("bare RK4 loop (no pool)", bare_rate(bj.Settings())))
    for name, rate in rows:
        print(f"{name:45s} {rate / 1e6:6.2f} M lane-steps/s")


if __name__ == "__main__":
    main()
