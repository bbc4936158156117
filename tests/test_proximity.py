"""Unresolved trials placed on known irregular attractors by proximity (issue #21,
point 3): a trial whose statistics have not converged by `max_blocks`, but which is
within the attractor's own scale of its point cloud for a whole window, is on it.

The budget is cut to just above the irregular-motion window (max_blocks = 1,500 of
the default 3,000) so that many chaotic trials end unconverged: the slow-mixing case
in miniature. Truths: at r = 28 the chaotic attractor is Lorenz's only attractor
(C+- are unstable for r > 24.74), and the trials are run again with four times the
budget for the settle test to decide; at r = 24.5, where C+- are stable too, some of
the unconverged trials fall to C+- later: proximity places none of those (they are
outside the cloud's scale), and its own check refuses candidates that do leave.
(An independent integration from the initial
conditions cannot check a single trial: chaotic trajectories from one point under two
integrators part within ~40 time units.)
"""

import jax
import numpy as np

import basinjax as bj
from basinjax._run import probes, proximity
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


def test_at_r_24_5_the_trials_placed_stay_on_the_set_and_those_that_leave_are_not_placed():
    # At r = 24.5 C+- are stable and their basins reach into the chaotic set: of the
    # trials that end the cut budget unconverged, some fall to C+- later (measured: 14
    # of 73 within 6,000 blocks). The truth, trial by trial: the same trials with four
    # times the budget and proximity off, decided by the settle test. Every trial
    # proximity placed is still irregular there, and every one that reaches a fixed
    # point there was left unresolved (ninth session: 59 placed, those 14 left).
    model = lorenz(24.5)
    res = bj.basin_stability(model, LORENZ_RANGES, 200, seed=1, max_blocks=BUDGET,
                             progress=False, diagnose=False)  # fmt: skip
    near = res.status.values == Status.NEAR
    unresolved = res.status.values == Status.UNRESOLVED
    assert near.sum() >= 20 and unresolved.sum() >= 5
    pending = np.flatnonzero(near | unresolved)
    y0 = np.stack([res[a].values[pending] for a in ("x", "y", "z")], axis=1)
    s = model.settings.replace(max_blocks=4 * BUDGET, proximity=False, linear_stability=False)
    with jax.enable_x64(True):
        out = probes.run(model, s, y0)
    kind = np.array([str(out.descs[k]["kind"]) if k >= 0 else "" for k in out.label])
    to_fixed_point = (out.status == Status.SETTLED) & (kind == "fixed_point")
    assert to_fixed_point.any()
    assert not (to_fixed_point & near[pending]).any()  # none placed that leaves the set
    assert (kind[near[pending]] == "irregular").all()


def test_proximity_refuses_where_its_candidates_later_leave_the_set():
    """The self-check itself: candidates of which some settle on C+- when run with 4x
    the budget are refused, with the reason."""
    model = lorenz(24.5)
    res = bj.basin_stability(model, LORENZ_RANGES, 200, seed=1, max_blocks=BUDGET,
                             progress=False, diagnose=False)  # fmt: skip
    left = np.flatnonzero(res.status.values == Status.UNRESOLVED)
    y0 = np.stack([res[a].values[left] for a in ("x", "y", "z")], axis=1)
    s = model.settings.replace(max_blocks=BUDGET)
    rep = res.representative.sel(attractor="C").values[None]
    with jax.enable_x64(True):
        _, points = proximity.block_ends(model, s, rep, bj.defaults.PROXIMITY_BLOCKS)
        reason = proximity._checked(model, s, y0, proximity._cloud(points[0], s.window))
    assert reason is not None and "settled elsewhere" in reason, reason
