"""`precision=` with `store=` and `client=` (issue 23, item 1): a run interrupted after
its first look and resumed from the store equals the run never interrupted, looks and
all; on a Dask cluster it equals the local run."""

import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr

import basinjax as bj
from basinjax._run import precision as rule

RANGES = {"x": (-2.0, 2.0), "v": (-2.0, 2.0)}
KW = {"progress": False, "linear_stability": False, "seed": 5}
TARGET = 0.03  # stops at the second look (n = 2,000) for shares near 1/2


def _well(t, y, a):
    return jnp.stack([y[1], -0.5 * y[1] + y[0] - y[0] ** 3])


MODEL = bj.ODEModel(_well, ("x", "v"), name="double well")


def _same(a: xr.Dataset, b: xr.Dataset) -> None:
    for v in ("count", "probability", "ci_low", "ci_high", "label", "status", "blocks", "x", "v"):
        xr.testing.assert_identical(a[v], b[v])
    for k in ("n", "looks", "precision_reached", "confidence_per_look"):
        assert a.attrs[k] == b.attrs[k], k


def test_an_interrupted_precise_run_resumes_to_the_uninterrupted_result(tmp_path, monkeypatch):
    # Small queues: the second look's 1,000 trials in eight, so that an interrupt
    # leaves some of them to the resumed run (a worker's current call is salvaged).
    kw = {**KW, "lanes": 64, "chunk_size": 128}
    plain = bj.basin_stability(MODEL, RANGES, 8000, precision=TARGET, **kw)
    assert plain.attrs["looks"] == 2 and plain.attrs["n"] == 2000  # the case meant
    real, writes = rule.Upto.write, []

    def crash_in_the_second_look(self, out):
        real(self, out)
        if self.n > rule.looks(1000, 8000)[0] and int(out.count):  # a write with trials
            writes.append(1)
            if len(writes) == 2:
                raise KeyboardInterrupt  # after some of the second look's trials are on disk

    monkeypatch.setattr(rule.Upto, "write", crash_in_the_second_look)
    with pytest.raises(KeyboardInterrupt):
        bj.basin_stability(MODEL, RANGES, 8000, precision=TARGET, store=tmp_path / "s", **kw)
    monkeypatch.setattr(rule.Upto, "write", real)
    stored = bj._io.store.stored_trials(tmp_path / "s")
    assert 1000 < stored < 2000, stored  # the first look and part of the second
    resumed = bj.basin_stability(MODEL, RANGES, 8000, precision=TARGET, store=tmp_path / "s", **kw)
    _same(resumed, plain)
    assert bj._io.store.stored_trials(tmp_path / "s") == 2000  # nothing past the stop


def test_a_look_reads_only_the_trials_below_its_n(tmp_path):
    """A store that holds 3,000 trials (a plain run's) serves a precise run whose rule
    stops at 2,000: the looks count the first 1,000 and 2,000 only."""
    bj.basin_stability(MODEL, RANGES, 8000, store=tmp_path / "s", **{**KW, "lanes": 64})
    precise = bj.basin_stability(MODEL, RANGES, 8000, precision=TARGET, store=tmp_path / "s",
                                 **{**KW, "lanes": 64})  # fmt: skip
    plain = bj.basin_stability(MODEL, RANGES, 8000, precision=TARGET, **{**KW, "lanes": 64})
    _same(precise, plain)
    np.testing.assert_array_equal(precise.trial.values, np.arange(2000))


def test_a_precise_run_on_a_cluster_equals_the_local_one():
    distributed = pytest.importorskip("dask.distributed")
    local = bj.basin_stability(MODEL, RANGES, 8000, precision=TARGET, **KW)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = bj.basin_stability(MODEL, RANGES, 8000, precision=TARGET, client=client, **KW)
    _same(remote, local)
