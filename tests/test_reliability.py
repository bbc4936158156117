"""Reliability at the edges (issue #22): float32 that runs and agrees with float64 on
the same trials, `min_blocks` beyond the irregular-motion window, n beyond the int32
trial indices."""

import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr

import basinjax as bj
from basinjax.models import bell, duffing, pendulum


@pytest.mark.parametrize(
    "model, ranges",
    [
        (bj.models.duffing_pendulum(), duffing.PAPER_RANGES),
        (bj.models.driven_pendulum(), pendulum.PAPER_RANGES),
        (bj.models.church_bell(), bell.PAPER_RANGES),
    ],
    ids=["duffing", "pendulum", "bell"],
)
def test_every_built_in_model_runs_in_float32_from_the_float64_initial_conditions(model, ranges):
    quick = {"linear_stability": False} if model.events is not None else {}  # the bell: time
    r32 = bj.basin_stability(model, ranges, 16, dtype="float32", progress=False, **quick)
    assert r32.attrs["setting_dtype"] == "float32"
    r64 = bj.basin_stability(model, ranges, 16, progress=False, linear_stability=False)
    for name in model.names:  # the same trials: float64 draws, rounded
        np.testing.assert_array_equal(r32[name].values, r64[name].values.astype(np.float32))


def test_float32_labels_agree_with_float64_on_the_same_trials():
    # Case 1 at n = 2,000: measured 1,984 of 2,000 (99.2%) with the same label.
    model = bj.models.duffing_pendulum(**duffing.CASES[1])
    r32 = bj.basin_stability(model, duffing.PAPER_RANGES, 2000, dtype="float32", progress=False,
                             linear_stability=False)  # fmt: skip
    r64 = bj.basin_stability(model, duffing.PAPER_RANGES, 2000, progress=False,
                             linear_stability=False)  # fmt: skip
    same = r32.attractor.values[r32.label.values] == r64.attractor.values[r64.label.values]
    assert same.mean() >= 0.99, same.mean()


def test_sweep_and_continuation_run_in_float32():
    relax = bj.ODEModel(lambda t, y, a: jnp.stack([a["r"] - y[0]]), ("x",), args={"r": 0.5})
    swept = bj.sweep(relax, "r", [0.5, 1.0], {"x": (-1, 1)}, 16, dtype="float32", progress=False)
    assert swept.sizes["r"] == 2
    cont = bj.continuation(relax, "r", [0.5, 1.0], {"x": (-1, 1)}, 16, dtype="float32",
                           progress=False)  # fmt: skip
    assert cont.sizes["r"] == 2


def _double_well(t, y, a):
    return jnp.stack([y[1], -0.5 * y[1] + y[0] - y[0] ** 3])


def test_min_blocks_beyond_the_irregular_window_keeps_fixed_points_fixed():
    model = bj.ODEModel(_double_well, ("x", "v"), name="double_well")
    res = bj.basin_stability(model, {"x": (-2, 2), "v": (-2, 2)}, 60, min_blocks=1500,
                             progress=False)  # fmt: skip
    kinds = list(res.kind.values[:-2])
    assert kinds == ["fixed_point", "fixed_point"], bj.table(res)
    assert (res.blocks.values >= 1500).all()


def test_n_beyond_the_int32_trial_indices_is_refused_before_any_work():
    model = bj.ODEModel(_double_well, ("x", "v"))
    with pytest.raises(ValueError, match=r"`n` must be an int <= 2,147,483,647"):
        bj.basin_stability(model, {"x": (-2, 2), "v": (-2, 2)}, 2**31, keep_trials=False)


def test_a_continuation_result_round_trips_identically(tmp_path):
    relax = bj.ODEModel(lambda t, y, a: jnp.stack([a["r"] - y[0]]), ("x",), args={"r": 0.5})
    cont = bj.continuation(relax, "r", [0.5, 1.0], {"x": (-1, 1)}, 16, progress=False)
    assert cont.attrs["schema"] == "basinjax-result-1"
    bj.save(cont, tmp_path / "c.nc")
    xr.testing.assert_identical(bj.load_result(tmp_path / "c.nc"), cont)


def test_precision_that_the_budget_cannot_reach_is_said():
    model = bj.ODEModel(_double_well, ("x", "v"))
    with pytest.warns(RuntimeWarning, match=r"`precision`=0.01 not reached within the budget"):
        res = bj.basin_stability(model, {"x": (-2, 2), "v": (-2, 2)}, 300, precision=0.01,
                                 progress=False)  # fmt: skip
    assert res.attrs["precision_met"] == 0 and res.attrs["precision_reached"] > 0.01
    half = float(((res.ci_high - res.ci_low) / 2).max())
    assert res.attrs["precision_reached"] == pytest.approx(half, rel=1e-9)


def test_tipping_matches_trials_by_coordinate_name_not_position():
    # The double well written as (x, v) and as (v, x): with the same seed and ranges
    # the two draw different states for each named coordinate, so they are not the
    # same trials and the pairing is refused (by position it paired them: P = 0.68).
    xv = bj.ODEModel(_double_well, ("x", "v"))
    vx = bj.ODEModel(lambda t, y, a: _double_well(t, y[::-1], a)[::-1], ("v", "x"))
    ranges = {"x": (-2, 2), "v": (-2, 2)}
    a = bj.basin_stability(xv, ranges, 40, progress=False, linear_stability=False)
    b = bj.basin_stability(vx, ranges, 40, progress=False, linear_stability=False)
    with pytest.raises(ValueError, match="compared by coordinate name"):
        bj.tipping_probabilities(a, b)
    same = bj.tipping_probabilities(a, a)  # the same trials: every basin onto itself
    np.testing.assert_array_equal(np.diag(same.probability.values[:2, :2]), [1.0, 1.0])


@pytest.mark.parametrize("bad", [0.25, np.nan, np.inf])
def test_uncertainty_exponent_refuses_labels_that_are_not_integers(bad):
    # Two basins x < 0.5 and x >= 0.5 labelled 0.25 and `bad`: truncated to int they
    # were one basin (alpha NaN, the warning blaming `epsilons`), or "no attractor".
    def halves(points):
        return np.where(points[:, 0] < 0.5, 0.25, bad)

    with pytest.raises(ValueError, match="`system` must return integer labels"):
        bj.uncertainty_exponent(halves, {"x": (0, 1), "y": (0, 1)}, 200, progress=False)


def _forced(t, y, a):
    return jnp.stack([y[1], -0.5 * y[1] - y[0] + jnp.cos(t)])


FORCED = bj.ODEModel(_forced, ("x", "v"), period=2 * np.pi)
WELL = bj.ODEModel(_double_well, ("x", "v"))


@pytest.mark.parametrize(
    "call, error, words",
    [
        (lambda: bj.fixed_point(WELL, [1.0]), ValueError, "`guess` must be a state of shape"),
        (lambda: bj.fixed_point(WELL, [np.nan, 0.0]), ValueError, "`guess` must be finite"),
        (lambda: bj.fixed_point(WELL, [1.0, 0.0], settings={}), TypeError, "`settings`"),
        (lambda: bj.lyapunov_spectrum(WELL, [1.0, 0.0], blocks=-5), ValueError, "`blocks`"),
        (lambda: bj.lyapunov_spectrum(WELL, [1.0, 0.0], blocks=0), ValueError, "`blocks`"),
        (lambda: bj.lyapunov_spectrum(WELL, [1.0]), ValueError, "`y0` must be a state"),
        (lambda: bj.refine_orbit(FORCED, [0.0, 0.0], time=np.inf), ValueError, "`time`"),
        (lambda: bj.refine_orbit(FORCED, [np.nan, 0.0]), ValueError, "`guess` must be finite"),
        (lambda: bj.refine_orbit(FORCED, [0.0, 0.0], settings={}), TypeError, "`settings`"),
    ],
)
def test_the_linear_tools_name_the_argument_that_is_wrong(call, error, words):
    with pytest.raises(error, match=words):
        call()


def test_the_linear_tools_take_numpy_integers_and_refuse_a_diverging_orbit():
    orbit = bj.refine_orbit(FORCED, [0.0, 1.0], period=np.int64(1))
    assert orbit.converged and orbit.stable
    away = bj.ODEModel(lambda t, y, a: y**2 + 1, ("x", "y"))  # blows up in finite time
    with pytest.raises(ValueError, match="diverged or became non-finite"):
        bj.lyapunov_spectrum(away, [1.0, 1.0], blocks=400)


def test_user_features_are_refused_where_they_would_be_ignored():
    with_features = bj.ODEModel(_double_well, ("x", "v"), features=lambda y, a: y[:1])
    ranges = {"x": (-2, 2), "v": (-2, 2)}
    with pytest.raises(ValueError, match="needs keep_trials=True"):
        bj.basin_stability(with_features, ranges, 10, keep_trials=False)
    res = bj.basin_stability(with_features, ranges, 40, progress=False, linear_stability=False)
    assert res.user_features.shape == (4, 1)  # two wells, then unresolved and diverged
    np.testing.assert_allclose(np.sort(res.user_features.values[:2, 0]), [-1, 1], atol=1e-4)


def test_a_shock_from_an_unstable_equilibrium_is_refused():
    # x' = x - x^3: x = 0 repels; the smallest fatal kick from it is ~0 (found: 8e-25).
    bistable = bj.ODEModel(lambda t, y, a: y - y**3, ("x",))
    with pytest.raises(ValueError, match="not on a stable attractor"):
        bj.minimal_fatal_shock(bistable, [0.0], 1.0)
    fine = bj.minimal_fatal_shock(bistable, [1.0], 2.0)  # from the stable x = 1: the kick
    assert float(fine.size) == pytest.approx(1.0, abs=0.01)  # to x = 0 and just beyond


def test_a_store_whose_creation_failed_on_a_full_disk_is_made_again(tmp_path, monkeypatch):
    import errno
    import os

    model = bj.ODEModel(_double_well, ("x", "v"))
    ranges, path = {"x": (-2, 2), "v": (-2, 2)}, tmp_path / "store"
    real = os.fsync

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)  # the manifest cannot be written
    with pytest.raises(OSError, match="No space left"):
        bj.basin_stability(model, ranges, 20, store=path, progress=False)
    assert not (path / "manifest.json.tmp").exists()
    monkeypatch.setattr(os, "fsync", real)
    # A half-made store (as a crash during creation leaves it) is made again, too.
    (path / "manifest.json.tmp").write_text("{")
    res = bj.basin_stability(model, ranges, 20, store=path, progress=False)
    plain = bj.basin_stability(model, ranges, 20, progress=False)
    np.testing.assert_array_equal(res.label.values, plain.label.values)


def test_compiled_programs_are_released_before_the_memory_maps_run_out(monkeypatch):
    from basinjax import defaults
    from basinjax._run import memory

    if memory.maps() is None:
        pytest.skip("no /proc/self/maps here")
    ranges = {"x": (-2, 2), "v": (-2, 2)}
    models = [
        bj.ODEModel(
            lambda t, y, a, c=c: jnp.stack([y[1], -c * y[1] + y[0] - y[0] ** 3]), ("x", "v")
        )
        for c in (0.31, 0.32, 0.33)
    ]
    for m in models[:2]:
        bj.basin_stability(m, ranges, 16, progress=False, linear_stability=False)
    before = memory.maps()
    monkeypatch.setattr(defaults, "MAP_SHARE", (before - 10) / memory.limit())
    with pytest.warns(RuntimeWarning, match="cleared JAX's compiled programs"):
        res = bj.basin_stability(models[2], ranges, 16, progress=False, linear_stability=False)
    assert memory.maps() < before  # the release took more maps than the run added
    assert list(res.kind.values[:2]) == ["fixed_point", "fixed_point"]


def test_a_kick_onto_the_repeller_is_not_fatal_and_names_come_from_one_run():
    """Issue 22.7: from x = 1 of x' = x - x^3 the basin boundary is x = 0 (a repeller),
    so the smallest fatal kick is 1 + 0 (just past it) and reaches x = -1. A kick of
    exactly 1 lands on the repeller and stays: not fatal (no neighbouring kick does)."""
    bistable = bj.ODEModel(lambda t, y, a: y - y**3, ("x",))
    within = bj.minimal_fatal_shock(bistable, [1.0], 1.0)  # the kick of 1 is the last
    assert np.isinf(float(within.size)) and within.destination.item() == ""
    past = bj.minimal_fatal_shock(bistable, [1.0], 3.0)
    assert 1.0 < float(past.size) < 1.0 + 1e-3
    assert float(past.destination_state.sel(state="x")) == pytest.approx(-1.0, abs=1e-6)
    kicked = 1.0 + past.shock.values  # the same two points, in one run of classify
    here = bj.classify(bistable, np.array([[1.0], kicked]), progress=False)
    names = bj.attractor_names(here)  # one run's names: the same as the result's
    assert [names[k] for k in here.values] == [past.origin.item(), past.destination.item()]


def test_a_reset_of_the_wrong_shape_is_refused_when_the_model_is_made():
    with pytest.raises(ValueError, match=r"`reset` must return the state after the event"):
        bj.ODEModel(lambda t, y, a: y, ("x", "v"), events=lambda y, a: y[:1],
                    reset=lambda y, j, a: y[:1])  # fmt: skip
    with pytest.raises(ValueError, match=r"`reset` failed when called as reset\(y, j, args\)"):
        bj.ODEModel(lambda t, y, a: y, ("x", "v"), events=lambda y, a: y[:1],
                    reset=lambda y, a: y)  # fmt: skip


def _decay_of(dim):
    names = ("x", "v", "w")[:dim]
    return bj.ODEModel(lambda t, y, a: -y, names)


@pytest.mark.parametrize("analysis", ["sweep", "continuation"])
def test_a_factory_that_changes_the_state_is_refused_before_the_first_value_runs(analysis):
    called = []

    def factory(v):
        called.append(v)
        return _decay_of(2 if v < 1.5 else 3)

    with pytest.raises(ValueError, match=r"at r=2 has the state \('x', 'v', 'w'\)"):
        getattr(bj, analysis)(factory, "r", [1.0, 2.0], {"x": (-1, 1), "v": (-1, 1)}, 8,
                              progress=False)  # fmt: skip
    assert called == [1.0, 2.0]  # built, each once, and nothing run (no third build)


def test_a_client_that_is_not_a_dask_client_is_refused():
    with pytest.raises(TypeError, match=r"`client` must be a dask.distributed.Client"):
        bj.basin_stability(_decay_of(2), {"x": (-1, 1), "v": (-1, 1)}, 8, client="tcp://x",
                           progress=False)  # fmt: skip


def test_save_on_a_full_disk_names_the_path_and_keeps_the_old_file(tmp_path, monkeypatch):
    import errno
    import shutil

    from basinjax._io import files

    res = bj.basin_stability(_decay_of(2), {"x": (-1, 1), "v": (-1, 1)}, 8, progress=False)
    path = tmp_path / "r.nc"
    bj.save(res, path)
    old = path.read_bytes()
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(files.shutil, "disk_usage", lambda p: usage._replace(free=100))
    with pytest.raises(OSError, match=r"`path` .*r.nc' was not written: its disk has") as e:
        bj.save(res, path)  # refused before writing
    assert e.value.errno == errno.ENOSPC and path.read_bytes() == old
    free = iter([usage.free, 100])  # room when asked first; the write then fills the disk

    def fail(self, *a, **k):
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(files.shutil, "disk_usage", lambda p: usage._replace(free=next(free)))
    monkeypatch.setattr(xr.Dataset, "to_netcdf", fail)
    with pytest.raises(OSError, match=r"was not written.*NetCDF: HDF error"):
        bj.save(res, path)
    assert path.read_bytes() == old and list(tmp_path.iterdir()) == [path]
