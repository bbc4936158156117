"""Initial conditions: uniform draws in the ranges, one random key per trial.

Trial `i` draws from `jax.random.fold_in(jax.random.key(seed), i)`, so the initial
condition of a trial depends on (seed, i) only: not on chunking, order or device.
"""

import jax
import jax.numpy as jnp
import jax.random as jr
from jaxtyping import Array, Float, Int


@jax.jit
def draw(
    seed: Int[Array, ""],
    index: Int[Array, " trial"],
    low: Float[Array, " state"],
    high: Float[Array, " state"],
) -> Float[Array, "trial state"]:
    """Initial conditions of trials `index`: uniform in [low, high) per coordinate.

    Coordinates with low == high are held fixed at that value exactly.
    """
    base = jr.key(jnp.asarray(seed, jnp.uint32))

    def one(i):
        u = jr.uniform(jr.fold_in(base, i), low.shape, dtype=low.dtype)
        return jnp.where(high > low, low + u * (high - low), low)

    return jax.vmap(one)(index)
