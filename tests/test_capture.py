"""Capture (`_linear/capture.py`, `_engine/capture.py`): trials inside a verified
region around a stable fixed point are settled on it.

Truths: the analytic basin of x' = -x + x^3 (|x| < 1) and of wells at the integers
(|x_i| < 1/2); a scipy brute-force reference of a grid's single-node basin stability
(`test_network.py`, which runs with capture on, the default); and the run without
capture, trial by trial: the same attractor for every trial, never more blocks.
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import basinjax as bj
from basinjax._linear.capture import region

from .test_network import FAST, POWER, K, _adjacency


def _cubic(t, y, args):
    return -y + y**3  # x* = 0 stable, its basin |x| < 1 (saddles at +-1)


def _radius(about: dict, P: float) -> float:
    """The verified region {P x^2 < level} of a one-dimensional model: its radius."""
    return math.sqrt(about["capture_verified_level"] / P)


def test_the_verified_region_lies_in_the_analytic_basin_and_is_not_needlessly_small():
    model = bj.ODEModel(_cubic, ("x",))
    cap, about = region(model, bj.Settings(), np.zeros(1))
    assert about["capture"] == "on"
    P = float(cap.metric[0, 0, 0])
    assert P == pytest.approx(0.5)  # A = -1: -2 P = -1
    # dV/dt = x^2 (x^2 - 1) < 0 exactly for |x| < 1; levels halve (radii by sqrt 2),
    # so the first one verified has its radius in [1 / sqrt 2, 1).
    assert 1 / math.sqrt(2) <= _radius(about, P) < 1
    assert cap.level[0] == pytest.approx(
        about["capture_verified_level"] / bj.defaults.CAPTURE_MARGIN
    )
    assert about["capture_decay"] == pytest.approx(1.0)
    # Wells at the integers, 5 uncoupled nodes: each basin |x_i| < 1/2, a box; the
    # region is a ball (P = I / 2), inside the box only if its radius is below 1/2.
    wells = bj.ODEModel(lambda t, y, a: -jnp.sin(2 * jnp.pi * y) / (2 * jnp.pi),
                        tuple(f"x{i}" for i in range(5)))  # fmt: skip
    cap, about = region(wells, bj.Settings(), np.zeros(5))
    np.testing.assert_allclose(cap.metric[0], np.eye(5) / 2, atol=1e-12)
    assert 0.5 / math.sqrt(2) <= _radius(about, 0.5) < 0.5


def test_no_region_where_the_state_is_not_a_stable_fixed_point():
    cases = [
        (bj.ODEModel(lambda t, y, a: y - y**3, ("x",)), [0.0], "not linearly stable"),
        (bj.ODEModel(_cubic, ("x",)), [0.5], "not at rest"),
        (bj.ODEModel(lambda t, y, a: jnp.stack([y[1], -y[0]]), ("x", "v")), [0.0, 0.0],
         "not linearly stable"),  # a centre: neutral, not attracting
    ]  # fmt: skip
    wells = bj.ODEModel(_cubic, ("x",), features=lambda y, args: y)
    cases.append((wells, [0.0], "its own `features`"))
    for model, state, why in cases:
        cap, about = region(model, bj.Settings(), np.asarray(state))
        assert cap is None and why in about["capture"], about


def test_single_node_with_capture_reaches_the_same_attractors_in_fewer_blocks():
    """Trial by trial against the same run without capture: the same attractor for
    every trial (named the same), and never more blocks; trials that return to the
    synchronous state are captured and finish sooner."""
    model = bj.models.network(_adjacency(), power=POWER, coupling=K)
    sync = bj.models.synchronous_state(model)
    ranges = {"phi": (-math.pi, math.pi), "w": (-15.0, 15.0)}
    kw = dict(seed=4, progress=False, nodes=[0, 4], **FAST)
    on = bj.single_node_basin_stability(model, sync, ranges, 48, **kw)
    off = bj.single_node_basin_stability(model, sync, ranges, 48, capture=False, **kw)
    assert on.attrs["capture"] == "on" and off.attrs["capture"] == "off"
    name = lambda r: np.asarray(r.attractor.values)[r.label.values]  # noqa: E731
    np.testing.assert_array_equal(name(on), name(off))
    np.testing.assert_array_equal(on.basin_stability, off.basin_stability)
    assert (on.blocks.values <= off.blocks.values).all()
    back = name(on) == on.attrs["synchronous"]
    assert 0 < on.attrs["captured"] <= back.sum() and off.attrs["captured"] == 0
    assert on.blocks.values[back].mean() < 0.5 * off.blocks.values[back].mean()
    np.testing.assert_array_equal(on.blocks.values[~back], off.blocks.values[~back])


def _torqued(t, y, args):
    return jnp.stack([y[1], 0.5 - 0.3 * y[1] - jnp.sin(y[0])])  # rest or running


def test_an_angle_with_no_symmetry_and_a_region_too_large_is_caught_trial_by_trial(monkeypatch):
    """A pendulum with torque 0.5 and damping 0.3 rests at asin(0.5) or runs: an angle
    with no shift symmetry (wrapped, not quotiented). With capture every trial does
    what it does without; a region 10^6 times the verified level (the margin undone)
    swallows running trials, which the same comparison shows."""
    model = bj.ODEModel(_torqued, ("theta", "w"), angles=("theta",))
    rest = np.array([math.asin(0.5), 0.0])
    box = [{"theta": (-math.pi, math.pi), "w": (-4.0, 4.0)}]
    kw = dict(seed=1, progress=False, **FAST)
    name = lambda r: np.asarray(r.attractor.values)[r.label.values]  # noqa: E731
    off = bj.single_node_basin_stability(model, rest, box, 96, capture=False, **kw)
    on = bj.single_node_basin_stability(model, rest, box, 96, **kw)
    assert on.attrs["capture"] == "on" and on.attrs["captured"] > 0
    runs = name(off) != off.attrs["synchronous"]
    assert 0.1 < runs.mean() < 0.9  # both attractors are reached
    np.testing.assert_array_equal(name(on), name(off))
    assert (on.blocks.values <= off.blocks.values).all()
    monkeypatch.setattr(bj.defaults, "CAPTURE_MARGIN", 1e-6)
    wide = bj.single_node_basin_stability(model, rest, box, 96, **kw)
    assert (name(wide) != name(off)).any()


def test_the_capture_argument_is_checked():
    model = bj.ODEModel(_cubic, ("x",))
    with pytest.raises(TypeError, match="`capture` must be True or False"):
        bj.single_node_basin_stability(model, [0.0], {"x": (-0.5, 0.5)}, 4, capture="yes")
