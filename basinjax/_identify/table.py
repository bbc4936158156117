"""The attractor table: trials labelled by matching their features against the
entries found so far, new entries added for new attractors (jitted).

Discrete features (period, -1 for irregular; turns per period of each angle, or its
rotation direction) must match exactly, continuous ones to `cluster_tol`, for two
trials to share an attractor; the statistics of irregular trials to `stat_z`
combined standard errors: no distance to tune per model. `group` assigns labels chunk
by chunk against a growing table whose first entry for an attractor is the first
trial found on it.
"""

import functools as ft

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from .record import IRREGULAR, Features


def _pairwise(test, a, b) -> Array:
    """`test` on every (trial, entry) pair of one leaf, a (trial, ...) against b
    (entry, ...), true where it holds for the whole leaf: (trial, entry)."""
    x = test(a[:, None], b[None, :])
    return jnp.all(x.reshape(*x.shape[:2], -1), axis=-1)


def _every(test, a, b) -> Array:
    """`_pairwise` over every leaf of two pytrees, and-ed: (trial, entry)."""
    return ft.reduce(
        jnp.logical_and, jax.tree.leaves(jax.tree.map(ft.partial(_pairwise, test), a, b))
    )


CIRCULAR = ("lo", "hi", "event_lo", "event_hi")
"""Regular features whose angle components are positions on the circle: compared as
the shortest arc between them (a fixed point at +pi and one at -pi are the same)."""


def circular(regular_shapes: dict, angles) -> dict:
    """Per regular feature, a mask of the components compared on the circle: the
    `angles` (state,) mask for the features in `CIRCULAR`, False elsewhere."""
    angles = np.asarray(angles, bool)
    return {
        k: np.broadcast_to(angles if k in CIRCULAR else False, v.shape).copy()
        for k, v in regular_shapes.items()
    }


def _arc(d, on):
    return jnp.where(on, jnp.mod(d + jnp.pi, 2 * jnp.pi) - jnp.pi, d)


def _match(f: Features, t: Features, tols):
    """(trial, entry) matrix: equal discrete features, and regular features within
    `tol` (angles on the circle); for irregular trials, statistics within `z`
    combined standard errors."""
    tol, z, floor, circ = tols
    same = _every(lambda a, b: a == b, f.disc, t.disc)
    diffs = {k: _arc(f.regular[k][:, None] - t.regular[k][None, :], circ[k]) for k in circ}
    close = ft.reduce(
        jnp.logical_and,
        [jnp.all((jnp.abs(d) <= tol).reshape(*d.shape[:2], -1), axis=-1) for d in diffs.values()],
    )
    allowed = z * jnp.sqrt(f.error[:, None] ** 2 + t.error[None, :] ** 2) + floor
    alike = jnp.all(jnp.abs(f.value[:, None] - t.value[None, :]) <= allowed, axis=-1)
    irregular = (f.disc["period"] == IRREGULAR)[:, None]
    return same & jnp.where(irregular, alike, close)


@jax.jit
def group(features: Features, valid, table: Features, n_used, tols):
    """Label trials against the attractor table, adding entries for new attractors.

    **Arguments:**

    - `features`: `Features` of a batch of trials (leading axis: trial); `valid`:
        which have settled.
    - `table`, `n_used`: the table so far (`Features` with a leading axis of fixed
        capacity K), and how many entries it holds.
    - `tols`: `(cluster_tol, stat_z, settle_tol, circular)`: regular features within
        the first (the components `circular` marks, see `circular`, on the circle);
        statistics of irregular trials within `stat_z` errors plus `settle_tol`.

    **Returns:** `(labels, table, n_used)`; label -1 for trials not valid, or beyond
    the table's capacity.
    """
    K = table.disc["period"].shape[0]
    used = jnp.arange(K) < n_used
    m = _match(features, table, tols) & used[None, :] & valid[:, None]
    labels = jnp.where(jnp.any(m, axis=1), jnp.argmax(m, axis=1), -1)

    def cond(c):
        labels, _, n = c
        return jnp.any(valid & (labels < 0)) & (n < K)

    def body(c):
        labels, tab, n = c
        j = jnp.argmax(valid & (labels < 0))
        tab = jax.tree.map(lambda t, x: t.at[n].set(x[j]), tab, features)
        entry = jax.tree.map(lambda t: t[n][None], tab)
        new = _match(features, entry, tols)[:, 0]
        labels = jnp.where(valid & (labels < 0) & new, n, labels)
        labels = labels.at[j].set(n)  # a NaN-free rep always matches itself
        return labels, tab, n + 1

    return jax.lax.while_loop(cond, body, (labels, table, n_used))
