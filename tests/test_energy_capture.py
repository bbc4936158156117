"""The energy capture of a swing network (`_linear/energy.py`): a state inside it
stays near the synchronous state and returns to it.

Truths: the barrier against a brute-force minimum of the potential over every face of
the region's box (scipy's SLSQP from many starts, the potential written here from the
swing equation, P . phi summed over the nodes, not the edges); the region's test
against that energy on states built as lifts (so winding is known); and the run
without the energy region, trial by trial: the same attractor for every trial, fewer
blocks for those that return.
"""

import math

import numpy as np
import pytest
import scipy.optimize

import basinjax as bj
import basinjax._linear.capture as capture
from basinjax._engine.capture import in_energy
from basinjax._linear.energy import certificate

from .test_network import EDGES, FAST, POWER, K, N, _adjacency

ALPHA = 0.1


def _model():
    return bj.models.network(_adjacency(), power=POWER, coupling=K, damping=ALPHA)


def _potential(phi):
    """U(phi) = -sum_i P_i phi_i - sum over the edges of K cos(phi_i - phi_j)."""
    return -POWER @ phi - K * sum(math.cos(phi[i] - phi[j]) for i, j in EDGES)


def _energy(y):
    return 0.5 * float(y[N:] @ y[N:]) + _potential(y[:N])


def _region():
    model = _model()
    x = np.asarray(bj.models.synchronous_state(model).state)
    energy, about = certificate(model, x, np.float64)
    assert about["capture_energy"] == "on", about
    return model, x, energy, about


def test_the_barrier_is_below_the_potential_everywhere_on_the_boundary():
    _, x, energy, about = _region()
    gamma, barrier = about["capture_energy_gamma"], about["capture_energy_barrier"]
    phi_star = x[:N] - x[0]
    u_star = _potential(phi_star)
    assert abs(_energy(x) - (about["capture_energy_level"] - barrier / 2)) < 1e-9
    lowest = np.inf
    rng = np.random.default_rng(0)
    for e, (i, j) in enumerate(EDGES):
        for sign in (1.0, -1.0):
            cons = [{"type": "eq", "fun": lambda p, i=i, j=j, s=sign: _diff(p, i, j) - s * gamma}]
            cons += [{"type": "ineq", "fun": lambda p, a=a, b=b: gamma - abs(_diff(p, a, b))}
                     for f, (a, b) in enumerate(EDGES) if f != e]  # fmt: skip
            found = []
            for _ in range(8):
                start = phi_star[1:] + rng.uniform(-0.5, 0.5, N - 1)
                fit = scipy.optimize.minimize(
                    lambda p: _potential(np.r_[0.0, p]), start, constraints=cons,
                    method="SLSQP", options={"ftol": 1e-12, "maxiter": 500},
                )  # fmt: skip
                found += [fit.fun - u_star] if fit.success else []
            assert found, (e, sign)  # every face minimised, from at least one start
            lowest = min(lowest, *found)
    assert barrier > 0 and lowest >= barrier - 1e-9, (lowest, barrier)
    assert lowest < 20 * barrier  # a bound, not a vacuous one


def _diff(p, i, j):
    phi = np.r_[0.0, p]
    return phi[i] - phi[j]


def test_the_engines_test_is_the_energy_below_the_level_near_and_unwound():
    _, x, energy, about = _region()
    level, gamma = about["capture_energy_level"], about["capture_energy_gamma"]
    rng = np.random.default_rng(1)
    lifts = np.tile(x, (400, 1))
    lifts[:, :N] += rng.uniform(-0.2, 0.2, (400, N))
    lifts[:, N:] = rng.uniform(-0.5, 0.5, (400, N))
    d = np.array([[s[i] - s[j] for i, j in EDGES] for s in lifts])
    want = np.array([_energy(s) < level for s in lifts]) & (np.abs(d) < gamma).all(axis=1)
    states = lifts.copy()  # the same states on the torus, each phase 2 pi k away
    states[:, :N] += rng.integers(-2, 3, (400, N)) * 2 * np.pi
    got = np.asarray(in_energy(energy, states))
    assert 0.1 < got.mean() < 0.9
    np.testing.assert_array_equal(got, want)


def test_a_state_that_winds_around_a_cycle_is_not_in_the_region():
    """A ring of 8 turned once around: every difference pi/4, below gamma, but their
    sum is 2 pi, which no lift near the synchronous state has; alternating +-pi/4
    (sum 0) is unwound. The energy level is lifted out of the way."""
    A = np.zeros((8, 8))
    i = np.arange(8)
    A[i, (i + 1) % 8] = A[(i + 1) % 8, i] = 1.0
    ring = bj.models.network(A, power=0.2 * (-1.0) ** i, coupling=8.0)
    x = np.asarray(bj.models.synchronous_state(ring).state)
    energy, about = certificate(ring, x, np.float64)
    assert about["capture_energy_gamma"] > np.pi / 4
    energy = energy._replace(level=np.asarray(np.inf))
    twisted = np.r_[i * np.pi / 4, np.zeros(8)]
    unwound = np.r_[np.cumsum(np.r_[0.0, np.pi / 4 * (-1.0) ** i[:-1]]), np.zeros(8)]
    got = np.asarray(in_energy(energy, np.stack([twisted, unwound])))
    np.testing.assert_array_equal(got, [False, True])


def test_no_energy_region_where_the_network_has_no_energy_function():
    A = _adjacency()
    kuramoto = bj.models.network(A, "kuramoto", frequency=POWER / 4, coupling=2.0)
    theta = np.asarray(bj.models.synchronous_state(kuramoto).state)
    assert certificate(kuramoto, theta, np.float64)[0] is None
    directed = A.copy()
    directed[0, 4] = 0.5  # node 0 feels the dead end at half the weight it is felt
    grid = bj.models.network(directed, power=POWER, coupling=K)
    energy, about = certificate(grid, np.zeros(2 * N), np.float64)
    assert energy is None and "undirected" in about["capture_energy"]
    undamped = bj.models.network(A, power=POWER, coupling=K, damping=np.r_[0.0, [ALPHA] * 4])
    energy, about = certificate(undamped, np.zeros(2 * N), np.float64)
    assert energy is None and "damping" in about["capture_energy"]
    signed = A.copy()
    signed[1, 2] = signed[2, 1] = -0.5  # U is not convex across a repelling line
    energy, about = certificate(bj.models.network(signed, power=POWER, coupling=K),
                                np.zeros(2 * N), np.float64)  # fmt: skip
    assert energy is None and "weight" in about["capture_energy"]


def test_a_twisted_reference_state_has_no_energy_region():
    """A ring of 10 without powers: the twisted state (phi_k = 2 pi k / 10) is a stable
    fixed point with every difference below pi/2, but it winds once around the ring;
    the region built around it would hold the untwisted synchronous state."""
    A = np.zeros((10, 10))
    i = np.arange(10)
    A[i, (i + 1) % 10] = A[(i + 1) % 10, i] = 1.0
    ring = bj.models.network(A, power=np.zeros(10), coupling=1.0)
    twisted = np.r_[2 * np.pi * i / 10, np.zeros(10)]
    energy, about = certificate(ring, twisted, np.float64)
    assert energy is None and "winds" in about["capture_energy"]
    assert certificate(ring, np.zeros(20), np.float64)[0] is not None


def test_single_node_runs_with_the_energy_region_end_the_same_in_fewer_blocks(monkeypatch):
    model = _model()
    sync = bj.models.synchronous_state(model)
    ranges = {"phi": (-math.pi, math.pi), "w": (-15.0, 15.0)}
    kw = dict(seed=4, progress=False, nodes=[0, 4], **FAST)
    on = bj.single_node_basin_stability(model, sync, ranges, 48, **kw)
    monkeypatch.setattr(capture, "certificate", lambda *a: (None, {"capture_energy": "off"}))
    off = bj.single_node_basin_stability(model, sync, ranges, 48, **kw)
    assert on.attrs["capture_energy"] == "on" and off.attrs["capture_energy"] == "off"
    name = lambda r: np.asarray(r.attractor.values)[r.label.values]  # noqa: E731
    np.testing.assert_array_equal(name(on), name(off))
    assert (on.blocks.values <= off.blocks.values).all()
    back = name(on) == on.attrs["synchronous"]
    assert back.sum() > 20
    assert on.blocks.values[back].mean() < 0.8 * off.blocks.values[back].mean()
    np.testing.assert_array_equal(on.blocks.values[~back], off.blocks.values[~back])


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_the_region_comes_in_the_runs_dtype(dtype):
    model, x, _, _ = _region()
    energy, _ = certificate(model, x, dtype)
    assert energy.weight.dtype == dtype and energy.src.dtype == np.int32
