"""A "limit cycle" that is a stable focus approached slowly (issue #22.2).

A trajectory spiralling into a weakly damped focus changes little from block to
block: at a coarse `settle_tol` (1e-3, or float32's) it passes the settle test while
its range is still above `rest_tol`, and is described as a limit cycle. When Newton
finds no periodic orbit there, this module asks whether a stable fixed point inside
the orbit's box explains it, and checks by trying: the representative is integrated
on for twice the time the slowest eigenvalue needs to shrink the range below
`rest_tol`. Only if it then rests within `rest_tol` of that point is the entry
re-described as the fixed point, with a `kind_note`; a real limit cycle around a
stable focus keeps its range and its kind.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._engine import step
from .._identify.attractor import Attractor, Kind
from .._identify.record import Layout
from .._model import ODEModel
from .._settings import Settings
from . import floquet


def _ends(model: ODEModel, s: Settings, y0, steps: int, last: int):
    """The states of the last `last` of `steps` RK4 steps from `y0`."""
    one = s.replace(sample_dt=s.dt)
    k = jnp.zeros(1, jnp.int32)

    def advance(_, y):
        return step.integrate_blocks(model, one, k, y)[0]

    def keep(y, _):
        y1 = step.integrate_blocks(model, one, k, y)[0]
        return y1, y1[0]

    y = jax.lax.fori_loop(0, steps - last, advance, jnp.asarray(y0)[None])
    return np.asarray(jax.lax.scan(keep, y, None, length=last)[1])


def _box(desc: Attractor, names) -> tuple[np.ndarray, np.ndarray]:
    return np.array([desc.lo[n] for n in names]), np.array([desc.hi[n] for n in names])


def settled_focus(model: ODEModel, s: Settings, desc: Attractor, rep) -> Attractor | None:
    """The fixed point a slowly spiralling "limit cycle" entry rests on, checked by
    integrating on (see the module docstring); None where that is not shown."""
    if model.period is not None or desc.kind != Kind.LIMIT_CYCLE:
        return None
    lo, hi = _box(desc, model.names)
    fp = floquet.fixed_point(model, (lo + hi) / 2, settings=s)
    lay = Layout.of(model)
    x = np.asarray(fp.state)
    off_centre = np.abs(np.asarray(lay.wrap(jnp.asarray(x - (lo + hi) / 2))))
    if not (fp.converged and fp.stable) or np.any(off_centre > (hi - lo) / 2 + s.rest_tol):
        return None  # no stable fixed point inside the orbit's box
    # The slowest decay, leaving out a symmetry family's neutral directions (`family`
    # eigenvalues nearest zero, left out of `stable` too).
    decay = np.sort(-np.real(fp.eigenvalues))[fp.family or 0 :]
    rate = float(decay[0]) if len(decay) else 0.0
    if not rate > 0:
        return None
    span = float(np.max(hi - lo))
    time = 2 * math.log(max(span, s.rest_tol) / (0.5 * s.rest_tol)) / rate
    per_block = step.block_steps(model, s)
    steps = int(math.ceil(time / s.dt))
    last = s.window * per_block.steps
    if steps > s.max_blocks * per_block.steps:
        return None  # it would not rest within the trial budget: not shown
    ends = _ends(model, s, rep, steps + last, last)
    off = np.abs(np.asarray(lay.wrap(jnp.asarray(ends - x[None]))))
    if not np.all(off < s.rest_tol):
        return None
    point = dict(zip(model.names, x.tolist(), strict=True))
    return desc.replace(
        kind=Kind.FIXED_POINT,
        lo=point,
        hi=point,
        kind_note=(
            f"settled within settle_tol={s.settle_tol:g} while still spiralling into a "
            f"stable focus (slowest decay rate {rate:.3g}); integrated on for {time:.3g} "
            f"time units it rests within rest_tol={s.rest_tol:g} of the fixed point. A "
            "smaller settle_tol settles such trials as the fixed point directly."
        ),
        multipliers=fp.multipliers.tolist(),
        eigenvalues=fp.eigenvalues.tolist(),
        multiplier_max=fp.multiplier_max,
        lyapunov_max=fp.lyapunov_max,
        stable=1.0,
        stability_note=None,
        newton_residual=fp.residual,
        family_dim=fp.family,
        refined_state=x.tolist(),
        period_time=None,
    )
