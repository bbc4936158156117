"""Test systems with known irregular attractors (chaos, tori) and known stability."""

import math

import jax.numpy as jnp

import basinjax as bj


def ueda() -> bj.ODEModel:
    """Ueda's oscillator x'' + 0.05 x' + x^3 = 7.5 cos t: one chaotic attractor."""

    def f(t, y, a):
        x, v = y
        return jnp.stack([v, -a["k"] * v - x**3 + a["B"] * jnp.cos(t)])

    return bj.ODEModel(f, ("x", "v"), args={"k": 0.05, "B": 7.5}, period=2 * math.pi, name="ueda")


UEDA_RANGES = {"x": (-4.0, 4.0), "v": (-4.0, 4.0)}


def lorenz(r: float = 24.5, dt: float = 0.01) -> bj.ODEModel:
    """Lorenz (sigma 10, b 8/3). At r = 24.5 a chaotic attractor coexists with C+-."""

    def f(t, u, a):
        x, y, z = u
        return jnp.stack([a["s"] * (y - x), x * (a["r"] - z) - y, x * y - a["b"] * z])

    settings = bj.Settings(dt=dt, sample_dt=0.5)
    return bj.ODEModel(
        f, ("x", "y", "z"), args={"s": 10.0, "r": r, "b": 8 / 3}, name="lorenz", settings=settings
    )


LORENZ_RANGES = {"x": (-20.0, 20.0), "y": (-20.0, 20.0), "z": (0.0, 40.0)}


def lorenz_jacobian(u, s=10.0, r=24.5, b=8 / 3):
    x, y, z = u
    return [[-s, s, 0.0], [r - z, -1.0, -x], [y, x, -b]]


def forced_torus(omega: float = 2.5) -> bj.ODEModel:
    """A van der Pol oscillator (mu = 1, its own period ~6.663) beside an uncoupled,
    damped linear oscillator forced at `omega`. Sampled once a forcing period, the
    attractor is the product of the van der Pol limit cycle and one point: a closed
    invariant curve on which the samples rotate by 2 pi T_f / T_vdp, an irrational
    share of a turn for omega = 2.5 (0.377). Its largest Lyapunov exponent is 0."""

    def f(t, y, a):
        x, v, q, p = y
        vdp = a["mu"] * (1 - x**2) * v - x
        lin = -0.5 * p - q + jnp.cos(a["w"] * t)
        return jnp.stack([v, vdp, p, lin])

    return bj.ODEModel(
        f, ("x", "v", "q", "p"), args={"mu": 1.0, "w": omega}, period=2 * math.pi / omega,
        name="forced torus",
    )  # fmt: skip


TORUS_RANGES = {"x": (-3.0, 3.0), "v": (-3.0, 3.0), "q": (-1.0, 1.0), "p": (-1.0, 1.0)}


def ueda_two_wells() -> bj.ODEModel:
    """Ueda's oscillator driving a bistable s' = s (1 - s^2 + 0.2 x): symmetric under
    s -> -s, which maps one chaotic attractor (s > 0) onto its mirror image (s < 0).
    s = 0 is invariant, so the attractor a trial reaches is sign(s0): known exactly."""

    def f(t, y, a):
        x, v, s = y
        return jnp.stack([v, -0.05 * v - x**3 + 7.5 * jnp.cos(t), s * (1 - s**2 + 0.2 * x)])

    return bj.ODEModel(f, ("x", "v", "s"), period=2 * math.pi, name="ueda_two_wells")


UEDA_TWO_WELLS_RANGES = {"x": (-4.0, 4.0), "v": (-4.0, 4.0), "s": (-1.5, 1.5)}
