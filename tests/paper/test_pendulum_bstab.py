"""bSTAB's published case through a user-style autonomous model."""

import jax.numpy as jnp
import numpy as np

import basinjax as bj
from basinjax.models.pendulum import PAPER_RANGES

from ..helpers import binomial_halfwidth

N = 3000


def test_user_defined_autonomous_pendulum_matches_bstab():
    def vf(t, y, args):  # as a user would write it, without the built-in
        theta, omega = y
        return jnp.stack([omega, -0.1 * omega + 0.5 - jnp.sin(theta)])

    model = bj.ODEModel(vf, ("theta", "omega"), angles=("theta",))
    res = bj.basin_stability(model, PAPER_RANGES, N, seed=3, progress=False)
    found = [
        a
        for a, k in zip(res.attractor.values, res.kind.values, strict=True)
        if k not in ("unresolved", "diverged")
    ]
    kinds = sorted(str(res.kind.sel(attractor=a).values) for a in found)
    assert kinds == ["fixed_point", "rotation"]
    fp = next(a for a in found if res.kind.sel(attractor=a) == "fixed_point")
    p = float(res.probability.sel(attractor=fp))
    assert abs(p - 0.152) < binomial_halfwidth(0.152, N), p
    # The fixed point is theta = asin(0.5), omega = 0.
    np.testing.assert_allclose(
        res.representative.sel(attractor=fp).values, [np.arcsin(0.5), 0.0], atol=1e-3
    )
    assert float(res.probability.sel(attractor="unresolved")) == 0.0
    # Generated names for a model without templates.
    assert set(found) == {"FP", "R+"}
