"""500 distinct models (n = 16 each) in one process: it finishes, and its memory maps
stay bounded (issue #22, item 10). Each model is a new vector field, so each compiles
its own engine; `_run/memory.py` clears JAX's compiled programs past half of the
kernel's map limit.

    python benchmarks/many_models.py [COUNT]

Prints the maps every 50 models, the most seen, and the time. Timings only.
"""

import sys
import time
import warnings

import jax.numpy as jnp

import basinjax as bj
from basinjax._run import memory


def well(c):
    return lambda t, y, a: jnp.stack([y[1], -c * y[1] + y[0] - y[0] ** 3])


def main(count: int) -> None:
    t, most, released = time.perf_counter(), 0, 0
    for k in range(count):
        model = bj.ODEModel(well(0.2 + k * 1e-4), ("x", "v"), name=f"well{k}")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            bj.basin_stability(model, {"x": (-2, 2), "v": (-2, 2)}, 16, progress=False)
        released += sum("cleared JAX's compiled programs" in str(w.message) for w in caught)
        most = max(most, memory.maps() or 0)
        if k % 50 == 49:
            print(f"{k + 1} models: {memory.maps():,} maps, {time.perf_counter() - t:.0f} s")
    print(f"done: {count} models, most maps {most:,} of {memory.limit():,}, "
          f"released {released} times, {time.perf_counter() - t:.0f} s")  # fmt: skip


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 500)
