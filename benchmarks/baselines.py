"""Baselines for the benchmarks (never imported by the library): what a user would
otherwise write. A scalar numba RK4 kernel, parallel over all cores, is the
compiled-code speed reference; scipy's solve_ivp per trajectory is the usual script.

Both integrate Case 1 of Brzeski et al. (2018) for a fixed 200 forcing periods at
100 RK4 steps a period (numba) or RK45 at rtol 1e-6 (scipy), then call a trial
solution I when the pendulum's swing over the last 10 periods is below 0.05 rad.
"""

import math

import numpy as np

P = dict(f=0.5, omega=1.1, a=0.0909091, b=6.4, c=0.301511, d=3.37219, h=0.0129556)
PERIODS, SPP, LAST = 200, 100, 10


def initial_conditions(n: int, seed: int = 0) -> np.ndarray:
    """Uniform draws in the paper's ranges (x, phi, xdot, phidot)."""
    lo, hi = np.array([-2, -np.pi, -2, -4.0]), np.array([2, np.pi, 2, 4.0])
    return lo + np.random.default_rng(seed).uniform(size=(n, 4)) * (hi - lo)


def _rhs(t, y, f, om, a, b, c, d, h):
    x, p, xd, pd = y[0], y[1], y[2], y[3]
    s, co = math.sin(p), math.cos(p)
    r1 = f * math.cos(om * t) + a * pd * pd * co - x - b * x**3 - c * xd
    r2 = -d * s - h * pd
    det = 1.0 - a * s * s
    return xd, pd, (r1 + a * s * r2) / det, (r2 + s * r1) / det


def numba_kernel():
    import numba

    rhs = numba.njit(inline="always")(_rhs)

    @numba.njit(parallel=True, fastmath=False)
    def run(y0, f, om, a, b, c, d, h, periods, spp, last):
        n = y0.shape[0]
        swing = np.empty(n)
        T = 2 * math.pi / om
        dt = T / spp
        for i in numba.prange(n):
            x, p, xd, pd = y0[i, 0], y0[i, 1], y0[i, 2], y0[i, 3]
            lo, hi = 1e300, -1e300
            for k in range(periods):
                for j in range(spp):
                    t = k * T + j * dt
                    k1 = rhs(t, (x, p, xd, pd), f, om, a, b, c, d, h)
                    y2 = (
                        x + dt / 2 * k1[0],
                        p + dt / 2 * k1[1],
                        xd + dt / 2 * k1[2],
                        pd + dt / 2 * k1[3],
                    )
                    k2 = rhs(t + dt / 2, y2, f, om, a, b, c, d, h)
                    y3 = (
                        x + dt / 2 * k2[0],
                        p + dt / 2 * k2[1],
                        xd + dt / 2 * k2[2],
                        pd + dt / 2 * k2[3],
                    )
                    k3 = rhs(t + dt / 2, y3, f, om, a, b, c, d, h)
                    y4 = (x + dt * k3[0], p + dt * k3[1], xd + dt * k3[2], pd + dt * k3[3])
                    k4 = rhs(t + dt, y4, f, om, a, b, c, d, h)
                    x += dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
                    p += dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
                    xd += dt / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
                    pd += dt / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
                    if k >= periods - last:
                        lo, hi = min(lo, p), max(hi, p)
            swing[i] = hi - lo
        return swing

    def solve(y0):
        return run(y0, *P.values(), PERIODS, SPP, LAST)

    return solve


def scipy_solve(y0):
    from scipy.integrate import solve_ivp

    T = 2 * math.pi / P["omega"]
    swing = np.empty(len(y0))
    t_last = np.linspace((PERIODS - LAST) * T, PERIODS * T, LAST * 50)
    for i, y in enumerate(y0):
        sol = solve_ivp(
            lambda t, y: _rhs(t, y, *P.values()),
            (0, PERIODS * T),
            y,
            rtol=1e-6,
            atol=1e-9,
            t_eval=t_last,
        )
        swing[i] = np.ptp(sol.y[1])
    return swing
