"""Unresolved trials placed on known irregular attractors by proximity (issue #21,
point 3): a trial whose statistics have not converged by `max_blocks`, but which is
within the attractor's own scale of its point cloud for a whole window, is on it.

The budget is cut to just above the irregular-motion window (max_blocks = 1,500 of
the default 3,000) so that many chaotic trials end unconverged: the slow-mixing case
in miniature. Truths: at r = 28 the chaotic attractor is Lorenz's only attractor
(C+- are unstable for r > 24.74), and the trials are run again with four times the
budget for the settle test to decide; at r = 24.5, where C+- are stable too, some of
the unconverged trials near the chaotic set fall to C+- later, which proximity's own
check sees, so it places none. (An independent integration from the initial
conditions cannot check a single trial: chaotic trajectories from one point under two
integrators part within ~40 time units.)
"""

import jax
import numpy as np
import pytest

import basinjax as bj
from basinjax._run import probes
from basinjax._status import Status

from .systems import LORENZ_RANGES, lorenz

BUDGET = 1500


def test_unconverged_trials_on_the_only_attractor_are_put_on_it():
    res = bj.basin_stability(lorenz(28.0), LORENZ_RANGES, 200, seed=1, max_blocks=BUDGET,
                             progress=False)  # fmt: skip
    assert list(res.attractor.values) == ["C", "unresolved", "diverged"]
    near = res.status.values == Status.NEAR
    assert near.sum() >= 20  # they had not converged: the case this is for
    assert (res.label.values[near] == 0).all()
    assert float(res.probability.sel(attractor="unresolved")) <= 0.01
    assert "hint" not in res.attrs or "proximity" not in res.attrs["hint"]


def test_proximity_checks_itself_and_refuses_where_trials_near_the_set_leave_it():
    # At r = 24.5 C+- are stable and their basins reach into the chaotic set: of the
    # trials that end the cut budget unconverged within C's scale, some fall to C+-
    # later (measured: 14 of 75 within 12,000 blocks). Proximity runs a few of them
    # again with 4x the budget, sees that, and places none.
    model = lorenz(24.5)
    with pytest.warns(RuntimeWarning, match="settled elsewhere"):
        res = bj.basin_stability(model, LORENZ_RANGES, 200, seed=1, max_blocks=BUDGET,
                                 progress=False)  # fmt: skip
    assert not (res.status.values == Status.NEAR).any()
    assert "C: " in res.attrs["hint"] and "none was placed on it by proximity" in res.attrs["hint"]
    # The check is right: the same trials, with four times the budget and proximity
    # off, are decided by the settle test, and some of them end at a fixed point.
    unresolved = np.flatnonzero(res.status.values == Status.UNRESOLVED)
    y0 = np.stack([res[a].values[unresolved] for a in ("x", "y", "z")], axis=1)
    s = model.settings.replace(max_blocks=4 * BUDGET, proximity=False, linear_stability=False)
    with jax.enable_x64(True):
        out = probes.run(model, s, y0)
    kinds = [str(out.descs[k]["kind"]) for k in out.label[out.status == Status.SETTLED]]
    assert "fixed_point" in kinds
