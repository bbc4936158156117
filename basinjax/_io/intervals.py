"""Binomial intervals of the probabilities a result reports.

- `exact` (Clopper-Pearson, the default `defaults.INTERVAL`): the set of p that a
  two-sided binomial test at level 1 - confidence does not reject; its coverage is
  at least `confidence` for every n and every p, rare attractors included.
- `wilson`: the score interval; narrower and close to nominal on average, but below
  it where n p < 1.

Both are per category. `simultaneous` (Bonferroni) widens each of K categories'
intervals to level 1 - (1 - confidence) / K, so that all K cover at once with
probability at least `confidence`.
"""

from statistics import NormalDist

import numpy as np
from scipy.special import betaincinv  # = beta.ppf, without importing scipy.stats (1 s)

from .. import defaults

METHODS = ("exact", "wilson")


def wilson(count, n, confidence: float = defaults.CONFIDENCE):
    """Wilson score interval (low, high) for `count` successes in `n` trials."""
    count, n = np.asarray(count, float), np.asarray(n, float)
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = count / n
        denom = 1 + z**2 / n
        centre = (p + z**2 / (2 * n)) / denom
        half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / denom
    # Exact ends: no successes -> low is 0, all successes -> high is 1.
    low = np.where(count == 0, 0.0, np.clip(centre - half, 0, 1))
    high = np.where(count == n, 1.0, np.clip(centre + half, 0, 1))
    return low, high


def exact(count, n, confidence: float = defaults.CONFIDENCE):
    """Clopper-Pearson interval (low, high) for `count` successes in `n` trials: the
    quantiles of the beta distributions that bound the binomial's tails."""
    count, n = np.asarray(count, float), np.asarray(n, float)
    a = (1 - confidence) / 2
    # betaincinv's arguments kept valid where np.where discards it (a 0 shape is an
    # error under a user's scipy.special.errstate(all="raise")).
    with np.errstate(invalid="ignore", divide="ignore"):
        low = np.where(count > 0, betaincinv(np.maximum(count, 1), n - count + 1, a), 0.0)
        high = np.where(count < n, betaincinv(count + 1, np.maximum(n - count, 1), 1 - a), 1.0)
    nan = ~(n > 0)  # no trials: no interval
    return np.where(nan, np.nan, low), np.where(nan, np.nan, high)


def interval(count, n, confidence: float = defaults.CONFIDENCE, method: str = defaults.INTERVAL):
    """The interval of `method` ("exact" or "wilson")."""
    if method not in METHODS:
        raise ValueError(f"`method` must be one of {METHODS}; got {method!r}.")
    return (exact if method == "exact" else wilson)(count, n, confidence)


def _label(method: str, confidence: float, categories: int | None) -> str:
    name = "Clopper-Pearson" if method == "exact" else "Wilson"
    both = f", simultaneous over {categories} categories (Bonferroni)" if categories else ""
    return f"{confidence:.0%} {name} interval{both}"


def probability_vars(
    counts,
    n,
    dims,
    confidence: float = defaults.CONFIDENCE,
    method: str = defaults.INTERVAL,
    simultaneous: int | None = None,
) -> dict:
    """`probability`, `stderr`, `ci_low`, `ci_high` for counts out of n (broadcast);
    with `simultaneous` = K, each interval at level 1 - (1 - confidence) / K."""
    counts, n = np.asarray(counts, float), np.asarray(n, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = counts / n
        se = np.sqrt(p * (1 - p) / n)
    level = 1 - (1 - confidence) / simultaneous if simultaneous else confidence
    lo, hi = interval(counts, n, level, method)
    label = _label(method, confidence, simultaneous)
    return {
        "probability": (dims, p, {"long_name": "probability"}),
        "stderr": (dims, se, {"long_name": "binomial standard error"}),
        "ci_low": (dims, lo, {"long_name": f"{label}, low"}),
        "ci_high": (dims, hi, {"long_name": f"{label}, high"}),
    }


def intervals(
    result,
    *,
    confidence: float = defaults.CONFIDENCE,
    method: str = defaults.INTERVAL,
    simultaneous: bool = False,
):
    """A copy of `result` with its `ci_low`, `ci_high` at `confidence` by `method`.

    **Arguments:**

    - `result`: a result with `count` over `attractor` (`basin_stability`, `sweep`,
        `continuation`); n is the sum over `attractor`.
    - `confidence`: in (0, 1).
    - `method`: "exact" (Clopper-Pearson, coverage >= `confidence` for every n and p)
        or "wilson".
    - `simultaneous`: all categories (the attractors, `unresolved` and `diverged`)
        covered at once with probability >= `confidence` (Bonferroni over them),
        instead of each one on its own.
    """
    import xarray as xr

    from .._validate import is_real

    if "count" not in getattr(result, "data_vars", ()) or "attractor" not in result["count"].dims:
        raise ValueError("`result` must be a basinjax result with `count` over `attractor`.")
    if not (is_real(confidence) and 0 < confidence < 1):
        raise ValueError(f"`confidence` must be in (0, 1); got {confidence!r}.")
    if not isinstance(simultaneous, bool):
        raise TypeError(f"`simultaneous` must be True or False; got {simultaneous!r}.")
    if "confidence_per_look" in result.attrs:
        from .._validate import warn_user

        warn_user(
            "`result` was run with `precision=`: its intervals are at the level of the look "
            "it stopped at; these are at `confidence` only, without that correction."
        )
    order = result["count"].dims
    count = result["count"].transpose(..., "attractor")
    n = count.values.sum(axis=-1, keepdims=True)
    k = count.sizes["attractor"] if simultaneous else None
    new = probability_vars(count.values, n, count.dims, confidence, method, k)
    made = {v: xr.Variable(*new[v]).transpose(*order) for v in ("ci_low", "ci_high")}
    return result.assign(made)
