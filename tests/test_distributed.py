"""A Dask LocalCluster with two workers gives the same result as a local run."""

import pytest
import xarray as xr

import basinjax as bj
from basinjax.models.pendulum import PAPER_RANGES

distributed = pytest.importorskip("dask.distributed")


def test_local_cluster_matches_local_run():
    model = bj.models.driven_pendulum()
    kw = {"seed": 13, "progress": False, "chunk_size": 128, "lanes": 32}
    local = bj.basin_stability(model, PAPER_RANGES, 600, **kw)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        remote = bj.basin_stability(model, PAPER_RANGES, 600, client=client, **kw)
        assert len(client.scheduler_info()["workers"]) == 2
    xr.testing.assert_identical(remote, local)
