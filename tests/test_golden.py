"""Behaviour unchanged, bit for bit: fixed runs against the golden files recorded
before the house was restructured (issue #20; `tests/golden/runs.py` records them).

Every variable, coordinate and attribute recorded must come back identical (package
versions aside); a variable or attribute added since (a new setting's provenance) may
be there too. The words that describe a variable for people (`long_name`, `comment`)
may be reworded (a new status code is documented in `status`'s long_name); its values
and every other attribute may not.

Bit for bit holds on the kind of CPU the files were recorded on (AVX-512). On another
(an AVX2 AMD EPYC was lent on 2026-12-21) the values that dense linear algebra computes
(eigenvalues, Floquet multipliers, Lyapunov exponents by QR, Newton's least-squares
residual, the fits of the uncertainty exponent) come back within ~1e-15 absolute, not
identical: numpy's and scipy's OpenBLAS picks its kernels by CPU. There those
variables are compared to within `LAPACK_RTOL` / `LAPACK_ATOL`, everything else (labels,
counts, states, kinds, every attribute) still exactly.
"""

import pathlib

import numpy as np
import pytest
import xarray as xr

from .golden import runs

WORDS = ("long_name", "comment")
RECORDED_ON = "avx512f"  # the CPU flag of the machine the golden files were recorded on
LAPACK = ("eigenvalue_", "multiplier_", "lyapunov_", "newton_residual", "alpha", "local_alpha",
          "chi2_per_dof", "fit_pvalue", "dimension")  # fmt: skip
LAPACK_RTOL, LAPACK_ATOL = 1e-12, 1e-13  # measured off the recording CPU: <= 2.5e-15 absolute


def _recording_cpu() -> bool:
    cpuinfo = pathlib.Path("/proc/cpuinfo")
    return cpuinfo.exists() and RECORDED_ON in cpuinfo.read_text().split()


def _lapack_close(now: xr.Dataset, golden: xr.Dataset) -> tuple[xr.Dataset, xr.Dataset]:
    """The two with the linear-algebra variables compared (close) and then dropped."""
    names = [v for v in golden.data_vars if str(v).startswith(LAPACK)]
    for v in names:
        np.testing.assert_allclose(now[v].values, golden[v].values, rtol=LAPACK_RTOL,
                                   atol=LAPACK_ATOL, err_msg=v)  # fmt: skip
    return now.drop_vars(names), golden.drop_vars(names)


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
        now = f.load()
    if not _recording_cpu():
        now, golden = _lapack_close(now, golden)
    xr.testing.assert_identical(now, golden)
