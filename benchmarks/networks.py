"""Speed in dimension (issue 24.3): the engine on network models against a bare XLA
RK4 loop of the same vector field, native `sin` and `basinjax.fastmath`'s.

Models: the ring of identical phase oscillators theta_i' = 1 + sin(theta_{i+1} -
theta_i) + sin(theta_{i-1} - theta_i) at N = 10, 50, 200 (`bj.models.network`,
Kuramoto nodes; dense coupling up to 64 nodes, the edge list above), and a 100-node
swing-equation grid (a ring with 20 chords, alternating P = +-1, K = 8, alpha = 0.1).

- bare: `jax.lax.fori_loop` of RK4 steps on a (state, lane) array, as many lanes as
  the engine's pool (512; 128 at dim 200), the field as the engine's batch loop
  takes it (a network's batch field), nothing else (no records, no settle test):
  trajectory-steps/s.
- engine: `basin_stability(..., linear_stability=False)`, second call (compiled):
  trials/s, and trajectory-steps/s = blocks run x steps a block / wall time; on both
  cores (the default, a lane pool each) and with `workers=1` (one core, as the bare
  loop runs).
- single node: `single_node_basin_stability` of the grid at 500 trials a node, on 4
  nodes (the time for all 100 extrapolated from it), or on all 100 with
  `python benchmarks/networks.py single100`.
- pool: the engine's lane pool alone (`run_queue` on one thread, a queue that keeps
  every lane busy): the per-step figure to set against the bare loop.

Every run merges what it measured into networks.json.

Run from the repository root: `python benchmarks/networks.py` (writes
benchmarks/networks.json; numbers in benchmarks/README.md).
"""

import functools as ft
import json
import os
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import basinjax as bj
from basinjax._engine import pool as engine
from basinjax._engine.rk4 import rk4
from basinjax._float64 import float64
from basinjax._identify import symmetry
from basinjax._model import batch_field
from basinjax._run.driver import lanes_for

STEPS = 200
OUT = Path(__file__).with_name("networks.json")


def cpu() -> str:
    """The machine, as this run found it: timings compare only within one kind (the
    machines changed from an AVX-512 VM to an AVX2 EPYC on 2026-12-21)."""
    info = Path("/proc/cpuinfo")
    text = info.read_text() if info.exists() else ""
    model = next((line.split(":", 1)[1].strip() for line in text.splitlines()
                  if line.startswith("model name")), "unknown CPU")  # fmt: skip
    width = "AVX-512" if "avx512f" in text.split() else "no AVX-512"
    return f"{len(os.sched_getaffinity(0))}-core {model}, {width}"


def ring(N: int) -> bj.ODEModel:
    A = np.zeros((N, N))
    i = np.arange(N)
    A[i, (i + 1) % N] = A[i, (i - 1) % N] = 1
    return bj.models.network(A, node="kuramoto", frequency=1.0, name=f"ring{N}")


def grid(N: int = 100) -> bj.ODEModel:
    A = np.zeros((N, N))
    i = np.arange(N)
    A[i, (i + 1) % N] = A[(i + 1) % N, i] = 1
    rng = np.random.default_rng(0)
    for a, b in rng.integers(0, N, (20, 2)):
        if a != b:
            A[a, b] = A[b, a] = 1
    P = np.where(i % 2 == 0, 1.0, -1.0)
    return bj.models.network(A, "swing", power=P, coupling=8.0, name=f"grid{N}")


@float64
def bare_rate(model: bj.ODEModel, dt: float, fast: bool) -> float:
    """Trajectory-steps/s of a plain RK4 loop of the model's field over as many lanes
    as the engine's pool runs on this CPU (`driver.lanes_for`), in float64 as the
    engine runs (outside `float64` the arrays would be float32)."""
    lanes = lanes_for(bj.Settings(), 10**6, 1, model.dim)
    # The field as the engine's batch loop takes it: a network's own batch field
    # (state, lane), which the engine calls instead of vmapping the vector field.
    vf = batch_field(model)
    vf = vf or jax.vmap(model.vector_field, in_axes=(None, 1, None), out_axes=1)
    if fast:
        vf = bj.fastmath.vectorized(vf, strict=False)
    f = lambda t, y: vf(t, y, model.args)  # noqa: E731
    y0 = jnp.asarray(np.random.default_rng(0).uniform(-np.pi, np.pi, (model.dim, lanes)))
    run = jax.jit(lambda y: jax.lax.fori_loop(0, STEPS, lambda k, y: rk4(f, 0.0, y, dt), y))
    assert run(y0).dtype == jnp.float64
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        run(y0).block_until_ready()
        best = min(best, time.perf_counter() - t)
    return STEPS * lanes / best


@float64
def pool_rate(model: bj.ODEModel) -> float:
    """Trajectory-steps/s of the engine's lane pool alone (`run_queue`, as many lanes as
    the engine runs here, a queue long enough to keep them all busy, calls of 64
    blocks, best of three after a first), on the calling thread: per step what the bare
    loop is compared with, without the run's tail, description or post-passes."""
    model = symmetry.resolve(model)  # as the engine gets it: its shifts detected
    s = (model.settings or bj.Settings()).engine
    lanes, steps = lanes_for(bj.Settings(), 10**6, 1, model.dim), round(s.sample_dt / s.dt)
    rng = np.random.default_rng(0)
    y0 = rng.uniform(-np.pi, np.pi, (16 * lanes, model.dim))
    n = np.int32(len(y0))
    queue = engine.Queue(np.arange(n, dtype=np.int32), y0, n, np.int32(s.max_blocks))
    state = engine.empty_pool(model, s, lanes, np.float64)
    call = ft.partial(engine.run_queue, model, s, flush=np.bool_(False), budget=np.int32(64))
    state, qpos, out = call(state, queue, qpos=np.int32(0))
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        state, qpos, out = call(state, queue, qpos=np.int32(qpos))
        jax.block_until_ready(out)
        best = min(best, time.perf_counter() - t)
    # A call ends early once the queue is taken: then it ran fewer than 64 blocks.
    assert int(qpos) < len(y0), "the queue ran out: lengthen it"
    return 64 * steps * lanes / best


def engine_rate(model: bj.ODEModel, n: int, **settings) -> dict:
    """trials/s and trajectory-steps/s of the engine, second call."""
    s = (model.settings or bj.Settings()).replace(**settings)
    steps = max(1, round(s.sample_dt / s.dt))
    ranges = {name: (-np.pi, np.pi) for name in model.angles}
    ranges |= {name: (-1.0, 1.0) for name in model.names if name not in model.angles}
    # No diagnosis: on the 200-ring every trial is still relaxing at max_blocks (its
    # slowest mode decays as (2 pi / N)^2), and the probes would re-run them 4x finer.
    kw = dict(progress=False, linear_stability=False, diagnose=False, **settings)
    bj.basin_stability(model, ranges, min(n, 512), seed=1, **kw)
    t = time.perf_counter()
    res = bj.basin_stability(model, ranges, n, seed=0, **kw)
    wall = time.perf_counter() - t
    blocks = float(res.blocks.sum())
    return {
        "n": n,
        "wall_s": round(wall, 2),
        "trials_per_s": round(n / wall, 1),
        "steps_per_s": round(blocks * steps / wall),
        "mean_blocks": round(blocks / n, 1),
        "attractors": int(res.sizes["attractor"] - 2),
        "unresolved": float(res.probability.sel(attractor="unresolved")),
    }


def single_node(model: bj.ODEModel, nodes: int, n: int = 500) -> dict:
    state = bj.models.synchronous_state(model)
    ranges = {"phi": (-np.pi, np.pi), "w": (-15.0, 15.0)}
    t = time.perf_counter()
    res = bj.single_node_basin_stability(
        model, state, ranges, n, nodes=list(range(nodes)), progress=False
    )
    wall = time.perf_counter() - t
    return {
        "machine": cpu(),
        "nodes": nodes,
        "n_per_node": n,
        "wall_s": round(wall, 1),
        "all_100_nodes_s_extrapolated": round(wall * 100 / nodes),
        "mean_basin_stability": round(float(res.basin_stability.mean()), 3),
        "basin_stability": [round(float(v), 3) for v in res.basin_stability.values],
        "mean_blocks": round(float(res.blocks.mean()), 1),
        "captured": int(res.attrs.get("captured", 0)),
        "attractors": int(res.sizes["attractor"]),
    }


def main(only=None):
    """Measure, and merge what was measured into networks.json (the keys not measured
    this time, earlier single-node runs among them, stay as they were)."""
    out = json.loads(OUT.read_text()) if OUT.exists() else {}
    out.setdefault("machine", "2-core AVX-512 VM (CPU), where an entry names none")
    out.setdefault("models", {})
    dt = bj.defaults.DT_AUTONOMOUS
    cases = [(ring(10), 2000), (ring(50), 500), (ring(200), 48), (grid(), 200)]
    for model, n in [c for c in cases if only is None or c[0].name in only]:
        row = {
            "machine": cpu(),
            "dim": model.dim,
            "lanes": lanes_for(bj.Settings(), 10**6, 1, model.dim),
            "bare_native_steps_per_s": round(bare_rate(model, dt, False)),
            "bare_fast_steps_per_s": round(bare_rate(model, dt, True)),
            "pool_steps_per_s": round(pool_rate(model)),
            "engine": engine_rate(model, n),
            "engine_1_worker": engine_rate(model, n, workers=1),
        }
        # The bare loop runs on one core; the engine on both (one lane pool each) by
        # default: per core, compare the bare loop with the one-worker engine.
        bare = row["bare_fast_steps_per_s"]
        row["engine_over_bare_fast"] = round(row["engine"]["steps_per_s"] / bare, 3)
        row["one_worker_over_bare_fast"] = round(row["engine_1_worker"]["steps_per_s"] / bare, 3)
        row["pool_over_bare_fast"] = round(row["pool_steps_per_s"] / bare, 3)
        out["models"][model.name] = row
        print(model.name, json.dumps(row), flush=True)
    if only is None or "single100" in only:  # all 100 nodes: `networks.py single100`
        key = "single_node_grid100" if only is None else "single_node_grid100_all_nodes"
        out[key] = single_node(grid(), nodes=4 if only is None else 100)
        print(json.dumps(out[key]), flush=True)
    OUT.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:] or None)
