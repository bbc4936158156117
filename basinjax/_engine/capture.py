"""Capture: trials that enter a verified region around a known stable fixed point
are settled on it there, instead of waiting for the settle test.

Near a linearly stable fixed point x* a trial converges exponentially, but the settle
test waits until the block extremes of two half windows agree to `settle_tol`: with a
power grid's damping 0.1 (decay e^(-0.05 t)) that is ~260 time units after the
trial came within 1 of x*. The region (`_linear.capture`) is a sublevel set
{z' P z < level} of the quadratic Lyapunov function of the linearisation, in the
coordinates `quotient` (shift symmetries quotiented out), on whose boundary the
field itself was checked to point inward: a trial inside it stays inside and
converges to x*. It is tested on judged blocks only, like the settle test, so a
trial's result still depends on its initial state alone.

A swing network has a second, much larger region (`Energy`, `_linear/energy.py`):
where its energy function is below a barrier that no trajectory can cross, proved
rather than sampled. A trial is captured when it is in either.

A forced model's stable periodic orbits get one region each of their P points on the
stroboscopic section (`_linear/orbit_capture.py`): the same sublevel sets, of the
Lyapunov function of the P-period map, checked on the map itself. A `Capture` holds
K such regions (K centres, padded with empty ones, level 0), each with the features
its trials are given.
"""

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from .._identify import symmetry
from .._identify.record import Features, Layout


class Energy(NamedTuple):
    """A swing network's energy region (`_linear/energy.py`): the states whose edge
    differences (wrapped) are all within `gamma`, wind around no cycle, and whose
    energy E = sum H w^2 / 2 - sum_e drive_e d_e - sum_e weight_e cos d_e is below
    `level`."""

    phase: Int[Array, " node"]  # the state's coordinates of the phases
    speed: Int[Array, " node"]  # and of the frequencies
    src: Int[Array, " edge"]  # each undirected edge once: d_e = phi[src] - phi[dst]
    dst: Int[Array, " edge"]
    weight: Float[Array, " edge"]  # K A_ij
    drive: Float[Array, " edge"]  # c with B c = P: sum_i P_i phi_i = sum_e c_e d_e
    inertia: Float[Array, " node"]
    cycles: Float[Array, "cycle edge"]  # a fundamental cycle basis, entries 0, +-1
    gamma: Float[Array, ""]
    level: Float[Array, ""]


class Capture(NamedTuple):
    """K verified capture regions, as the engine takes them (arrays: one compilation
    for any reference states of the same shapes). Region k is {V_k(z) < level_k} with
    z the deviation from `centre[k]` in quotient coordinates; an unused one has level 0
    (V < 0 nowhere)."""

    centre: Float[Array, "region state"]  # a fixed point x*, or a point of an orbit
    metric: Float[Array, "region q q"]  # P_k, of the Lyapunov function V(z) = z' P z
    level: Float[Array, " region"]  # region k is V_k < level_k
    features: Features  # leading axis region: the features its trials are given
    energy: Energy | None = None  # a swing network's energy region, where it has one


def kept(lay: Layout) -> np.ndarray:
    """The coordinates `quotient` keeps: all but each shift group's first member
    (which carries the group's drift, a neutral direction of every fixed point)."""
    firsts = {g[0] for g in lay.shifts if len(g) > 1}
    return np.array([i for i in range(lay.dim) if i not in firsts], dtype=int)


def quotient(lay: Layout, d):
    """Deviations `d` (..., state) from x* in quotient coordinates (..., q): angles
    wrapped, each shift group's members as differences from the member before
    (`symmetry.chained`), its first member left out (numpy or traced arrays alike)."""
    z = lay.wrap(symmetry.chained(lay, lay.wrap(d), axis=-1))
    return z[..., kept(lay)]


def basis(lay: Layout) -> np.ndarray:
    """C (q, state): `quotient` as a matrix, for deviations small enough not to wrap."""
    return symmetry.chained(lay, np.eye(lay.dim), axis=0)[kept(lay)]


def inside(lay: Layout, cap: Capture, y) -> tuple[Bool[Array, " lane"], Int[Array, " lane"]]:
    """(in some region, the first region it is in, or 0) for the lanes' states `y`
    (lane, state). The energy region counts as region 0 (it is a fixed point's)."""
    into = jnp.zeros(y.shape[:1], bool)
    which = jnp.zeros(y.shape[:1], jnp.int32)
    for k in range(cap.centre.shape[0]):  # K is small: one quadratic form each
        z = quotient(lay, y - cap.centre[k][None])
        here = (jnp.einsum("li,ij,lj->l", z, cap.metric[k], z) < cap.level[k]) & ~into
        which, into = jnp.where(here, k, which), into | here
    return (into, which) if cap.energy is None else (into | in_energy(cap.energy, y), which)


def in_energy(e: Energy, y) -> Bool[Array, " lane"]:
    """Which lanes' states `y` (lane, state) are in the energy region `e`."""
    phase = y[:, e.phase]
    d = phase[:, e.src] - phase[:, e.dst]
    d = d - 2 * jnp.pi * jnp.round(d / (2 * jnp.pi))  # wrapped into [-pi, pi]
    w = y[:, e.speed]
    energy = 0.5 * jnp.sum(e.inertia[None] * w**2, axis=1)
    energy = energy - jnp.sum(e.drive[None] * d + e.weight[None] * jnp.cos(d), axis=1)
    near = jnp.all(jnp.abs(d) < e.gamma, axis=1)
    unwound = jnp.all(jnp.abs(d @ e.cycles.T) < jnp.pi, axis=1)  # winding 0 on every cycle
    return near & unwound & (energy < e.level)
