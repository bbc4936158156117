"""Lyapunov exponents by tangent vectors through the integrator's own steps.

The block map y -> y(block) of the engine (RK4, with located impacts for hybrid
models) is linearised by `jax.linearize`: its Jacobian is that of the discrete map
the ensemble integrates, impacts included (differentiating through the located
crossing and the reset gives the saltation matrix). `dim` tangent vectors are pushed
through each block and re-orthonormalised by QR (Benettin et al. 1980); the logs of
R's diagonal, averaged, are the exponents; `count` tangent vectors (from the
first `count` axes) give the `count` leading ones at `count / dim` of the cost. Their
standard errors come from the spread of `lyapunov_batches` batch averages
(`Settings`). Exponents are per model time unit.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._engine import step
from .._float64 import float64
from .._model import ODEModel
from .._settings import Settings
from .._validate import INT32_MAX, check_positive_int, check_settings_arg, check_state


@eqx.filter_jit
def _scan(model: ODEModel, s: Settings, y0: Float[Array, " state"], blocks: int, count: int):
    """Per block: log growth of each orthonormalised tangent, and the state's extremes."""

    def block(y):
        return step.integrate_block(model, s, 0, y)

    def body(c, _):
        y, Q = c
        (y1, rec), push = jax.linearize(block, y)
        JQ = jax.vmap(lambda v: push(v)[0], in_axes=1, out_axes=1)(Q)
        Q1, R = jnp.linalg.qr(JQ)
        d = jnp.diagonal(R)
        Q1 = Q1 * jnp.where(d < 0, -1.0, 1.0)[None, :]  # a continuous frame
        return (y1, Q1), (jnp.log(jnp.abs(d)), rec.lo, rec.hi, y1)

    Q0 = jnp.eye(model.dim, count, dtype=y0.dtype)
    _, out = jax.lax.scan(body, (y0, Q0), None, length=blocks)
    return out


@float64
def lyapunov_spectrum(
    model: ODEModel,
    y0,
    s: Settings | None = None,
    blocks: int | None = None,
    count: int | None = None,
) -> dict:
    """Lyapunov spectrum of the orbit from `y0` (a state on the attractor).

    **Arguments:**

    - `model`: an `ODEModel` or `MapModel`.
    - `y0`: a state on the attractor, ordered as `model.names`.
    - `s`: the settings (the model's by default).
    - `blocks`: the averaging length in blocks (default `s.lyapunov_blocks`).
    - `count`: how many of the leading exponents (default all `model.dim`; fewer cost
        less, one tangent vector each).

    **Returns:** a dict with `exponents` (descending, per time unit), `errors` (their
    standard errors from batch means), `time` (averaging time), and the orbit's
    extremes `lo`, `hi` and mean embedded state over the averaging time.
    """
    if not isinstance(model, ODEModel):
        raise TypeError(f"`model` must be a basinjax.ODEModel; got {type(model).__name__}.")
    y0 = check_state(y0, model.dim, "y0")
    check_settings_arg(s, "s")
    if blocks is not None:
        check_positive_int(blocks, "blocks", minimum=2, maximum=INT32_MAX)
    if count is not None:
        check_positive_int(count, "count", maximum=model.dim)
    out = spectrum(model, y0, s, blocks, count)
    if not np.all(np.isfinite(out["exponents"])):
        raise ValueError(
            "the orbit from `y0` diverged or became non-finite within the averaging time: "
            "no Lyapunov exponents (start on a bounded attractor)."
        )
    return out


def spectrum(
    model: ODEModel, y0, s: Settings | None = None, blocks: int | None = None, count=None
) -> dict:
    """`lyapunov_spectrum` without its argument checks (basinjax's own calls)."""
    count = int(count or model.dim)
    s = step.differentiable(model, s or model.settings or Settings())
    blocks = blocks or s.lyapunov_blocks
    batches = min(s.lyapunov_batches, blocks)
    blocks -= blocks % batches
    duration = step.block_steps(model, s).duration
    y0 = jnp.asarray(y0, step.as_dtype(s.dtype))
    logs, lo, hi, ys = jax.device_get(_scan(model, s.engine, y0, blocks, count))
    per_batch = logs.reshape(batches, -1, count).mean(axis=1) / duration
    order = np.argsort(-per_batch.mean(axis=0))
    per_batch = per_batch[:, order]
    return {
        "exponents": per_batch.mean(axis=0),
        "errors": per_batch.std(axis=0, ddof=1) / np.sqrt(batches),
        "time": blocks * duration,
        "lo": lo.min(axis=0),
        "hi": hi.max(axis=0),
        "final": ys[-1],
    }
