"""Survivability: the share of perturbed trials whose trajectory stays inside a
desirable region for a time window (Hellmann, Schultz, Grabow, Heitzig, Kurths 2016,
"Survivability of deterministic dynamical systems", Sci. Rep. 6, 29654), e.g. every
node's frequency deviation within bounds for the first T time units after a fault.

The trials are the engine's own: blocks of the run's fixed steps (`_engine.step`;
RK4 where the run's steps are adaptive). An autonomous model's extremes are taken
with the turning points between steps (cubic Hermite, within O(h^4) of the true
extreme), so a trajectory that leaves the region between two steps is caught; a
forced or hybrid model's at the steps. A trial that starts outside the region, or
leaves it once, has not survived, whatever it does after; one that diverges has left
it.
"""

import math
from collections.abc import Mapping

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._engine import step
from .._engine.step import in_dtype
from .._model import ODEModel
from .._run.driver import lanes_for
from .._settings import Settings
from .._validate import INT32_MAX, is_real


def region_bounds(model: ODEModel, region) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) per state coordinate of a desirable region: `{name or prefix: (low,
    high)}`; a prefix (`"w"`) bounds every coordinate `w0, w1, ...`. Unbounded
    coordinates get -inf, inf. Angles cannot be bounded (they wrap)."""
    if region is None:
        raise TypeError("`survival_time` needs `survival`, the region, e.g. {'w': (-0.5, 0.5)}.")
    if not isinstance(region, Mapping) or not region:
        raise TypeError(
            "`survival` must be a dict coordinate or prefix -> (low, high), e.g. "
            f"{{'w': (-0.5, 0.5)}}; got {region!r}."
        )
    low, high = np.full(model.dim, -np.inf), np.full(model.dim, np.inf)
    for key, pair in region.items():
        try:
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise TypeError(f"`survival[{key!r}]` must be (low, high); got {pair!r}.") from None
        if not lo < hi or math.isnan(lo) or math.isnan(hi):
            raise ValueError(f"`survival[{key!r}]` needs low < high; got ({lo}, {hi}).")
        hits = [i for i, n in enumerate(model.names) if n == key or _numbered(n, str(key))]
        if not hits:
            raise ValueError(f"`survival` key {key!r} names no coordinate of {model.names}.")
        angles = [model.names[i] for i in hits if model.names[i] in model.angles]
        if angles:
            raise ValueError(f"`survival` cannot bound angles (they wrap): {angles}.")
        low[hits], high[hits] = lo, hi
    return low, high


def _numbered(name: str, prefix: str) -> bool:
    return name.startswith(prefix) and name[len(prefix) :].isdigit()


def check_time(time) -> float:
    if not (is_real(time) and math.isfinite(time) and time > 0):
        raise ValueError(f"`survival_time` must be a finite number > 0; got {time!r}.")
    return float(time)


@eqx.filter_jit
def _inside(model: ODEModel, s: Settings, Y, low, high, blocks: int):
    """(lane,) whether each trajectory from `Y` stays in [low, high] for `blocks`."""

    def body(carry, k):
        y, ok = carry
        y1, rec = step.integrate_blocks(model, s, jnp.full(y.shape[0], k), y)
        inside = jnp.all((rec.lo >= low[None]) & (rec.hi <= high[None]), axis=1)
        return (y1, ok & inside & jnp.all(jnp.isfinite(y1), axis=1)), None

    ok = jnp.all((Y >= low[None]) & (Y <= high[None]), axis=1)
    (_, ok), _ = jax.lax.scan(body, (Y, ok), jnp.arange(blocks))
    return ok


def survived(model: ODEModel, s: Settings, y0: np.ndarray, region, time: float) -> np.ndarray:
    """(trial,) bool: whether each trial from `y0` stays in `region` for `time` (model
    time units, rounded up to whole blocks)."""
    low, high = region_bounds(model, region)
    duration = step.block_steps(model, s).duration
    blocks = max(1, math.ceil(time / duration - 1e-9))
    s = step.fixed_step(model, s)
    dtype = step.as_dtype(s.dtype)
    model = in_dtype(model, dtype)  # a float32 run is float32 throughout
    width = lanes_for(s, INT32_MAX, 1, model.dim)  # a full pool's, as the run's
    out = []
    for start in range(0, len(y0), width):
        chunk = np.asarray(y0[start : start + width], dtype)
        pad = np.concatenate([chunk, np.repeat(chunk[-1:], width - len(chunk), 0)])
        ok = _inside(model, s, jnp.asarray(pad), low.astype(dtype), high.astype(dtype), blocks)
        out.append(np.asarray(ok)[: len(chunk)])
    return np.concatenate(out)
