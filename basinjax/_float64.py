"""float64 for basinjax's own computations, without switching the user's process.

JAX's `jax_enable_x64` is process-wide when set with `jax.config.update`, and
thread-local inside `with jax.enable_x64(True):`. basinjax enters that context in
each public function that computes, and in each thread it starts: the method
compares stroboscopic samples to 1e-5, which float32 cannot do reliably over long
transients, while the user's own JAX code keeps whatever setting it had.
"""

import functools as ft

import jax


def float64(fn):
    """Run `fn` with JAX's float64 enabled (in this thread, for this call)."""

    @ft.wraps(fn)
    def wrapper(*args, **kwargs):
        with jax.enable_x64(True):
            return fn(*args, **kwargs)

    return wrapper
