"""Test systems with known irregular attractors (chaos, tori) and known stability."""

import math

import jax
import jax.numpy as jnp
import numpy as np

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


# --- maps with published basin structure (issue 14): labels from points, no ODE ---------

CUBE_ROOTS = np.exp(2j * np.pi * np.arange(3) / 3)


@jax.jit
def _newton_steps(z):
    return jax.lax.fori_loop(0, 80, lambda i, z: z - (z**3 - 1) / (3 * z**2), z)


def newton_cubic(points):
    """Newton's method for z^3 = 1 from (Re z, Im z): the root reached, -1 if none.
    Its three basins share one boundary, the Julia set (Wada), of box-counting
    dimension 1.42, so alpha = 0.58 (e.g. Attractors.jl's published example)."""
    with jax.enable_x64(True):
        z = np.asarray(_newton_steps(jnp.asarray(points[:, 0] + 1j * points[:, 1])))
    dist = np.abs(z[:, None] - CUBE_ROOTS[None])
    with np.errstate(invalid="ignore"):
        return np.where(np.nanmin(dist, axis=1) < 1e-6, np.nanargmin(dist, axis=1), -1)


def nearest_cube_root(points):
    """The cube root of 1 nearest (Re z, Im z): three basins with straight boundaries
    meeting at one junction (smooth, alpha = 1, not Wada)."""
    return np.argmin(np.abs((points[:, 0] + 1j * points[:, 1])[:, None] - CUBE_ROOTS), axis=1)


@jax.jit
def _grebogi_steps(u):
    def step(i, u):
        th, x = u  # x_{n+1} = -J0 cos(theta_n), from the old angle
        new = th + 1.32 * jnp.sin(2 * th) - 0.9 * jnp.sin(4 * th) - x * jnp.sin(th)
        return jnp.stack([jnp.mod(new, 2 * jnp.pi), -0.3 * jnp.cos(th)])

    return jax.lax.fori_loop(0, 400, step, u)


def grebogi_map(points):
    """The map of Grebogi, McDonald, Ott, Yorke (1983), Phys. Lett. A 99, 415, at
    a = 1.32, b = 0.9, J0 = 0.3, from (theta, x): fixed point (0, -0.3) -> 0, (pi, 0.3)
    -> 1, else -1. The paper measures alpha ~ 0.2 (D ~ 1.8)."""
    with jax.enable_x64(True):
        th = np.asarray(_grebogi_steps(jnp.asarray(points.T)))[0]
    return np.where(np.cos(th) > 1 - 1e-6, 0, np.where(np.cos(th) < -1 + 1e-6, 1, -1))


def label_grid(labeller, low, high, points):
    """Labels of a regular grid, points**d, as an int array over the axes."""
    axes = np.meshgrid(
        *[np.linspace(lo, hi, points) for lo, hi in zip(low, high, strict=True)], indexing="ij"
    )
    return labeller(np.stack([a.ravel() for a in axes], axis=1)).reshape(axes[0].shape)
