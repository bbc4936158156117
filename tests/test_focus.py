"""A slowly damped focus is a fixed point, not a limit cycle, at coarse tolerances
(issue #22.2), and a true limit cycle around a stable focus stays one.

Truths: the double well x'' = -0.1 x' + x - x^3 has two stable foci at x = +-1 and no
periodic orbit (its energy decreases); in the Hopf normal form below, r' = r g(r^2)
with g(s) = -0.1 + 1.2 s - s^2, a trial rests at the origin exactly when r0^2 < s_u
(the unstable circle) and otherwise reaches the stable circle r^2 = s_s.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import basinjax as bj

COARSE = {"settle_tol": 1e-3, "period_tol": 1e-3, "progress": False}
BOX = (-2.0, 2.0)


def _well(t, y, a):
    return jnp.stack([y[1], -0.1 * y[1] + y[0] - y[0] ** 3])


def _hopf(t, y, a):
    r2 = y[0] ** 2 + y[1] ** 2
    g = -0.1 + 1.2 * r2 - r2**2
    return jnp.stack([g * y[0] - y[1], g * y[1] + y[0]])


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_a_slow_focus_is_a_fixed_point_at_the_coarse_tolerances(dtype):
    n = 300
    res = bj.basin_stability(bj.ODEModel(_well, ("x", "v")), {"x": BOX, "v": BOX}, n,
                             dtype=dtype, **COARSE)  # fmt: skip
    found = res.sel(attractor=[a for a in res.attractor.values if res["count"].sel(attractor=a)])
    assert list(found.kind.values) == ["fixed_point", "fixed_point"]
    assert (found.stable.values == 1).all()
    assert all("spiralling into a stable focus" in k for k in found.kind_note.values)
    x = np.sort(found.representative.sel(state="x").values)
    np.testing.assert_allclose(x, [-1, 1], atol=1e-3)  # within rest_tol of the foci
    p = float(found.probability[0])  # the well is symmetric: one half each
    assert abs(p - 0.5) < 3 * np.sqrt(0.25 / n)


def test_a_limit_cycle_around_a_stable_focus_keeps_its_kind():
    res = bj.basin_stability(bj.ODEModel(_hopf, ("x", "y")), {"x": BOX, "y": BOX}, 400,
                             **COARSE)  # fmt: skip
    assert dict(zip(res.attractor.values[:2], res.kind.values[:2], strict=True)) == {
        "FP": "fixed_point", "LC": "limit_cycle"
    }  # fmt: skip
    s_u = (1.2 - np.sqrt(1.2**2 - 0.4)) / 2
    r2 = res.x.values**2 + res.y.values**2
    label = res.attractor.values[res.label.values]
    clear = np.abs(r2 - s_u) > 1e-3  # not on the unstable circle itself
    np.testing.assert_array_equal(label[clear], np.where(r2[clear] < s_u, "FP", "LC"))
    s_s = (1.2 + np.sqrt(1.2**2 - 0.4)) / 2
    hi = res.orbit_max.sel(attractor="LC", state="x").item()
    assert abs(hi - np.sqrt(s_s)) < 1e-2
