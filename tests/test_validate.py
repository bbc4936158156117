"""Bad input gets a clear error naming the argument, before anything is traced."""

import math

import jax.numpy as jnp
import pytest

import basinjax as bj
from basinjax.models.duffing import PAPER_RANGES

MODEL = bj.models.duffing_pendulum()


@pytest.mark.parametrize(
    "ranges, error, match",
    [
        (
            {k: v for k, v in PAPER_RANGES.items() if k != "phi"},
            ValueError,
            r"missing \['phi'\]",
        ),
        ({**PAPER_RANGES, "y": (0, 1)}, ValueError, r"unknown coordinate\(s\) \['y'\]"),
        (
            {**PAPER_RANGES, "x": (1.0, -1.0)},
            ValueError,
            r"`ranges\['x'\]` needs low < high",
        ),
        ({**PAPER_RANGES, "x": (1.0, 1.0)}, ValueError, r"low < high"),
        ({**PAPER_RANGES, "x": (0.0, math.inf)}, ValueError, r"must be finite"),
        ({**PAPER_RANGES, "x": math.nan}, ValueError, r"must be finite"),
        (
            {**PAPER_RANGES, "x": "wide"},
            TypeError,
            r"`ranges\['x'\]` must be a \(low, high\)",
        ),
        ([(-1, 1)] * 4, TypeError, r"`ranges` must be a dict"),
        # Lax conversions that used to pass (issue 11.11): a string read as two digits,
        # strings and bools read as numbers, an unordered set, an infinite width.
        ({**PAPER_RANGES, "x": "05"}, TypeError, r"`ranges\['x'\]` must be a \(low, high\)"),
        ({**PAPER_RANGES, "x": ("0", "1")}, TypeError, r"`ranges\['x'\]`"),
        ({**PAPER_RANGES, "x": (False, True)}, TypeError, r"`ranges\['x'\]`"),
        ({**PAPER_RANGES, "x": {3.0, 0.0}}, TypeError, r"`ranges\['x'\]`"),
        ({**PAPER_RANGES, "x": True}, TypeError, r"`ranges\['x'\]`"),
        ({**PAPER_RANGES, "x": (-1e308, 1e308)}, ValueError, r"finite width"),
    ],
)
def test_bad_ranges_are_named(ranges, error, match):
    with pytest.raises(error, match=match):
        bj.basin_stability(MODEL, ranges, 10, progress=False)


@pytest.mark.parametrize(
    "n, error", [(0, ValueError), (-5, ValueError), (2.5, TypeError), (True, TypeError)]
)
def test_bad_n(n, error):
    with pytest.raises(error, match="`n`"):
        bj.basin_stability(MODEL, PAPER_RANGES, n, progress=False)


def test_bad_seed_and_model():
    with pytest.raises(ValueError, match="`seed`"):
        bj.basin_stability(MODEL, PAPER_RANGES, 10, seed=-1, progress=False)
    with pytest.raises(TypeError, match="`model` must be a basinjax.ODEModel"):
        bj.basin_stability(lambda t, y, a: y, PAPER_RANGES, 10, progress=False)


def test_unknown_or_bad_setting():
    with pytest.raises(TypeError, match="unknown setting"):
        bj.basin_stability(MODEL, PAPER_RANGES, 10, progress=False, steps=10)
    with pytest.raises(ValueError, match="`window`"):
        bj.basin_stability(MODEL, PAPER_RANGES, 10, progress=False, window=4)
    with pytest.raises(ValueError, match="`settle_tol`"):
        bj.Settings(settle_tol=-1.0)
    with pytest.raises(ValueError, match="`dtype`"):
        bj.Settings(dtype="float16")


def test_vector_field_wrong_shape():
    model = bj.ODEModel(lambda t, y, a: y[:1], ("q", "p"))
    with pytest.raises(ValueError, match=r"must return an array of shape \(2,\)"):
        bj.basin_stability(model, {"q": (-1, 1), "p": (-1, 1)}, 10, progress=False)


def test_vector_field_wrong_dtype_and_failure():
    model = bj.ODEModel(lambda t, y, a: y > 0, ("q", "p"))
    with pytest.raises(TypeError, match="must return floats"):
        bj.basin_stability(model, {"q": (-1, 1), "p": (-1, 1)}, 10, progress=False)
    broken = bj.ODEModel(lambda t, y, a: y @ jnp.ones((3, 3)), ("q", "p"))
    with pytest.raises(ValueError, match="`vector_field` of ODEModel failed"):
        bj.basin_stability(broken, {"q": (-1, 1), "p": (-1, 1)}, 10, progress=False)


def test_model_construction_errors():
    with pytest.raises(ValueError, match="`angles`"):
        bj.ODEModel(lambda t, y, a: y, ("q", "p"), angles=("r",))
    with pytest.raises(ValueError, match="`names` must be unique"):
        bj.ODEModel(lambda t, y, a: y, ("q", "q"))
    with pytest.raises(ValueError, match="`period`"):
        bj.ODEModel(lambda t, y, a: y, ("q", "p"), period=0.0)
    with pytest.raises(TypeError, match="`vector_field` must be callable"):
        bj.ODEModel(3, ("q", "p"))
    with pytest.raises(ValueError, match="`omega`"):
        bj.models.duffing_pendulum(omega=-1.0)


def test_event_surfaces_are_checked_when_the_model_is_made():
    f = lambda t, y, a: -y  # noqa: E731
    reset = lambda y, j, a: y  # noqa: E731
    with pytest.raises(ValueError, match="`events` must return a 1-D array"):
        bj.ODEModel(f, ("x", "v"), events=lambda y, a: y[0], reset=reset)
    with pytest.raises(ValueError, match="`events` failed"):
        bj.ODEModel(f, ("x", "v"), events=lambda y, a: y @ jnp.ones(3), reset=reset)
    two = bj.ODEModel(
        f, ("x", "v"), events=lambda y, a: jnp.stack([1 - y[0], 1 + y[0]]), reset=reset
    )
    assert two.n_events == 2 and bj.ODEModel(f, ("x", "v")).n_events == 0


def test_names_none_is_named():
    with pytest.raises(TypeError, match="`names` must be a sequence of str; got None"):
        bj.ODEModel(lambda t, y, a: y, None)


def test_nan_parameters_are_named():
    with pytest.raises(ValueError, match=r"`args\['T'\]` of driven_pendulum must be finite"):
        bj.models.driven_pendulum(T=math.nan)
    with pytest.raises(ValueError, match=r"`args\['T'\]`"):
        bj.models.driven_pendulum().with_args(T=math.inf)
    with pytest.raises(ValueError, match="`values` must be finite"):
        bj.sweep(bj.models.driven_pendulum(), "T", [0.5, math.nan], {"theta": 0, "omega": 0}, 4)
    with pytest.raises(TypeError, match="`values` must hold real numbers"):
        bj.sweep(bj.models.driven_pendulum(), "T", ["0.5"], {"theta": 0, "omega": 0}, 4)


def test_numpy_scalars_and_arrays_are_still_ranges():
    import numpy as np

    ranges = {**PAPER_RANGES, "x": np.array([-1.0, 1.0]), "xdot": np.float64(0.5)}
    res = bj.basin_stability(MODEL, ranges, 4, progress=False, max_blocks=48, diagnose=False)
    assert float(res.x.min()) >= -1 and float(res.xdot.min()) == 0.5


def test_memory_beyond_the_machine_is_refused_naming_n():
    with pytest.raises(ValueError, match=r"`n` = 2,000,000,000 needs about .* GiB"):
        bj.basin_stability(MODEL, PAPER_RANGES, 2 * 10**9, progress=False)
    with pytest.raises(ValueError, match=r"`n` must be an int <= 2,147,483,647"):  # int32
        bj.basin_stability(MODEL, PAPER_RANGES, 10**12, progress=False, keep_trials=False)
