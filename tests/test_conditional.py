"""Histograms and densities: exact bookkeeping, and the paper's Case 1 observations."""

import numpy as np
import pytest
import xarray as xr

import basinjax as bj
from basinjax.models.duffing import CASES, PAPER_RANGES

N = 24_000  # the x contrast (z ~ 4.6 at 20,000) needs this many for z > 3 reliably
Z = 3.0  # one-sided tests at ~0.1%


@pytest.fixture(scope="module")
def case1():
    return bj.basin_stability(
        bj.models.duffing_pendulum(**CASES[1]), PAPER_RANGES, N, seed=4, progress=False
    )


def test_bins_sum_to_one_and_weighted_mean_is_overall(case1):
    for c in ("x", "phi", "xdot", "phidot"):
        h = bj.histogram_1d(case1, c)
        assert h.sizes == {"attractor": 4, f"{c}_bin": 42}
        assert int(h.trials.sum()) == N
        np.testing.assert_array_equal(h["count"].sum(f"{c}_bin").values, case1["count"].values)
        np.testing.assert_allclose(h.probability.sum("attractor"), 1.0, atol=1e-12)
        weighted = (h.probability * h.trials).sum(f"{c}_bin") / h.trials.sum()
        np.testing.assert_allclose(weighted, case1.probability, atol=1e-12)
        np.testing.assert_allclose(h[f"{c}_low"][0], PAPER_RANGES[c][0])
        np.testing.assert_allclose(h[f"{c}_high"][-1], PAPER_RANGES[c][1])


def test_density_counts_are_exact(case1):
    d = bj.density_2d(case1, ("phi", "phidot"), bins=(9, 7))
    assert d.probability.dims == ("attractor", "phi_bin", "phidot_bin")
    assert int(d.trials.sum()) == N
    np.testing.assert_allclose(d.probability.sum("attractor").where(d.trials > 0), 1.0, atol=1e-12)
    inside = (np.abs(case1.phi) < d.phi_high[4]) & (np.abs(case1.phi) >= d.phi_low[4])
    # The centre column holds exactly the trials whose phi falls in its edges.
    assert int(d.trials.isel(phi_bin=4).sum()) == int(
        ((case1.phi >= d.phi_low[4]) & (case1.phi < d.phi_high[4])).sum()
    )
    assert inside.sum() > 0


def _chi2_flat(h, a="I"):
    p, n = h.probability.sel(attractor=a).values, h.trials.values
    pbar = float(h.overall.sel(attractor=a))
    return float(np.sum((p - pbar) ** 2 / (pbar * (1 - pbar) / n))), len(p) - 1


def _in_out(res, coord, low, high, a="I"):
    hit = res.label.values == list(res.attractor.values).index(a)
    v = res[coord].values
    m = (v > low) & (v < high)
    p1, p2 = hit[m].mean(), hit[~m].mean()
    se = np.sqrt(p1 * (1 - p1) / m.sum() + p2 * (1 - p2) / (~m).sum())
    return (p1 - p2) / se


def test_case1_phi_and_phidot_have_a_clear_maximum_near_zero(case1):
    for c, half in (("phi", 1.0), ("phidot", 1.5)):
        assert _in_out(case1, c, -half, half) > Z, c
        h = bj.histogram_1d(case1, c, bins=7)
        p = h.probability.sel(attractor="I").values
        assert np.argmax(p) == 3, (c, p)  # the centre bin holds the maximum


def test_case1_xdot_is_flat_within_statistics(case1):
    # The paper reports "no dominant trend" for x (Fig. 2a) and a higher probability
    # inside xdot in (-1.6, 1.4) (Fig. 3a). This implementation finds the converse:
    # flat in xdot, and the in/out contrast in x (see test below and docs/paper.md).
    chi2, dof = _chi2_flat(bj.histogram_1d(case1, "xdot", bins=12))
    assert chi2 < dof + 4 * np.sqrt(2 * dof), chi2  # chi2 mean dof, sd sqrt(2 dof)
    assert abs(_in_out(case1, "xdot", -1.6, 1.4)) < Z


def test_case1_x_is_higher_inside_than_outside(case1):
    assert _in_out(case1, "x", -1.6, 1.4) > Z


def test_case1_density_centre_above_overall(case1):
    d = bj.density_2d(case1, ("phi", "phidot"), bins=9)
    centre = d.sel(attractor="I").isel(phi_bin=4, phidot_bin=4)
    overall = float(case1.probability.sel(attractor="I"))
    se = np.sqrt(overall * (1 - overall) / int(centre.trials))
    assert float(centre.probability) > overall + Z * se


def test_roughness_is_about_one_for_pure_noise_and_large_for_scatter():
    rng = np.random.default_rng(0)
    n, bins = 40_000, 40
    x = rng.uniform(0, 1, n)
    smooth = rng.uniform(0, 1, n) < 0.3 + 0.4 * x  # a steep but smooth trend
    rough = rng.uniform(0, 1, n) < np.where((x * bins).astype(int) % 2 == 0, 0.2, 0.8)
    for hits, expect in ((smooth, "smooth"), (rough, "rough")):
        label = np.where(hits, 0, 1)
        ds = xr.Dataset(
            {
                "label": ("trial", label),
                "probability": ("attractor", [hits.mean(), 1 - hits.mean()]),
            },
            coords={"attractor": ["A", "B"], "x": ("trial", x)},
            attrs={"ranges": '{"x": [0.0, 1.0]}'},
        )
        r = float(bj.histogram_1d(ds, "x", bins=bins).roughness.sel(attractor="A"))
        if expect == "smooth":
            assert 0.5 < r < 1.7, r  # mean of ~38 squared N(0,1): sd ~0.23
        else:
            assert r > 20, r


def test_errors_name_the_coordinate(case1):
    with pytest.raises(ValueError, match="`y` is not an initial coordinate"):
        bj.histogram_1d(case1, "y")
    with pytest.raises(ValueError, match="`bins`"):
        bj.histogram_1d(case1, "x", bins=0)
    with pytest.raises(ValueError, match="two different"):
        bj.density_2d(case1, ("x", "x"))
