"""n chosen by precision (issue 14, point 4).

- The rule's coverage by simulation: multinomial trials with known probabilities, at
  three precisions where the rule stops at different looks (1 to 4, and at two looks
  within one precision, decided by the noise of the counts). The interval reported
  where the rule stops must cover the true probability at least at the nominal 95%
  minus 2 standard errors of the simulation, for every category and precision. A
  naive rule (a plain 95% exact interval re-checked at every look) fails the same
  check in the same simulation, so the check can tell the two apart.
- On the engine: the bistable gradient system x' = x - x^3 from x0 uniform in
  (-1, 2) reaches +1 exactly when x0 > 0, so P(+1) = 2/3: an analytic truth.
"""

import numpy as np
import pytest

import basinjax as bj
from basinjax._io.intervals import exact
from basinjax._run import precision as rule

# Category 0 at 1/2 is the worst case for a naive rule: the largest half-width is
# category 0's, z sqrt(p (1 - p) / n), and p (1 - p) is largest at p = 1/2, so an
# interval is narrow when the estimate of category 0 is far from 1/2 on *either*
# side, i.e. exactly when it is likely to miss. A precision just above the half-width
# at |count - n/2| ~ 1.8 sigma stops the naive rule at that look on a large deviation
# only; on the other samples it goes on, and there it misses again at the next look.
P_TRUE = np.array([0.5, 0.3, 0.2])
N0, N_MAX = 1000, 16_000  # looks at 1000, 2000, 4000, 8000, 16000 trials
PRECISIONS = (
    # The intervals are Clopper-Pearson (`defaults.INTERVAL`); each precision is the
    # exact half-width of category 0 at the count named, rounded up.
    # The naive rule stops at 2,000 trials iff |count_0 - 1000| >= 40 (1.8 sigma; ~8%
    # of samples), else at 4,000. The rule (98.75% at look 1) always stops at 4,000.
    0.022132,
    # The rule stops at look 1 (2,000 trials, level 98.75%) iff |count_0 - 1000| >= 23
    # (1 sigma, ~31%), else at look 2 (4,000): its own decision driven by noise.
    0.028143,
    # The rule stops at look 3 (8,000, level 99.84%) iff |count_0 - 4000| >= 61
    # (1.4 sigma, ~18%), else at look 4 (16,000, the budget).
    0.016576,
)
REPS = 4000
# Measured with `_coverage` below at REPS = 4000, seed 0 (ninth session), coverage of
# categories (0, 1, 2) and repetitions stopped at looks 0-4:
#   0.022132  rule  0.994 0.995 0.993   looks 0 / 0 / 4,000 / 0 / 0
#             naive 0.929 0.946 0.948   looks 0 / 312 / 3,688 / 0 / 0
#   0.028143  rule  0.987 0.990 0.989   looks 0 / 1,347 / 2,653 / 0 / 0
#   0.016576  rule  0.997 0.996 0.998   looks 0 / 0 / 0 / 1,025 / 2,975
# The threshold is 0.95 - 2 * 0.0034 = 0.943: the naive rule's 0.929 is 4 of its
# standard errors below it.


def _cumulative_counts(reps: int, seed: int):
    """Counts per category among the first n trials of each repetition, at every look:
    an array (reps, looks, categories), drawn look by look (same law as one stream)."""
    rng = np.random.default_rng(seed)
    ns = rule.looks(N0, N_MAX)
    new = np.diff([0, *ns])
    draws = np.stack([rng.multinomial(m, P_TRUE, size=reps) for m in new], axis=1)
    return ns, draws.cumsum(axis=1)


def _naive_rule(counts_at, precision: float, n_max: int):
    """A plain 95% exact interval re-checked at every look; stops at the first look
    whose largest half-width is at most `precision`. Returns (look, low, high)."""
    ns = rule.looks(N0, n_max)
    for k, n in enumerate(ns):
        low, high = exact(counts_at(n), n, 0.95)
        if np.max((high - low) / 2) <= precision or k == len(ns) - 1:
            return k, low, high


def _coverage(precision: float, reps: int, seed: int):
    ns, cumulative = _cumulative_counts(reps, seed)
    covered = {"rule": np.zeros(len(P_TRUE)), "naive": np.zeros(len(P_TRUE))}
    stopped = {"rule": [], "naive": []}
    for path in cumulative:
        counts_at = dict(zip(ns, path, strict=True)).__getitem__
        n, look, counts = rule.run_until(counts_at, precision, N_MAX, n0=N0, confidence=0.95)
        assert n == ns[look] and np.array_equal(counts, path[look])
        low, high = exact(counts, n, rule.look_level(look, 0.95))
        covered["rule"] += (low <= P_TRUE) & (P_TRUE <= high)
        stopped["rule"].append(look)
        look, low, high = _naive_rule(counts_at, precision, N_MAX)
        covered["naive"] += (low <= P_TRUE) & (P_TRUE <= high)
        stopped["naive"].append(look)
    looks = {k: np.bincount(v, minlength=len(ns)) for k, v in stopped.items()}
    return {k: v / reps for k, v in covered.items()}, looks


def test_the_rule_keeps_its_coverage_whatever_look_it_stops_at():
    threshold = 0.95 - 2 * np.sqrt(0.95 * 0.05 / REPS)
    runs = {h: _coverage(h, REPS, seed=i) for i, h in enumerate(PRECISIONS)}
    report = "\n".join(
        f"precision {h}: rule {np.round(cov['rule'], 4)} looks {looks['rule']}; "
        f"naive {np.round(cov['naive'], 4)} looks {looks['naive']}"
        for h, (cov, looks) in runs.items()
    )
    rule_looks = sum(looks["rule"] for _, looks in runs.values())
    # The rule stops at several looks: over the precisions, and by chance within one.
    assert np.count_nonzero(rule_looks) >= 3, report
    for h in PRECISIONS[1:]:
        assert np.count_nonzero(runs[h][1]["rule"]) >= 2, report
    assert np.count_nonzero(runs[PRECISIONS[0]][1]["naive"]) >= 2, report
    # The rule's interval covers, for every category and precision ...
    for cov, _ in runs.values():
        assert np.all(cov["rule"] >= threshold), f"threshold {threshold:.4f}\n{report}"
    # ... and the check has the power to see a rule without the correction fail.
    naive = np.array([cov["naive"] for cov, _ in runs.values()])
    assert np.any(naive < threshold), f"threshold {threshold:.4f}\n{report}"


def test_looks_double_and_end_at_the_budget():
    assert rule.looks(1000, 7000) == [1000, 2000, 4000, 7000]
    assert rule.look_level(0, 0.95) == pytest.approx(0.975)
    assert rule.look_level(3, 0.95) == pytest.approx(1 - 0.05 / 16)


def _bistable(t, y, args):
    return y - y**3


def test_basin_stability_stops_at_the_precision_asked_for():
    model = bj.ODEModel(_bistable, ("x",), name="bistable")
    res = bj.basin_stability(model, {"x": (-1.0, 2.0)}, 16_000, precision=0.02, progress=False)
    n = res.attrs["n"]
    assert n in rule.looks(1000, 16_000) and res.sizes["trial"] == n
    half = (res.ci_high - res.ci_low) / 2
    assert float(half.max()) <= 0.02
    # an independent truth: the basin of +1 is x0 > 0, two thirds of the range
    assert int(res["count"].sum()) == n
    plus = res.attractor.values[int(res.representative.sel(state="x").argmax("attractor"))]
    p = res.probability.sel(attractor=plus)
    assert float(res.ci_low.sel(attractor=plus)) <= 2 / 3 <= float(res.ci_high.sel(attractor=plus))
    assert abs(float(p) - float((res.x > 0).mean())) == 0  # labels are exactly x0 > 0
    # the same trials as a run at that n: the looks change nothing but n
    plain = bj.basin_stability(model, {"x": (-1.0, 2.0)}, n, progress=False)
    np.testing.assert_array_equal(plain["count"].values, res["count"].values)


def test_precision_is_checked():
    model = bj.ODEModel(_bistable, ("x",))
    with pytest.raises(ValueError, match="`precision`"):
        bj.basin_stability(model, {"x": (-1.0, 2.0)}, 100, precision=0.7)
