import jax
import numpy as np
import pytest

import basinjax as bj
from basinjax.models.pendulum import PAPER_RANGES

from .helpers import binomial_halfwidth


def test_sweep_over_torque_matches_single_runs_and_keeps_names():
    model = bj.models.driven_pendulum()
    ds = bj.sweep(model, "T", [0.3, 0.5], PAPER_RANGES, 400, seed=2, progress=False)
    assert ds.probability.dims == ("T", "attractor")
    np.testing.assert_allclose(ds.probability.sum("attractor"), 1.0)
    single = bj.basin_stability(
        bj.models.driven_pendulum(T=0.3), PAPER_RANGES, 400, seed=2, progress=False
    )
    np.testing.assert_array_equal(
        ds["count"].sel(T=0.3, attractor=["FP", "LC"]), single["count"].sel(attractor=["FP", "LC"])
    )
    # A weaker torque favours the fixed point: P(FP) falls as T grows, beyond noise.
    p = ds.probability.sel(attractor="FP").values
    assert p[0] - p[1] > 2 * binomial_halfwidth(p[1], 400)
    ax = bj.plot.sweep(ds)
    assert ax.get_xlabel() == "T"


def test_sweep_with_a_factory_and_errors():
    ds = bj.sweep(
        lambda v: bj.models.driven_pendulum(alpha=v),
        "alpha",
        [0.1],
        PAPER_RANGES,
        50,
        progress=False,
    )
    assert float(ds.alpha[0]) == 0.1
    with pytest.raises(ValueError, match="`beta` is not a parameter"):
        bj.sweep(bj.models.driven_pendulum(), "beta", [1.0], PAPER_RANGES, 10)
    with pytest.raises(ValueError, match="`values`"):
        bj.sweep(bj.models.driven_pendulum(), "T", [], PAPER_RANGES, 10)


@pytest.mark.parametrize(
    "factory",
    [
        lambda v: bj.models.church_bell(Tmax=v),
        lambda v: bj.models.driven_pendulum(T=v),
        lambda v: bj.models.duffing_pendulum(f=v, omega=1.1),
    ],
)
def test_models_from_separate_calls_trace_once(factory):
    # Parameters are traced values, everything else static: two models that differ only
    # in a parameter have one tree structure, so a sweep compiles the engine once.
    a, b = factory(0.3), factory(0.4)
    assert jax.tree_util.tree_structure(a) == jax.tree_util.tree_structure(b)
