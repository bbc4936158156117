"""The numerical defaults are justified: tightening them 2x changes no probability by
more than its binomial standard error at the n tested (same seed, same trials)."""

import numpy as np
import pytest

import basinjax as bj
from basinjax.models import duffing, pendulum

N = 1500

CASES = {
    "duffing-case1": (
        bj.models.duffing_pendulum(**duffing.CASES[1]),
        duffing.PAPER_RANGES,
    ),
    "pendulum": (bj.models.driven_pendulum(), pendulum.PAPER_RANGES),
}
TIGHTER = {
    "duffing-case1": [{"steps_per_period": 128}, {"settle_tol": 5e-6}],
    "pendulum": [{"dt": 0.05}, {"settle_tol": 5e-5}],
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_tightening_step_and_tolerance_changes_no_probability_beyond_stderr(case):
    model, ranges = CASES[case]
    base = bj.basin_stability(model, ranges, N, seed=11, progress=False)
    for change in TIGHTER[case]:
        tight = bj.basin_stability(model, ranges, N, seed=11, progress=False, **change)
        assert list(tight.attractor.values) == list(base.attractor.values), change
        diff = np.abs(tight.probability.values - base.probability.values)
        assert np.all(diff <= base.stderr.values + 1e-12), (
            change,
            diff,
            base.stderr.values,
        )


def test_fast_path_agrees_with_diffrax_reference_path():
    # The reference path: diffrax's Tsit5 (5th order), stepped by diffrax, same steps.
    import diffrax

    model, ranges = CASES["duffing-case1"]
    n = 400
    fast = bj.basin_stability(model, ranges, n, seed=12, progress=False)
    ref = bj.basin_stability(model, ranges, n, seed=12, progress=False, solver=diffrax.Tsit5())
    assert list(ref.attractor.values) == list(fast.attractor.values)
    # Case 1's basins are fractal in places and its transients long: single trials
    # switch between I and II with the integration error (measured: 85% agree at
    # n = 400), as they would between any two solvers. What must agree is the
    # probabilities: a paired (McNemar) test on the discordant trials, at 99%.
    discordant = int((fast.label.values != ref.label.values).sum())
    assert discordant < n / 2
    diff = np.abs(ref.probability.values - fast.probability.values)
    assert np.all(diff <= 2.576 * np.sqrt(discordant) / n + 1e-12), (diff, discordant)


def test_fast_sin_cos_agree_with_the_native_ones_trial_by_trial():
    """Issue 12: the engine's vectorisable sin/cos (`basinjax.fastmath`) against the
    native ones on the same 2,000 trials of Case 1: at least 99% of labels agree, and
    the probabilities within a paired (McNemar) 99% bound on the discordant trials."""
    model, ranges = CASES["duffing-case1"]
    n = 2000
    fast = bj.basin_stability(model, ranges, n, seed=4, progress=False, fast_math=True)
    native = bj.basin_stability(model, ranges, n, seed=4, progress=False, fast_math=False)
    assert list(fast.attractor.values) == list(native.attractor.values)
    discordant = int((fast.label.values != native.label.values).sum())
    assert discordant <= 0.01 * n
    diff = np.abs(fast.probability.values - native.probability.values)
    assert np.all(diff <= 2.576 * np.sqrt(discordant) / n + 1e-12), (diff, discordant)
