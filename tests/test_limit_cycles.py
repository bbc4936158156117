"""An autonomous limit cycle settles at the default step (issue #22, found on van der
Pol): its extremes are located between the steps, so two halves of the window agree.

Truth: van der Pol at mu = 1 has one attractor, a limit cycle of period 6.6632868593
and amplitude max x = 2.0086198 (published to these digits, e.g. Grimshaw, Nonlinear
Ordinary Differential Equations, table 7.1; checked here with scipy at rtol 1e-12).
"""

import jax.numpy as jnp
import numpy as np
from scipy.integrate import solve_ivp

import basinjax as bj

PERIOD, AMPLITUDE = 6.6632868593, 2.0086198


def _vdp(t, y, a):
    return jnp.stack([y[1], (1 - y[0] ** 2) * y[1] - y[0]])


def test_the_published_limit_cycle_is_right():
    """The truth itself, by scipy: the maximum of x over an orbit after the transient."""
    f = lambda t, y: [y[1], (1 - y[0] ** 2) * y[1] - y[0]]  # noqa: E731
    sol = solve_ivp(f, (0, 200), [0.5, 0.0], rtol=1e-12, atol=1e-12, dense_output=True)
    t = np.linspace(200 - 2 * PERIOD, 200, 200_001)
    assert abs(sol.sol(t)[0].max() - AMPLITUDE) < 1e-6


def test_van_der_pol_is_one_limit_cycle_at_the_default_step():
    n = 300
    res = bj.basin_stability(bj.ODEModel(_vdp, ("x", "v")), {"x": (-3, 3), "v": (-3, 3)}, n,
                             progress=False)  # fmt: skip
    assert list(res.attractor.values) == ["LC", "unresolved", "diverged"]
    assert int(res["count"].sel(attractor="LC")) == n  # every trial, none unresolved
    lc = res.sel(attractor="LC")
    assert lc.kind.item() == "limit_cycle" and lc.stable.item() == 1.0
    assert abs(lc.orbit_max.sel(state="x").item() - AMPLITUDE) < 1e-4
    assert abs(lc.orbit_min.sel(state="x").item() + AMPLITUDE) < 1e-4
    assert abs(lc.period_time.item() - PERIOD) < 1e-6


def _vdp_scaled(t, y, a):
    x, v = y[0] / 300.0, y[1] / 300.0
    return 300.0 * jnp.stack([v, (1 - x**2) * v - x])


def test_a_large_limit_cycle_settles_in_float32():
    """Issue 22.2: the settle tolerance follows the dtype's precision. Van der Pol scaled
    by 300 (amplitude 602.6): float32's spacing there, 6.1e-5, is above `settle_tol`;
    measured 8 of 100 trials settled before, all 100 now (`defaults.SETTLE_ULPS`)."""
    res = bj.basin_stability(bj.ODEModel(_vdp_scaled, ("x", "v")),
                             {"x": (-900, 900), "v": (-900, 900)}, 100, dtype="float32",
                             linear_stability=False, progress=False)  # fmt: skip
    assert list(res.attractor.values) == ["LC", "unresolved", "diverged"]
    assert int(res["count"].sel(attractor="LC")) == 100
    hi = res.orbit_max.sel(attractor="LC", state="x").item()
    assert abs(hi - 300 * AMPLITUDE) < 300 * 1e-4
