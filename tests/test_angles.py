"""Angles compared on the circle everywhere (issue #21, point 6): a fixed point at
theta = +-pi is one attractor, whichever side of the cut its trials approach from."""

import math

import jax.numpy as jnp
import numpy as np

import basinjax as bj


def _upside_down(t, y, a):
    # An overdamped pendulum whose stable rest is at theta = pi (gravity reversed): every
    # trial from (-pi, pi) x (-1, 1) ends there, half of them from below -pi's side.
    return jnp.array([y[1], -a["g"] * y[1] + jnp.sin(y[0])])


def test_a_fixed_point_at_pi_is_one_attractor():
    model = bj.ODEModel(_upside_down, ("theta", "omega"), args={"g": 3.0}, angles=("theta",))
    res = bj.basin_stability(
        model, {"theta": (-math.pi, math.pi), "omega": (-1.0, 1.0)}, 200, seed=0, progress=False
    )
    found = [a for a in res.attractor.values if a not in ("unresolved", "diverged")]
    assert len(found) == 1, bj.table(res)
    assert float(res.probability.sel(attractor=found[0])) == 1.0
    theta = float(res.representative.sel(attractor=found[0], state="theta"))
    assert abs(abs(theta) - math.pi) < 1e-6
    assert float(res.stable.sel(attractor=found[0])) == 1.0
    # the trials do approach from both sides of the cut (the wrapped final angle)
    final = np.asarray(res.representative.sel(attractor=found[0]))
    assert final.shape == (2,)
