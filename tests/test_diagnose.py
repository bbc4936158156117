"""A run with many unresolved trials says why and what to change (issue 13).

The model: a stick-slip oscillator (a mass on a belt, friction falling with the
sliding speed, smoothed over 1e-3). Its friction law is stiff where the mass sticks:
at the default dt = 0.02 the RK4 step chatters there and most trials never settle;
at dt = 0.005 they settle on the stick-slip cycle. The independent check is that
following the hint removes the unresolved share.
"""

import jax.numpy as jnp
import pytest

import basinjax as bj

RANGES = {"x": (-2, 2), "v": (-2, 2)}


def belt(t, y, args):
    x, v = y
    rel = args["vb"] - v
    mu = 0.3 + 0.4 * jnp.exp(-jnp.abs(rel) / 0.2)
    return jnp.stack([v, -x - 0.02 * v + mu * jnp.tanh(rel / 1e-3)])


MODEL = bj.ODEModel(belt, ("x", "v"), args={"vb": 0.3}, name="stick_slip")


def test_unresolved_trials_are_explained_and_the_hint_works():
    # max_blocks below observe_after: chatter ends unresolved, not observed as chaos
    with pytest.warns(RuntimeWarning, match=r"too coarse.*pass dt=0\.005") as record:
        res = bj.basin_stability(MODEL, RANGES, 200, max_blocks=400, progress=False)
    assert record[0].filename == __file__  # points at the user's line
    share = float(res.probability.sel(attractor="unresolved"))
    assert share > 0.2  # measured 0.25 (0.3+ before the extremes were interpolated)
    assert "dt=0.005" in res.attrs["hint"] and "dt=0.005" in bj.table(res)
    fixed = bj.basin_stability(MODEL, RANGES, 200, max_blocks=400, dt=0.005, progress=False)
    assert float(fixed.probability.sel(attractor="unresolved")) < 0.05
    assert "hint" not in fixed.attrs


def test_few_failures_say_nothing():
    res = bj.basin_stability(MODEL, RANGES, 100, max_blocks=400, dt=0.005, progress=False)
    assert "hint" not in res.attrs and "note:" not in bj.table(res)


WASHBOARD = bj.ODEModel(lambda t, y, a: -jnp.sin(y), ("x",), name="washboard")


def test_a_full_table_is_reported_as_full_not_as_a_step_too_coarse():
    # x' = -sin x over (-10, 10): five stable fixed points (0, +-2 pi, +-4 pi), a table
    # of three. The trials with no room settled: the step is not to blame, and the
    # size named is checked (a second table of three held the two others).
    with pytest.warns(RuntimeWarning) as record:
        res = bj.basin_stability(
            WASHBOARD, {"x": (-10.0, 10.0)}, 100, seed=1, max_attractors=3, progress=False
        )
    messages = [str(w.message) for w in record]
    assert any("on 2 more attractor(s), so pass max_attractors=6" in m for m in messages)
    assert not any("dt=" in m or "steps_per_period" in m for m in messages)
    hint = res.attrs["hint"]
    assert "full attractor table" in hint and "max_attractors=6" in hint
    assert "dt=" not in hint and "max_blocks=" not in hint and "max_attractors=6" in bj.table(res)
    assert "(7 of 100) settled on attractors" in hint  # all of the unresolved ones settled
    assert int(res["count"].sel(attractor="unresolved")) == 7
    followed = bj.basin_stability(
        WASHBOARD, {"x": (-10.0, 10.0)}, 100, seed=1, max_attractors=6, progress=False
    )
    assert len(followed.attractor) == 5 + 2 and int(followed["count"][-2]) == 0


def test_a_table_too_small_for_doubling_says_so_and_names_no_size():
    # A table of two for five attractors: doubling it would not do, so it is not named.
    with pytest.warns(RuntimeWarning, match="no max_attractors tried holds them"):
        res = bj.basin_stability(
            WASHBOARD, {"x": (-10.0, 10.0)}, 100, seed=1, max_attractors=2, progress=False
        )
    assert "max_attractors=4" not in res.attrs["hint"]


def test_chaos_in_a_planar_flow_is_not_reported_and_the_checked_hint_works():
    """Issue #21: at a coarse step (dt = 0.04) the stick-slip oscillator's chatter looks
    chaotic, which a planar autonomous flow cannot be (Poincare-Bendixson). No chaotic
    attractor is reported; the hint names dt only after a finer step put the probed
    trials on a regular attractor, and following it, the limit cycle holds at least 95%
    of trials. At the default step it does too (ninth session: the extremes are
    interpolated between steps; before, the default step looked chaotic as well)."""
    with pytest.warns(RuntimeWarning, match="impossible"):
        res = bj.basin_stability(MODEL, RANGES, 100, dt=0.04, progress=False)
    assert "chaotic" not in list(res.kind.values)
    assert "dt=0.01" in res.attrs["hint"] and "settle on a regular attractor" in res.attrs["hint"]
    for dt in (0.01, 0.02):
        fixed = bj.basin_stability(MODEL, RANGES, 100, dt=dt, progress=False)
        kinds = dict(zip(fixed.attractor.values, fixed.kind.values, strict=True))
        cycle = [a for a, k in kinds.items() if k == "limit_cycle"]
        assert len(cycle) == 1 and float(fixed.probability.sel(attractor=cycle[0])) >= 0.95
        assert "chaotic" not in kinds.values() and "hint" not in fixed.attrs


def test_when_no_setting_helps_the_hint_says_so_and_names_none():
    # x drifts for ever (x' = 0.01), y decays: nothing settles at any step or budget.
    drift = bj.ODEModel(lambda t, y, a: jnp.stack([0.01 + 0 * y[0], -y[1]]), ("x", "y"))
    with pytest.warns(RuntimeWarning, match="Neither settles them"):
        res = bj.basin_stability(drift, {"x": (-1, 1), "y": (-1, 1)}, 40, progress=False)
    assert float(res.probability.sel(attractor="unresolved")) == 1.0
    hint = res.attrs["hint"]
    assert "0 settle with a 4x finer step" in hint and "0 with max_blocks=9000" in hint
    assert "pass dt=" not in hint and "pass max_blocks=" not in hint
