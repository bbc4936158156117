"""Intervals that hold (issue #23.1): Clopper-Pearson by default, its coverage for a
rare attractor under the precision rule, and simultaneous intervals over categories.

Truths: the definition of the exact interval (binomial tail probabilities, scipy's
`binom`), and coverage by simulation against known multinomial probabilities.
"""

import numpy as np
import pytest
from scipy.stats import binom

import basinjax as bj
from basinjax._io.intervals import exact, wilson
from basinjax._run import precision as rule


@pytest.mark.parametrize("k, n", [(1, 10), (5, 10), (3, 1000), (997, 1000), (40, 97)])
def test_the_exact_interval_is_where_the_binomial_tails_reach_alpha_over_two(k, n):
    low, high = exact(k, n, 0.95)
    assert binom.sf(k - 1, n, low) == pytest.approx(0.025, rel=1e-6)  # P(X >= k | low)
    assert binom.cdf(k, n, high) == pytest.approx(0.025, rel=1e-6)  # P(X <= k | high)
    assert exact(0, n)[0] == 0 and exact(n, n)[1] == 1


def _rule_coverage(p, precision, interval, reps, seed):
    """Coverage of category 0 by the interval the precision rule reports where it stops,
    with `interval` at the rule's looks; and the looks it stopped at."""
    rng = np.random.default_rng(seed)
    ns = rule.looks(1000, 16_000)
    new = np.diff([0, *ns])
    draws = np.stack([rng.multinomial(m, p, size=reps) for m in new], axis=1).cumsum(axis=1)
    covered, looks = 0, []
    for path in draws:
        for k, n in enumerate(ns):
            low, high = interval(path[k], n, rule.look_level(k, 0.95))
            if np.max((high - low) / 2) <= precision or k == len(ns) - 1:
                break
        covered += low[0] <= p[0] <= high[0]
        looks.append(k)
    return covered / reps, np.bincount(looks, minlength=len(ns))


def test_a_rare_attractor_is_covered_where_the_rule_stops():
    """p = 1.4e-4 at precision 0.01: the rule stops at the first look (1,000 trials),
    where one trial of the rare attractor puts Wilson's low end above p (coverage
    ~0.869 = P(no trial)); Clopper-Pearson's low end for one trial is 1.3e-5."""
    p, reps = np.array([1.4e-4, 1 - 1.4e-4]), 20_000
    threshold = 0.95 - 2 * np.sqrt(0.95 * 0.05 / reps)
    cov, looks = _rule_coverage(p, 0.01, exact, reps, seed=7)
    assert looks[0] == reps and cov >= threshold, (cov, looks)
    old, _ = _rule_coverage(p, 0.01, wilson, reps, seed=7)
    assert old < threshold, old  # the check can see the old intervals fail
    assert rule.half_width.__doc__.startswith("The largest Clopper-Pearson")


def test_simultaneous_intervals_cover_all_categories_at_once():
    """Four categories at n = 500: per-category 95% intervals all cover at once less
    often than 95% (measured 0.854); with `simultaneous` (Bonferroni) at least 95%
    (0.960)."""
    p, n, reps = np.array([0.4, 0.3, 0.2, 0.1]), 500, 4000
    counts = np.random.default_rng(3).multinomial(n, p, size=reps)
    threshold = 0.95 - 2 * np.sqrt(0.95 * 0.05 / reps)
    joint = {}
    for level, name in [(0.95, "each"), (1 - 0.05 / 4, "simultaneous")]:
        low, high = exact(counts, n, level)
        joint[name] = np.mean(np.all((low <= p) & (p <= high), axis=1))
    assert joint["simultaneous"] >= threshold and joint["each"] < threshold, joint


def test_results_carry_exact_intervals_and_can_be_made_simultaneous():
    res = bj.basin_stability(bj.ODEModel(lambda t, y, a: y - y**3, ("x",)), {"x": (-1, 2)},
                             300, progress=False, linear_stability=False)  # fmt: skip
    low, high = exact(res["count"].values, 300)
    np.testing.assert_array_equal(res.ci_low.values, low)
    np.testing.assert_array_equal(res.ci_high.values, high)
    assert res.ci_low.attrs["long_name"] == "95% Clopper-Pearson interval, low"
    both = bj.intervals(res, simultaneous=True)
    k = res.sizes["attractor"]
    low, high = exact(res["count"].values, 300, 1 - 0.05 / k)
    np.testing.assert_array_equal(both.ci_low.values, low)
    assert "simultaneous over 4 categories" in both.ci_high.attrs["long_name"]
    assert (both.ci_high >= res.ci_high).all() and (both.ci_low <= res.ci_low).all()
    with pytest.raises(ValueError, match="`method` must be one of"):
        bj.intervals(res, method="normal")
    with pytest.raises(ValueError, match="`confidence` must be in"):
        bj.intervals(res, confidence=95)


def test_the_exact_interval_is_beta_ppf_and_safe_under_a_strict_errstate():
    """The interval is the beta quantiles scipy.stats gives (computed by
    scipy.special.betaincinv, which `import basinjax` can load without scipy.stats),
    also at 0 and n successes under a user's `scipy.special.errstate(all="raise")`."""
    import scipy.special
    from scipy.stats import beta

    rng = np.random.default_rng(5)
    n = rng.integers(1, 10**6, 5000)
    k = rng.integers(0, n + 1)
    k[:50], k[50:100] = 0, n[50:100]
    low, high = exact(k, n, 0.95)
    some, all_but = k > 0, k < n
    truth_low = beta.ppf(0.025, k[some], n[some] - k[some] + 1)
    truth_high = beta.ppf(0.975, k[all_but] + 1, n[all_but] - k[all_but])
    np.testing.assert_allclose(low[some], truth_low, rtol=1e-15, atol=0)
    np.testing.assert_allclose(high[all_but], truth_high, rtol=1e-15, atol=0)
    assert (low[~some] == 0).all() and (high[~all_but] == 1).all()
    with scipy.special.errstate(all="raise"):
        assert exact(0, 10) == (0.0, pytest.approx(1 - 0.025**0.1, rel=1e-12))  # analytic
        assert exact(10, 10)[1] == 1.0
