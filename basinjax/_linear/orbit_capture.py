"""Capture regions around a forced model's stable periodic orbits, checked on the map.

A forced trial's states at the ends of its forcing periods are iterates of the
stroboscopic map Phi. A stable orbit of period P is P fixed points x_j of Phi^P, with
Floquet matrices M_j = dPhi^P(x_j), all |eigenvalues| < 1: V_j(z) = z' Q_j z with
M_j' Q_j M_j - Q_j = -I falls from one P-period to the next near x_j (z: the deviation,
angles wrapped). How near is what the nonlinear terms decide, so a level c is accepted
only where the map itself (the run's fixed-step RK4, not its linearisation) lowers V:
V_j(Phi^P(x_j + z)) < V_j(z) at `CAPTURE_ORBIT_SAMPLES` random points and both ends of every
axis on each shell `CAPTURE_SHELLS` of {V_j < c}, and at points searched near the worst
of them. c starts where the region's extent along some coordinate is `CAPTURE_EXTENT`
and halves until it passes; the engine uses c / `CAPTURE_MARGIN`. A trial inside it at
the end of a judged period stays inside and converges to the orbit: it is settled on
it there, with the features of the pilot trial the orbit was refined from. The check
samples, it does not prove: the margin, the shells and the search are why a trial
captured would have settled on the same attractor anyway, which the tests compare
trial by trial.

The orbits come from a pilot (`_run/pilot.py`): the run's first `CAPTURE_PILOT` trials,
integrated without capture; each distinct stable periodic orbit they settled on is
refined by Newton (`refine_orbit`) from the first of its trials.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import defaults
from .._engine import step
from .._engine.capture import Capture
from .._engine.step import in_dtype
from .._float64 import float64
from .._identify import record, symmetry
from .._identify.record import Layout
from .._model import ODEModel
from .._settings import Settings
from . import floquet
from .capture import _directions

_SEED = 20261222  # fixed: the same regions for the same orbits
_RUNGS = 32  # levels of the first look, halving: radii down to 2^-15.5 of the largest


def usable(model: ODEModel, s: Settings) -> str | None:
    """None where the pilot's orbits can be captured, else why not."""
    from .._maps import MapModel

    lay = Layout.of(model)
    if not lay.forced or isinstance(model, MapModel):
        return "off: only forced ODE models"
    if lay.n_events or lay.shifts or model.features is not None:
        return "off: a model with events, shift symmetries or its own features"
    if s.stepsize_controller is not None:
        return "off: adaptive steps"
    return None


@eqx.filter_jit
def _period(model: ODEModel, s, Y):
    """One forcing period of every row of `Y` (row, state), from phase 0."""
    return step.integrate_blocks(model, s, jnp.zeros(Y.shape[:1], jnp.int32), Y)[0]


class _Map:
    """Phi^P of the run's own engine (its step, its fast functions, in float64) on a
    fixed number of rows: one compiled period for every P, level and orbit."""

    def __init__(self, model: ODEModel, s: Settings, rows: int):
        self.core = in_dtype(symmetry.resolve(model), np.float64)
        self.s, self.lay, self.rows = s.engine, Layout.of(model), rows
        self.floquet = floquet._forced_setup(model, s)  # Newton's (native functions)

    def __call__(self, Y: np.ndarray, periods: int) -> np.ndarray:
        full = np.zeros((self.rows, Y.shape[1]))
        full[: len(Y)] = Y
        Z = jnp.asarray(full)
        for _ in range(periods):
            Z = _period(self.core, self.s, Z)
        return np.asarray(Z)[: len(Y)]


def _rows(dim: int) -> int:
    """Points a map evaluation takes: `CAPTURE_ORBIT_SAMPLES`, or more where the
    ladder's rungs need room for both ends of every axis and a few random points."""
    return _RUNGS * max(defaults.CAPTURE_ORBIT_SAMPLES // _RUNGS, 2 * dim + 16)


def prepare(model: ODEModel, s: Settings) -> None:
    """Compile the map the regions are checked on, so that a caller can do it on a
    spare thread while the pilot runs."""
    phi = _Map(model, s, _rows(model.dim))
    phi(np.zeros((1, model.dim)), 1)


def _ratios(phi: _Map, x, Q, P: int, Z) -> np.ndarray:
    """V(Phi^P(x + z)) / V(z) at the deviations `Z` (row, state)."""
    d = phi.lay.wrap(phi(x[None] + Z, P) - x[None])
    return np.einsum("li,ij,lj->l", d, Q, d) / np.einsum("li,ij,lj->l", Z, Q, Z)


def _on_shells(Z1, levels) -> np.ndarray:
    """The points `Z1` (on V = 1) scaled onto each of the shells V = level."""
    return np.concatenate([Z1 * np.sqrt(c) for c in levels])


def _ladder(phi: _Map, x, Q, P: int, c0: float) -> int | None:
    """The first rung j of the levels c0 / 2^j such that the map lowers V on the shell
    of every rung from j down (the whole region {V < c0 / 2^j}: on a map, V falling on
    its boundary alone would not keep a trial inside), at a few random points each,
    all rungs in one evaluation of the map; None if none."""
    rungs = _RUNGS
    Z1 = _directions(Q, phi.rows // rungs - 2 * len(Q))
    levels = c0 / 2.0 ** np.arange(rungs)
    ok = (_ratios(phi, x, Q, P, _on_shells(Z1, levels)) < 1).reshape(rungs, -1).all(axis=1)
    span = len(defaults.CAPTURE_SHELLS)
    return next((j for j in range(rungs - span + 1) if ok[j:].all()), None)


def _contracts(phi: _Map, x, Q, P: int, c: float) -> bool:
    """Whether the map lowers V on every shell of {V < c}: at `CAPTURE_ORBIT_SAMPLES`
    points in all and both ends of every axis, then near the worst of each shell."""
    shells = [c * k for k in defaults.CAPTURE_SHELLS]
    per = phi.rows // len(shells)
    Z = _on_shells(_directions(Q, per - 2 * len(Q)), shells)
    ratio = _ratios(phi, x, Q, P, Z)
    rng = np.random.default_rng(_SEED)
    starts, each = defaults.CAPTURE_ASCENT_STARTS, per // defaults.CAPTURE_ASCENT_STARTS
    for _ in range(defaults.CAPTURE_SEARCH_ROUNDS):
        if not np.all(ratio < 1):
            return False
        worst = np.argsort(ratio.reshape(len(shells), -1), axis=1)[:, -starts:]
        worst = worst + per * np.arange(len(shells))[:, None]
        Z = np.repeat(Z[worst.ravel()], each, axis=0)
        level = np.repeat(np.repeat(shells, starts), each)
        Z = Z + defaults.CAPTURE_ASCENT_STEP * np.linalg.norm(
            Z, axis=1, keepdims=True
        ) * rng.normal(size=Z.shape)
        Z *= np.sqrt(level / np.einsum("li,ij,lj->l", Z, Q, Z))[:, None]
        ratio = _ratios(phi, x, Q, P, Z)
        per = starts * each
    return bool(np.all(ratio < 1))


def _level(phi: _Map, x, Q, P: int) -> float | None:
    """The level the ladder picks, or one of the `CAPTURE_RETRIES` halvings below it,
    whose shells pass `_contracts` (the first that does); None if none."""
    extent = np.sqrt(np.diag(np.linalg.inv(Q)))  # of {V < 1} along each coordinate
    c0 = float(np.min(defaults.CAPTURE_EXTENT / extent) ** 2)
    j = _ladder(phi, x, Q, P, c0)
    for k in range(defaults.CAPTURE_RETRIES if j is not None else 0):
        c = c0 / 2.0 ** (j + k)
        if _contracts(phi, x, Q, P, c):
            return c
    return None


def _orbit_points(phi: _Map, orbit) -> tuple[list, list]:
    """The orbit's P points on the section and the Floquet matrix of Phi^P at each."""
    import scipy.linalg  # here: off `import basinjax`

    P, dim = orbit.period, len(orbit.state)
    points, steps = [np.asarray(orbit.state)], []
    for _ in range(P):  # dPhi at each point, and the next point
        core, s = phi.floquet
        z, D, _, _ = floquet._forced_period(core, s.engine, points[-1], points[-1], np.eye(dim))
        steps.append(np.asarray(D))
        points.append(phi.lay.wrap(np.asarray(z)))
    metrics = []
    for j in range(P):
        M = np.eye(dim)
        for i in range(P):
            M = steps[(j + i) % P] @ M
        Q = scipy.linalg.solve_discrete_lyapunov(M.T, np.eye(dim))
        metrics.append((Q + Q.T) / 2)
    return points[:P], metrics


def _near(lay: Layout, Y: np.ndarray, points: list) -> np.ndarray:
    """Which rows of `Y` (row, state) are within `CAPTURE_SAME` of one of `points`."""
    return np.any([np.max(np.abs(lay.wrap(Y - x)), axis=1) < defaults.CAPTURE_SAME
                   for x in points], axis=0)  # fmt: skip


@float64
def regions(model: ODEModel, s: Settings, rows, dtype) -> tuple[Capture, dict]:
    """(a `Capture` of `CAPTURE_REGIONS` regions, padded with empty ones; a dict that
    describes them) around the stable periodic orbits the pilot's finished `rows`
    (`pool.Finished`, on the host) settled on: each refined from the first trial not
    near an orbit found before, at most `CAPTURE_REGIONS` tries."""
    from .._status import Status

    lay = Layout.of(model)
    phi = _Map(model, s, _rows(model.dim))
    period = np.asarray(rows.features.disc["period"])
    which = np.flatnonzero((np.asarray(rows.status) == Status.SETTLED) & (period > 0))
    Y = np.asarray(rows.final, np.float64)[which]
    owner = np.full(len(which), -1)  # -1: no orbit yet; -2: tried, none
    found, tries = [], 0
    for pos in range(len(which)):
        if owner[pos] != -1 or tries >= defaults.CAPTURE_REGIONS:
            continue
        i, tries, owner[pos] = which[pos], tries + 1, -2
        orbit = floquet.refine_orbit(model, Y[pos], int(period[i]), settings=s)
        if not (orbit.converged and orbit.stable) or np.max(np.abs(orbit.multipliers)) >= 1:
            continue
        points, metrics = _orbit_points(phi, orbit)
        near = _near(lay, Y, points) & (owner == -1)
        near[pos] = _near(lay, Y[pos : pos + 1], points)[0]
        if not near[pos]:
            continue  # Newton went to another orbit than the trial's
        owner[near] = len(found)
        found.append((i, points, metrics))
    counts = np.bincount(owner[owner >= 0], minlength=len(found))
    # Where the orbit's trials settle by the test about as soon as they may finish
    # (`min_blocks`), a region would settle none sooner: not worth its check.
    blocks = np.asarray(rows.blocks)[which]
    slow = [np.mean(blocks[owner == o]) > s.min_blocks + s.judge_every for o in range(len(found))]
    stable = len(found)
    found, counts = (
        [f for f, w in zip(found, slow, strict=True) if w],
        counts[np.asarray(slow, bool)],
    )
    cap, about = _assembled(phi, rows, found, counts, dtype)
    if not about["capture_orbit_count"]:
        why = ("no stable periodic orbit among the pilot's trials" if not stable else
               "its orbits' trials settle at min_blocks already" if not found else
               "no region around the pilot's orbits was verified")  # fmt: skip
        about["capture"] = f"off: {why}"
    return cap, about


def _assembled(phi: _Map, rows, found, counts, dtype) -> tuple[Capture, dict]:
    """The verified regions of the orbits `found`, most visited first (ties: the
    first found), as a `Capture`."""
    K, dim = defaults.CAPTURE_REGIONS, rows.final.shape[1]
    centre, metric = np.zeros((K, dim)), np.zeros((K, dim, dim))
    level, owner = np.zeros(K), np.zeros(K, int)
    k, verified = 0, []
    for o in np.argsort(-np.asarray(counts), kind="stable"):
        i, points, metrics = found[o]
        P = len(points)
        if k + P > K:
            continue
        levels = [_level(phi, x, Q, P) for x, Q in zip(points, metrics, strict=True)]
        if any(c is None for c in levels):
            continue
        for x, Q, c in zip(points, metrics, levels, strict=True):
            centre[k], metric[k], level[k], owner[k] = x, Q, c / defaults.CAPTURE_MARGIN, i
            k += 1
        verified.append((int(i), P, min(levels)))
    features = jax.tree.map(lambda a: np.asarray(a)[owner], rows.features)
    blank = record.blank(jax.tree.map(lambda a: jax.ShapeDtypeStruct(a.shape[1:], a.dtype),
                                      rows.features), (K,))  # fmt: skip
    used = np.arange(K) < k
    features = jax.tree.map(lambda f, b: np.where(record.lead(used, f.ndim), f, b), features, blank)
    cap = Capture(centre.astype(dtype), metric.astype(dtype), level.astype(dtype), features)
    about = {
        "capture": f"on: {len(verified)} orbits, {k} regions",
        "capture_orbit_count": len(verified),
        "capture_regions": k,
    }
    return cap, about


def empty(model: ODEModel, shapes, dtype) -> Capture:
    """`CAPTURE_REGIONS` empty regions (level 0): the pilot's capture, which settles
    nothing and compiles the engine the main run uses."""
    K, dim = defaults.CAPTURE_REGIONS, model.dim
    return Capture(
        np.zeros((K, dim), dtype), np.zeros((K, dim, dim), dtype), np.zeros(K, dtype),
        record.blank(shapes, (K,)),
    )  # fmt: skip
