"""The orbits a pilot found (`_run/pilot.py`), refined by Newton for their capture regions.

Two sources: the pilot's trials the settle test settled on a periodic orbit (each
orbit refined from the first of its trials, whose features its trials get), and its
trials stopped at the pilot's block limit that come back near their state after P
forcing periods (slowly approaching a period-P orbit: refined from their last state,
the orbit's own point then settled by the engine for the features). `phi` is the
stroboscopic map of `orbit_capture` (the run's own step, in float64).
"""

from typing import NamedTuple

import numpy as np

from .. import defaults
from .._identify.record import Layout
from .._model import ODEModel
from .._settings import Settings
from . import floquet


def _orbit_points(phi, orbit) -> tuple[list, list]:
    """The orbit's P points on the section and the Floquet matrix of Phi^P at each."""
    P, dim = orbit.period, len(orbit.state)
    points, steps = [np.asarray(orbit.state)], []
    for _ in range(P):  # dPhi at each point, and the next point
        core, s = phi.floquet
        z, D, _, _ = floquet._forced_period(core, s.engine, points[-1], points[-1], np.eye(dim))
        steps.append(np.asarray(D))
        points.append(phi.lay.wrap(np.asarray(z)))
    floquets = []
    for j in range(P):
        M = np.eye(dim)
        for i in range(P):
            M = steps[(j + i) % P] @ M
        floquets.append(M)
    return points[:P], floquets


def _distance(lay: Layout, Y: np.ndarray, points: list) -> np.ndarray:
    """Each row of `Y` (row, state): its distance to the nearest of `points` (max
    over coordinates, angles wrapped)."""
    return np.min([np.max(np.abs(lay.wrap(Y - x)), axis=1) for x in points], axis=0)


def _returns(phi, Y: np.ndarray, max_period: int) -> tuple[np.ndarray, np.ndarray]:
    """(how far each row of `Y` comes back, at which P) over P = 1..`max_period`
    forcing periods: the smallest P whose return is within twice the best one's."""
    Z, far = Y, []
    for _ in range(max_period):
        Z = phi(Z, 1)
        far.append(np.max(np.abs(phi.lay.wrap(Z - Y)), axis=1))
    far = np.nan_to_num(np.array(far), nan=np.inf)  # (P, row)
    best = far.min(axis=0)
    return best, 1 + np.argmax(far <= 2 * best[None], axis=0)


class Found(NamedTuple):
    """An orbit a region is built around: where its features come from (a row of the
    pilot's trials, or of its own points' integration), its points and their P-period
    Floquet matrices, how many of the pilot's trials it is the orbit of, its slowest
    multiplier."""

    source: int
    points: list
    floquets: list
    count: int
    rho: float


def _orbit(model: ODEModel, s: Settings, phi, guess, period: int):
    """(points, Floquet matrices, slowest multiplier) of the stable orbit Newton
    refines from `guess`, or None."""
    orbit = floquet.refine_orbit(model, guess, period, settings=s)
    if not (orbit.converged and orbit.stable) or np.max(np.abs(orbit.multipliers)) >= 1:
        return None
    return (*_orbit_points(phi, orbit), float(np.max(np.abs(orbit.multipliers))))


def from_settled(model, s, phi, rows) -> tuple[list, np.ndarray]:
    """The orbits of the pilot's settled periodic trials, each refined from the first
    trial not on an orbit found before (at most `CAPTURE_REGIONS` tries), and the
    ones whose trials settle by the test later than `min_blocks` allows."""
    from .._status import Status

    lay = Layout.of(model)
    period = np.asarray(rows.features.disc["period"])
    which = np.flatnonzero((np.asarray(rows.status) == Status.SETTLED) & (period > 0))
    Y = np.asarray(rows.final, np.float64)[which]
    owner = np.full(len(which), -1)  # -1: no orbit yet; -2: tried, none
    found, tries = [], 0
    for pos in range(len(which)):
        if owner[pos] != -1 or tries >= defaults.CAPTURE_REGIONS:
            continue
        i, tries, owner[pos] = which[pos], tries + 1, -2
        orbit = _orbit(model, s, phi, Y[pos], int(period[i]))
        if orbit is None:
            continue
        near = (_distance(lay, Y, orbit[0]) < defaults.CAPTURE_SAME) & (owner == -1)
        if not _distance(lay, Y[pos : pos + 1], orbit[0])[0] < defaults.CAPTURE_SAME:
            continue  # Newton went to another orbit than the trial's
        near[pos] = True
        owner[near] = len(found)
        found.append(Found(int(i), orbit[0], orbit[1], int(near.sum()), orbit[2]))
    # Where the orbit's trials settle by the test about as soon as they may finish
    # (`min_blocks`), a region would settle none sooner: not worth its check.
    blocks = np.asarray(rows.blocks)[which]
    slow = np.array([np.mean(blocks[owner == o]) > s.min_blocks + s.judge_every
                     for o in range(len(found))], bool)  # fmt: skip
    return found, slow


def _approaching(lay: Layout, Y, back, period, f: Found) -> np.ndarray:
    """Which rows of `Y` (coming back within `back` after `period` periods) are near
    the orbit `f`: within twice the distance its linearisation puts them at,
    |y - x| ~ |(M^k - I)^-1 (Phi^(kP)(y) - y)| at a point x with Floquet matrix M
    (k = period / P), at most `CAPTURE_NEAR`, plus `CAPTURE_SAME`."""
    P, near = len(f.points), np.zeros(len(Y), bool)
    for x, M in zip(f.points, f.floquets, strict=True):
        reach = np.zeros(len(Y))
        for k in np.unique(period[period % P == 0] // P):
            inverse = np.linalg.inv(np.linalg.matrix_power(M, int(k)) - np.eye(len(M)))
            here = period == k * P
            reach[here] = 2 * np.linalg.norm(inverse, np.inf) * back[here]
        reach = np.minimum(reach, defaults.CAPTURE_NEAR) + defaults.CAPTURE_SAME
        near |= np.max(np.abs(lay.wrap(Y - x)), axis=1) < reach
    return near


def _least(model, s, phi, orbit):
    """`orbit` at its least period (Newton at a multiple of an orbit's period may find
    that orbit, its points repeating to Newton's accuracy, far below 1e-6), refined
    again at it; None if that fails."""
    points = orbit[0]
    for q in range(1, len(points)):
        if len(points) % q == 0 and _distance(phi.lay, points[q][None], points[:1])[0] < 1e-6:
            return _orbit(model, s, phi, points[0], q)
    return orbit


def from_stopped(model, s, phi, Y: np.ndarray, known: list) -> list:
    """`Found` (source -1) for the stable orbits, not among the `known`, the pilot's
    stopped trials (last states `Y`) approach: a trial that comes back within
    `CAPTURE_RETURN` after P periods is refined by Newton at the divisors of P (a
    spiralling approach comes back closest after a multiple of the period), unless
    it is near an orbit found already (`_approaching`); the best returning first, at
    most `CAPTURE_REGIONS` new orbits and twice as many trials tried (one that finds
    a known orbit again is owned by it, like those near it)."""
    lay = Layout.of(model)
    back, period = _returns(phi, Y, s.max_period)
    orbits, owned, tries = list(known), np.zeros(len(Y), bool), 0
    for f in known:
        owned |= _approaching(lay, Y, back, period, f)
    for u in np.argsort(back, kind="stable"):
        done = len(orbits) - len(known) >= defaults.CAPTURE_REGIONS
        if back[u] >= defaults.CAPTURE_RETURN or done or tries >= 2 * defaults.CAPTURE_REGIONS:
            break
        if owned[u]:
            continue
        tries, owned[u] = tries + 1, True
        for P in (d for d in range(1, int(period[u]) + 1) if period[u] % d == 0):
            orbit = _orbit(model, s, phi, Y[u], P)
            orbit = orbit if orbit is None else _least(model, s, phi, orbit)
            if orbit is None:
                continue
            f = Found(-1, orbit[0], orbit[1], 1, orbit[2])
            mine = _approaching(lay, Y, back, period, f) & ~owned
            owned |= mine
            if not any(_same(lay, f, g) for g in orbits):
                orbits.append(f._replace(count=1 + int(mine.sum())))
            break
    return orbits[len(known) :]


def _same(lay: Layout, f: Found, g: Found) -> bool:
    """Whether two refined orbits are one: as many points, each near one of the other's."""
    return len(f.points) == len(g.points) and bool(
        np.max(_distance(lay, np.array(f.points), g.points)) < defaults.CAPTURE_SAME
    )
