"""Behaviour unchanged, bit for bit: fixed runs against the golden files recorded
before the house was restructured (issue #20; `tests/golden/runs.py` records them).

Every variable, coordinate and attribute recorded must come back identical (package
versions aside); a variable or attribute added since (a new setting's provenance) may
be there too. The words that describe a variable for people (`long_name`, `comment`)
may be reworded (a new status code is documented in `status`'s long_name); its values
and every other attribute may not.
"""

import pytest
import xarray as xr

from .golden import runs

WORDS = ("long_name", "comment")


@pytest.mark.parametrize("name", list(runs.RUNS))
def test_golden_run_is_unchanged(name, tmp_path):
    with xr.open_dataset(runs.path(name)) as f:
        golden = f.load()
    now = runs.comparable(runs.RUNS[name]())
    missing = set(golden.variables) - set(now.variables)
    assert not missing, f"{name}: variables gone: {sorted(missing)}"
    now = now[list(golden.data_vars)]
    for mine, theirs in [(now, golden)] + [(now[v], golden[v]) for v in golden.variables]:
        gone = set(theirs.attrs) - set(mine.attrs)
        assert not gone, f"{name}: attributes gone: {sorted(gone)}"
        mine.attrs = {k: theirs.attrs[k] if k in WORDS else mine.attrs[k] for k in theirs.attrs}
    # Through netCDF, as the golden file went: the same encoding of strings and bools.
    now.to_netcdf(tmp_path / "now.nc")
    with xr.open_dataset(tmp_path / "now.nc") as f:
        xr.testing.assert_identical(f.load(), golden)
