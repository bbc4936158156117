"""Property-based tests: any input gives a correct result or a clear error, and every
trial ends with exactly one label."""

import math

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import basinjax as bj

FAST = {
    "diagnose": False,  # trials are cut short on purpose
    "min_blocks": 24,
    "max_blocks": 40,
    "window": 16,
    "max_period": 8,
    "sample_dt": 1.0,
    "dt": 0.1,
}
PROFILE = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _minus(t, y, a):
    return -y


def _decay():  # one function for every example: they share compilations
    return bj.ODEModel(_minus, ("q",), name="decay")


@PROFILE
@given(
    n=st.integers(1, 60),
    seed=st.integers(0, 2**32 - 1),
    low=st.floats(-50, 50),
    width=st.floats(1e-3, 50),
    chunk=st.sampled_from([1, 3, 16, 64]),
    lanes=st.sampled_from([1, 2, 8]),
)
def test_every_trial_gets_one_label_and_the_right_one(n, seed, low, width, chunk, lanes):
    res = bj.basin_stability(
        _decay(),
        {"q": (low, low + width)},
        n,
        seed=seed,
        progress=False,
        chunk_size=chunk,
        lanes=lanes,
        **FAST,
    )
    assert int(res["count"].sum()) == n == res.sizes["trial"]
    assert math.isclose(float(res.probability.sum()), 1.0, abs_tol=1e-12)
    assert np.all((res.q >= low) & (res.q <= low + width))
    # q' = -q decays to the fixed point 0 from anywhere: every trial settles there.
    assert float(res.probability.sel(attractor="FP")) == 1.0


def _nan_above(t, y, a):  # the threshold a parameter: examples share compilations
    return jnp.where(y > a["threshold"], jnp.nan, -y)


@PROFILE
@given(
    n=st.integers(1, 40),
    threshold=st.one_of(st.floats(0, 1), st.floats(-1, -1e-3)),  # crossing time <= ln(1e3)
    seed=st.integers(0, 1000),
)
def test_nan_region_is_diverged_exactly(n, threshold, seed):
    model = bj.ODEModel(_nan_above, ("q",), args={"threshold": np.asarray(threshold)})
    res = bj.basin_stability(model, {"q": (-1, 1)}, n, seed=seed, progress=False, **FAST)
    names = list(res.attractor.values)
    diverged = res.label.values == names.index("diverged")
    # q' = -q moves every trial towards 0: it meets the NaN region q > threshold when it
    # starts there, or, for a negative threshold, on its way up to 0.
    expected = (res.q.values > threshold) | (threshold < 0)
    np.testing.assert_array_equal(diverged, expected)
    assert int(res["count"].sum()) == n


junk = st.one_of(
    st.none(),
    st.text(max_size=3),
    st.floats(allow_nan=True, allow_infinity=True),
    st.tuples(
        st.floats(allow_nan=True, allow_infinity=True),
        st.floats(allow_nan=True, allow_infinity=True),
    ),
    st.lists(st.integers(), max_size=3),
)


@PROFILE
@given(value=junk, n=st.one_of(st.integers(-5, 3), st.floats(-1, 3), st.none()))
def test_bad_ranges_and_n_raise_named_errors(value, n):
    try:
        res = bj.basin_stability(_decay(), {"q": value}, n, progress=False, **FAST)
    except (TypeError, ValueError) as e:
        assert "`ranges" in str(e) or "`n`" in str(e), e
    else:  # accepted: then it must have been a valid range and n
        assert isinstance(n, int) and n >= 1 and int(res["count"].sum()) == n


@pytest.mark.parametrize(
    "vf, error, match",
    [
        (lambda t, y, a: jnp.stack([y[0], y[0]]), ValueError, r"shape \(1,\)"),
        (lambda t, y, a: jnp.ones((1,), jnp.int32), TypeError, "must return floats"),
        (lambda t, y, a: 3.0, ValueError, "shape"),
        (lambda t, y, a: y @ jnp.ones((3, 3)), ValueError, "failed when called"),
    ],
)
def test_bad_vector_fields_raise_before_tracing(vf, error, match):
    with pytest.raises(error, match=match):
        bj.basin_stability(bj.ODEModel(vf, ("q",)), {"q": (-1, 1)}, 5, progress=False)


def _above_c(y, a):
    return y[0] > a["c"]


@PROFILE
@given(c=st.floats(-0.9, 0.9), n=st.integers(1, 30), seed=st.integers(0, 1000))
def test_constraints_are_honoured_and_reported(c, n, seed):
    # c is a parameter, not a closure: every example shares one compilation.
    model = bj.ODEModel(_minus, ("q",), args={"c": np.asarray(c)}, constraint=_above_c)
    res = bj.basin_stability(model, {"q": (-1, 1)}, n, seed=seed, progress=False, **FAST)
    assert np.all(res.q.values > c) and int(res["count"].sum()) == n
    # The admissible share of [-1, 1] is (1 - c) / 2; 16,384 draws estimate it.
    share = (1 - c) / 2
    assert (
        abs(res.attrs["admissible_fraction"] - share)
        < 5 * share * math.sqrt((1 - share) / 16384) + 1e-3
    )
    assert "constraint" in res.attrs


def test_unsatisfiable_constraint_is_a_clear_error():
    model = bj.ODEModel(lambda t, y, a: -y, ("q",), constraint=lambda y, a: y[0] > 2.0)
    with pytest.raises(ValueError, match="admit \\(almost\\) no initial condition"):
        bj.basin_stability(model, {"q": (-1, 1)}, 5, progress=False)


INTEGER_SETTINGS = ("steps_per_period", "window", "max_period", "min_blocks", "max_blocks",
                    "judge_every", "lanes", "chunk_size", "max_attractors", "observe_blocks",
                    "observe_batches", "lyapunov_blocks", "orbit_blocks")  # fmt: skip


@PROFILE
@given(
    name=st.sampled_from(INTEGER_SETTINGS),
    value=st.one_of(st.integers(max_value=0), st.integers(min_value=2**31, max_value=2**70)),
)
def test_integer_settings_outside_int32_are_refused_by_name(name, value):
    """Issue 22.4: no integer setting wraps in the engine's int32 counters."""
    with pytest.raises(ValueError, match=f"`{name}`"):
        bj.Settings(**{name: value})


def _bistable(t, y, a):
    return y - y**3


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.sampled_from([8, 40]),
    seed=st.integers(0, 2**32 - 1),
    low=st.floats(-2, -0.1),
    high=st.floats(0.1, 2),
)
def test_float32_draws_the_float64_initial_conditions_and_agrees(n, seed, low, high):
    """Issue 22.1-2: the same seed gives float64's initial conditions rounded to float32,
    and on x' = x - x^3 (x -> sign(x0)) the same label for every trial."""
    model = bj.ODEModel(_bistable, ("x",))
    runs = [bj.basin_stability(model, {"x": (low, high)}, n, seed=seed, dtype=d, progress=False,
                               linear_stability=False, **FAST)
            for d in ("float64", "float32")]  # fmt: skip
    r64, r32 = runs
    np.testing.assert_array_equal(r32.x.values, r64.x.values.astype(np.float32))
    clear = np.abs(r64.x.values) > 1e-6  # not on the repeller at 0
    to = [r.representative.sel(state="x").values[r.label.values] for r in runs]
    np.testing.assert_array_equal(np.sign(to[0][clear]), np.sign(r64.x.values[clear]))
    np.testing.assert_array_equal(np.sign(to[1][clear]), np.sign(to[0][clear]))
