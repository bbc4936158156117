"""Irregular attractors: chaos and tori found, grouped and told apart by their
Lyapunov exponents, against published values and an independent reference."""

import numpy as np
import pytest

import basinjax as bj
from basinjax._linear import lyapunov

from .helpers import Z99
from .systems import (
    LORENZ_RANGES,
    TORUS_RANGES,
    UEDA_RANGES,
    UEDA_TWO_WELLS_RANGES,
    forced_torus,
    lorenz,
    lorenz_jacobian,
    ueda,
    ueda_two_wells,
)

# benchmarks/lorenz_reference.py (numpy RK4, dt 0.005, t = 3000, n = 4000, its own
# random draws): chaotic / C+ / C- counts, recorded in docs/attractors.md.
LORENZ_REFERENCE = {"n": 4000, "chaotic": 3720, "C+": 130, "C-": 150}


# Ueda's oscillator x'' + 0.05 x' + x^3 = 7.5 cos t (Ueda, J. Stat. Phys. 20, 181-196,
# 1979): published largest Lyapunov exponent, per time unit,
# - 0.1034 (spectrum 0.1034, 0, -0.1534; D_KY 2.6741): J. C. Sprott, "Chaos and
#   Time-Series Analysis" (Oxford University Press, 2003), table of chaotic flows, as
#   quoted with these parameters in the UedaOscillator docstring of
#   github.com/DuncDennis/rescomp (rescomp/simulations_new.py);
# - 0.0999 (spectrum 0.0999, 0, -0.1499; RK4, step 0.001): the "Lyapunov spectrum"
#   collection, sites.google.com/view/lyapunov-spectrum/home/duffing_eqs (B = 7.5,
#   K = 0.05), citing Ueda 1979 and Sprott 2003.
# The two differ by 0.0035: that is the published precision taken here. Sprott's
# forcing is 7.5 sin t, a shift of time by pi/2 of the same attractor.
UEDA_LYAPUNOV = 0.1034
UEDA_PUBLISHED_SPREAD = 0.1034 - 0.0999


def test_ueda_oscillator_is_one_chaotic_attractor():
    res = bj.basin_stability(ueda(), UEDA_RANGES, 200, seed=0, progress=False)
    assert list(res.attractor.values) == ["C", "unresolved", "diverged"]
    c = res.sel(attractor="C")
    assert str(c.kind.values) == "chaotic"
    assert int(c["count"]) == 200  # no trial unresolved at the default limits
    assert np.isnan(float(c.stable))
    # The published exponent, within 3 of basinjax's own standard errors (from 20 batch
    # means over 2000 periods) plus the published precision. Measured: 0.1039 +- 0.0026
    # (seeds 1, 2: 0.1047 +- 0.0030, 0.1041 +- 0.0026); the tolerance is then ~0.011,
    # ~11%: an exponent per forcing period (x 2 pi: 0.65), or one 12% off, would fail.
    lam, err = float(c.lyapunov_max), float(c.lyapunov_error)
    assert 0 < err < 0.005, err  # the error is small enough for the check to bite
    assert abs(lam - UEDA_LYAPUNOV) <= 3 * err + UEDA_PUBLISHED_SPREAD, (lam, err)
    # The whole spectrum from the representative: the same lambda1, and a sum equal to
    # the flow's divergence, -0.05 (both published spectra add up to it). RK4 at 64
    # steps a period keeps the contraction to ~3e-4 (measured: -0.0503).
    spec = lyapunov.lyapunov_spectrum(ueda(), c.representative.values)
    assert spec["exponents"][0] == pytest.approx(lam, rel=1e-9)
    assert abs(spec["exponents"].sum() + 0.05) < 1e-3, spec["exponents"]


def test_mirror_image_chaotic_attractors_stay_apart():
    """Two chaotic attractors with the same statistics but for the sign of s: each
    trial is labelled by sign(s0), exactly, and they are two entries, not one."""
    res = bj.basin_stability(ueda_two_wells(), UEDA_TWO_WELLS_RANGES, 48, seed=3, progress=False)
    names = list(res.attractor.values[:-2])
    assert len(names) == 2 and list(res.kind.values[:2]) == ["chaotic", "chaotic"]
    assert int(res["count"][:2].sum()) == 48
    side = np.sign(res.representative.sel(state="s").values[:2])
    assert sorted(side) == [-1.0, 1.0]
    expected = np.where(np.sign(res.s.values) == side[0], 0, 1)
    np.testing.assert_array_equal(res.label.values, expected)


@pytest.fixture(scope="module")
def lorenz_run():
    return bj.basin_stability(lorenz(24.5), LORENZ_RANGES, 600, seed=1, progress=False)


def test_lorenz_chaos_coexists_with_the_mirror_pair_of_fixed_points(lorenz_run):
    res = lorenz_run
    assert list(res.attractor.values) == ["C", "FPa", "FPb", "unresolved", "diverged"]
    assert list(res.kind.values[:3]) == ["chaotic", "fixed_point", "fixed_point"]
    assert float(res.probability.sel(attractor="unresolved")) < 0.01
    c = np.sqrt(8 / 3 * 23.5)
    for name in ("FPa", "FPb"):
        r = res.sel(attractor=name)
        state = r.representative.values
        sign = np.sign(state[0])
        np.testing.assert_allclose(state, [sign * c, sign * c, 23.5], atol=1e-3)
        want = np.sort_complex(np.linalg.eigvals(lorenz_jacobian([sign * c, sign * c, 23.5])))
        got = np.sort_complex(r.eigenvalue_real.values + 1j * r.eigenvalue_imag.values)
        np.testing.assert_allclose(got, want, atol=1e-8)
        assert float(r.stable) == 1.0  # stable foci: r = 24.5 < 24.74
    assert float(res.lyapunov_max.sel(attractor="C")) > 0


def test_lorenz_shares_agree_with_a_brute_force_reference(lorenz_run):
    res = lorenz_run
    n, ref = int(res.attrs["n"]), LORENZ_REFERENCE
    p_ref = ref["chaotic"] / ref["n"]
    p = float(res.probability.sel(attractor="C"))
    # Two independent samples: combined binomial standard error, 99%.
    se = np.sqrt(p_ref * (1 - p_ref) * (1 / n + 1 / ref["n"]))
    assert abs(p - p_ref) < Z99 * se, (p, p_ref, se)
    p_fp = float(res.probability.sel(attractor=["FPa", "FPb"]).sum())
    q_ref = (ref["C+"] + ref["C-"]) / ref["n"]
    assert abs(p_fp - q_ref) < Z99 * np.sqrt(q_ref * (1 - q_ref) * (1 / n + 1 / ref["n"]))


def test_lorenz_largest_exponent_matches_the_published_value_and_is_converged():
    # Published: 0.9056 (Sprott, "Chaos and Time-Series Analysis", 2003), to +-0.01.
    warm = lyapunov.lyapunov_spectrum(lorenz(28.0), [1.0, 1.0, 20.0], blocks=400)["final"]
    base = lyapunov.lyapunov_spectrum(lorenz(28.0), warm, blocks=20000)
    lam = base["exponents"]
    assert abs(lam[0] - 0.9056) < 0.01, lam
    assert abs(lam[1]) < 0.01  # the flow direction
    np.testing.assert_allclose(lam.sum(), -(10 + 1 + 8 / 3), atol=0.01)  # the divergence
    finer = lyapunov.lyapunov_spectrum(lorenz(28.0, dt=0.005), warm, blocks=20000)
    longer = lyapunov.lyapunov_spectrum(lorenz(28.0), warm, blocks=40000)
    assert abs(finer["exponents"][0] - lam[0]) < 0.01
    assert abs(longer["exponents"][0] - lam[0]) < 0.01
    # The leading exponents alone (`count`: fewer tangent vectors) are the same ones.
    two = lyapunov.lyapunov_spectrum(lorenz(28.0), warm, blocks=20000, count=2)["exponents"]
    assert two.shape == (2,) and abs(two[0] - 0.9056) < 0.01
    np.testing.assert_allclose(two, lam[:2], rtol=0, atol=1e-9)
    with pytest.raises(ValueError, match="`count`"):
        lyapunov.lyapunov_spectrum(lorenz(28.0), warm, count=4)


def test_a_torus_is_quasiperiodic_with_a_zero_exponent():
    res = bj.basin_stability(forced_torus(), TORUS_RANGES, 64, seed=0, progress=False)
    assert list(res.attractor.values) == ["QP", "unresolved", "diverged"]
    qp = res.sel(attractor="QP")
    assert str(qp.kind.values) == "quasiperiodic"
    assert int(qp["count"]) == 64
    assert abs(float(qp.lyapunov_max)) < 0.01


def test_chaos_is_judged_on_the_models_own_time_scale():
    """Issue #21: Lorenz at r = 28 with every rate divided by 200 (and its step and
    sample interval multiplied by 200) is as chaotic as Lorenz: one attractor, chaotic,
    with the largest exponent 0.9056 / 200 (Sprott's published 0.9056 per time unit)
    within 3%. A threshold in absolute time units called it quasi-periodic."""
    slow = 200.0
    base = lorenz(28.0)
    model = bj.ODEModel(
        lambda t, u, a: base.vector_field(t * slow, u, a) / slow, base.names, args=base.args,
        settings=bj.Settings(dt=0.01 * slow, sample_dt=0.5 * slow), name="lorenz slowed",
    )  # fmt: skip
    res = bj.basin_stability(model, LORENZ_RANGES, 48, seed=0, progress=False)
    assert list(res.attractor.values) == ["C", "unresolved", "diverged"], bj.table(res)
    c = res.sel(attractor="C")
    assert str(c.kind.values) == "chaotic" and int(c["count"]) == 48
    assert abs(float(c.lyapunov_max) - 0.9056 / slow) <= 0.03 * 0.9056 / slow
