"""Orbit capture (`_run/pilot.py`, `_linear/orbit_capture.py`): a forced model's trials
settled once inside a verified region around a stable periodic orbit.

The truths: the settle test without capture, trial by trial, on the paper's Case 2 and
on a lightly damped forced double well (not designed on: three period-1 orbits and a
period-5 one); and an integration written here in numpy, independent of the engine,
from points inside Case 1's regions.
"""

import math

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import basinjax as bj
from basinjax import defaults
from basinjax._linear import orbit_capture, pilot_orbits
from basinjax._run.pilot import blocks
from basinjax.models import duffing

from .systems import UEDA_RANGES, ueda

N = 2048  # the pilot's 1,024 and as many captured


@pytest.fixture(autouse=True)
def _small_runs_have_a_pilot(monkeypatch):
    """Runs of `N` trials get a pilot (the default asks for 8,192: a policy on cost)."""
    monkeypatch.setattr(defaults, "CAPTURE_MIN_TRIALS", defaults.CAPTURE_PILOT + 1)


def _double_well(t, y, a):
    x, v = y
    return jnp.stack([v, -a["d"] * v + x - x**3 + a["g"] * jnp.cos(a["w"] * t)])


def double_well() -> bj.ODEModel:
    args = {"d": 0.02, "g": 0.1, "w": 1.0}
    return bj.ODEModel(_double_well, ("x", "v"), args=args, period=2 * math.pi, name="double well")


SYSTEMS = {
    # orbit I's trials settle by the test in 248-312 blocks: found from the stopped ones
    "case1": (lambda: bj.models.duffing_pendulum(**duffing.CASES[1]), duffing.PAPER_RANGES),
    "case2": (lambda: bj.models.duffing_pendulum(**duffing.CASES[2]), duffing.PAPER_RANGES),
    "double_well": (double_well, {"x": (-2.0, 2.0), "v": (-2.0, 2.0)}),
}


@pytest.mark.parametrize("name", list(SYSTEMS))
def test_every_trial_gets_the_label_the_settle_test_gives_it(name):
    make, ranges = SYSTEMS[name]
    model = make()
    on = bj.basin_stability(model, ranges, N, seed=3, progress=False)
    off = bj.basin_stability(model, ranges, N, seed=3, progress=False, capture_orbits=False)
    assert on.attrs["capture"].startswith("on")
    assert off.attrs["capture"] == "off: capture_orbits=False"
    assert on.attrs["capture_orbit_count"] >= 2
    # Most trials after the pilot are captured (the rest settled by the test first).
    assert on.attrs["captured"] > 0.5 * (N - defaults.CAPTURE_PILOT)
    np.testing.assert_array_equal(on.label.values, off.label.values)
    assert list(on.attractor.values) == list(off.attractor.values)
    # A trial is captured at a judged block it could not have settled at before: never
    # later than the test; the uncaptured and the pilot's trials that finished within
    # its limit exactly as without; the pilot's others integrated again, and captured.
    assert np.all(on.blocks.values <= off.blocks.values)
    pilot, limit = slice(0, defaults.CAPTURE_PILOT), blocks(model.settings or bj.Settings())
    within = off.blocks.values[pilot] <= limit
    np.testing.assert_array_equal(on.blocks.values[pilot][within], off.blocks.values[pilot][within])
    later = on.blocks.values[pilot][~within] < off.blocks.values[pilot][~within]
    assert np.any(~within) and np.sum(later) > 0.5 * np.sum(~within)
    assert np.sum(on.blocks.values < off.blocks.values) == on.attrs["captured"]


# --- Case 1's regions, followed by an integration of their own ------------------------


def _case1_numpy(t, y, p):
    """Brzeski et al. (2018), Eq. 7, in numpy (rows of states)."""
    x, phi, xd, phid = y.T
    s, c = np.sin(phi), np.cos(phi)
    r1 = p["f"] * np.cos(p["omega"] * t) + p["a"] * phid**2 * c - x - p["b"] * x**3 - p["c"] * xd
    r2 = -p["d"] * s - p["h"] * phid
    det = 1 - p["a"] * s * s
    return np.stack([xd, phid, (r1 + p["a"] * s * r2) / det, (r2 + s * r1) / det], axis=1)


def _periods(y, p, periods: int, steps: int):
    """Classical RK4, `steps` a forcing period, from phase 0: the state each period."""
    h = 2 * math.pi / p["omega"] / steps
    out = []
    for k in range(periods * steps):
        t = k * h
        k1 = _case1_numpy(t, y, p)
        k2 = _case1_numpy(t + h / 2, y + h / 2 * k1, p)
        k3 = _case1_numpy(t + h / 2, y + h / 2 * k2, p)
        k4 = _case1_numpy(t + h, y + h * k3, p)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (k + 1) % steps == 0:
            out.append(y.copy())
    return np.array(out)


def _captured_regions(monkeypatch, model, ranges):
    """The `Capture` a run's pilot built (read as `regions` returns it)."""
    seen = {}
    original = orbit_capture.regions

    def spy(*args, **kwargs):
        seen["cap"], seen["about"] = original(*args, **kwargs)
        return seen["cap"], seen["about"]

    monkeypatch.setattr(orbit_capture, "regions", spy)
    bj.basin_stability(model, ranges, defaults.CAPTURE_PILOT + 64, seed=0, progress=False,
                       linear_stability=False)  # fmt: skip
    return seen["cap"]


def _wrapped(d):
    return np.where(np.arange(4) == 1, (d + np.pi) % (2 * np.pi) - np.pi, d)  # phi


def test_states_in_a_region_stay_in_it_and_converge_to_its_orbit(monkeypatch):
    model = bj.models.duffing_pendulum(**duffing.CASES[1])
    cap = _captured_regions(monkeypatch, model, duffing.PAPER_RANGES)
    used = np.flatnonzero(np.asarray(cap.level) > 0)
    period = np.asarray(cap.features.disc["period"])[used]
    assert sorted(period) == [1, 2, 2]  # I (period 1) and II (period 2: two points)
    rng = np.random.default_rng(7)
    starts, centre, metric, level = [], [], [], []
    for k in used:  # 64 points uniform in each ellipsoid V < level: u^(1/dim) radii
        u = rng.normal(size=(64, 4))
        u *= rng.random((64, 1)) ** 0.25 / np.linalg.norm(u, axis=1, keepdims=True)
        L = np.linalg.cholesky(np.asarray(cap.metric[k]))
        starts.append(cap.centre[k] + np.linalg.solve(L.T, u.T).T * math.sqrt(cap.level[k]))
        centre += [cap.centre[k]] * 64
        metric += [cap.metric[k]] * 64
        level += [cap.level[k]] * 64
    steps = (model.settings or bj.Settings()).steps_per_period
    path = _periods(np.concatenate(starts), model.args, 240, steps)  # 240: P divides it
    d = _wrapped(path - np.asarray(centre)[None])
    V = np.einsum("tli,lij,tlj->tl", d, np.asarray(metric), d)
    # A region is checked on Phi^L, L = P or a multiple of P up to CAPTURE_MAP_PERIODS
    # = 8: here I (P = 1) has L = 1 or 8, II (P = 2, contracting by 0.749 in 2 periods,
    # under CAPTURE_CONTRACTION) L = 2; each divides 8: inside again every 8 periods.
    assert defaults.CAPTURE_MAP_PERIODS == 8 and defaults.CAPTURE_CONTRACTION >= 0.75
    back = np.broadcast_to((np.arange(1, 241) % 8 == 0)[:, None], V.shape)
    assert np.all(V[back] < np.broadcast_to(np.asarray(level), V.shape)[back])
    assert np.max(np.abs(d[-1])) < 1e-4  # converged to the centre


def test_a_run_with_a_pilot_is_the_same_on_one_worker_on_two_and_in_small_queues():
    model = bj.models.duffing_pendulum(**duffing.CASES[1])
    n = defaults.CAPTURE_PILOT + 300
    one = bj.basin_stability(model, duffing.PAPER_RANGES, n, seed=5, progress=False, workers=1,
                             linear_stability=False)  # fmt: skip
    two = bj.basin_stability(model, duffing.PAPER_RANGES, n, seed=5, progress=False, workers=2,
                             linear_stability=False)  # fmt: skip
    small = bj.basin_stability(model, duffing.PAPER_RANGES, n, seed=5, progress=False,
                               lanes=64, chunk_size=128, linear_stability=False)  # fmt: skip
    assert one.attrs["captured"] > 0
    for v in ("label", "blocks", "status"):
        np.testing.assert_array_equal(one[v].values, two[v].values, err_msg=v)
        np.testing.assert_array_equal(one[v].values, small[v].values, err_msg=v)


def test_the_capture_says_when_it_is_off_and_why():
    chaotic = bj.basin_stability(ueda(), UEDA_RANGES, defaults.CAPTURE_PILOT + 64, seed=0,
                                 progress=False, linear_stability=False)  # fmt: skip
    assert chaotic.attrs["capture"].startswith("off: no stable periodic orbit")
    assert chaotic.attrs["captured"] == 0
    few = bj.basin_stability(double_well(), {"x": (-1, 1), "v": (-1, 1)}, 300, progress=False)
    assert few.attrs["capture"] == f"off: fewer than {defaults.CAPTURE_MIN_TRIALS:,} trials"
    autonomous = bj.basin_stability(bj.ODEModel(lambda t, y, a: -y, ("x",)), {"x": (-1, 1)}, 64,
                                    progress=False)  # fmt: skip
    assert "capture" not in autonomous.attrs
    case1 = bj.models.duffing_pendulum(**duffing.CASES[1])
    assert orbit_capture.usable(case1, bj.Settings()) is None
    adaptive = bj.Settings(
        solver=diffrax.Tsit5(), stepsize_controller=diffrax.PIDController(rtol=1e-6, atol=1e-8)
    )
    assert orbit_capture.usable(case1, adaptive) == "off: adaptive steps"
    bell = bj.models.church_bell()  # autonomous, with impacts
    assert orbit_capture.usable(bell, bj.Settings()) == "off: only forced ODE models"
    with pytest.raises(TypeError, match="capture_orbits"):
        bj.basin_stability(double_well(), {"x": (-1, 1), "v": (-1, 1)}, 10, capture_orbits="yes")


def test_a_run_with_a_pilot_resumes_from_its_store_identically(tmp_path, monkeypatch):
    """Parts of the pilot and of the rest deleted: the resumed run integrates the pilot
    again (its stored trials are not taken twice) and gives the same result."""
    from basinjax._io.store import Store

    monkeypatch.setattr(Store, "compact", lambda self: None)  # the parts as written
    model = bj.models.duffing_pendulum(**duffing.CASES[1])
    n = defaults.CAPTURE_PILOT + 300
    run = lambda: bj.basin_stability(model, duffing.PAPER_RANGES, n, seed=9, progress=False,  # noqa: E731
                                     store=tmp_path / "s", linear_stability=False)  # fmt: skip
    full = run()
    assert full.attrs["captured"] > 0
    parts = sorted((tmp_path / "s").glob("part-*.npz"), key=lambda p: p.stat().st_mtime)
    assert len(parts) >= 2
    for part in (parts[0], parts[-1]):  # the pilot's, and one of the rest
        part.unlink()
        with pytest.warns(UserWarning, match="integrated again"):
            resumed = run()
        for v in ("label", "blocks", "status"):
            np.testing.assert_array_equal(resumed[v].values, full[v].values, err_msg=v)
        assert resumed.attrs["capture"] == full.attrs["capture"]
        assert resumed.attrs["captured"] == full.attrs["captured"]


def test_the_pilot_s_trials_are_taken_in_index_order_whatever_order_they_finished_in():
    """The regions are built from the pilot's rows in order (the first trial of an
    orbit owns it; the tries are capped): that order must not be the finishing order,
    which depends on the workers, lanes and queues."""
    from basinjax._engine.pool import Finished
    from basinjax._run import pilot

    rng = np.random.default_rng(0)
    idx = rng.permutation(40).astype(np.int32)
    parts = [
        Finished(idx=i, status=i % 3, blocks=i + 48, features={"f": i * 0.5},
                 final=i[:, None] * 1.0, count=np.int32(len(i)))
        for i in np.array_split(idx, 5)
    ]  # fmt: skip
    rows = pilot._joined(parts[::-1])
    np.testing.assert_array_equal(rows.idx, np.arange(40))
    np.testing.assert_array_equal(rows.blocks, np.arange(40) + 48)
    np.testing.assert_array_equal(rows.features["f"], np.arange(40) * 0.5)
    assert int(rows.count) == 40


def _forced_linear(t, y, a):
    x, v = y
    return jnp.stack([v, -a["c"] * v - a["k"] * x + a["F"] * jnp.cos(t)])


def test_stopped_trials_on_one_slow_orbit_give_that_orbit_once():
    """x'' + c x' + 4 x = F cos t: one periodic orbit, known in closed form, whose
    multipliers have modulus exp(-c pi) = 0.98 a period; states 0.05-0.24 from it
    (beyond `CAPTURE_NEAR` of one another) as the pilot's stopped trials."""
    c, k, F = -math.log(0.98) / math.pi, 4.0, 0.3
    model = bj.ODEModel(_forced_linear, ("x", "v"), args={"c": c, "k": k, "F": F},
                        period=2 * math.pi, name="forced linear")  # fmt: skip
    s = model.settings or bj.Settings()
    A, delta = F / math.hypot(k - 1, c), math.atan2(c, k - 1)
    orbit = np.array([A * math.cos(delta), A * math.sin(delta)])  # x_p(t) = A cos(t - delta)
    rng = np.random.default_rng(1)
    u = rng.normal(size=(21, 2))
    Y = orbit + np.linspace(0.05, 0.24, 21)[:, None] * u / np.max(np.abs(u), axis=1, keepdims=True)
    phi = orbit_capture._Map(model, s, orbit_capture._rows(2))
    with jax.enable_x64(True):
        found = pilot_orbits.from_stopped(model, s, phi, Y, [])
        again = pilot_orbits._least(model, s, phi, pilot_orbits._orbit(model, s, phi, orbit, 2))
    assert len(found) == 1 and len(found[0].points) == 1
    # RK4 at 64 steps a period: the discrete orbit is within ~1e-7 of the exact one.
    np.testing.assert_allclose(found[0].points[0], orbit, atol=1e-6)
    assert abs(found[0].rho - 0.98) < 1e-3
    assert len(again[0]) == 1  # found at twice its period, refined at its own
    np.testing.assert_allclose(again[0][0], found[0].points[0], atol=1e-9)


def test_a_run_with_a_pilot_on_a_dask_cluster_is_the_local_run():
    distributed = pytest.importorskip("dask.distributed")
    model = bj.models.duffing_pendulum(**duffing.CASES[1])
    kw = {"seed": 5, "progress": False, "linear_stability": False}
    n = defaults.CAPTURE_PILOT + 300
    local = bj.basin_stability(model, duffing.PAPER_RANGES, n, **kw)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as cluster,  # fmt: skip
        distributed.Client(cluster) as client,
    ):
        remote = bj.basin_stability(model, duffing.PAPER_RANGES, n, client=client, **kw)
    assert local.attrs["captured"] > 0
    for v in ("label", "blocks", "status"):
        np.testing.assert_array_equal(remote[v].values, local[v].values, err_msg=v)
    assert remote.attrs["capture"] == local.attrs["capture"]
