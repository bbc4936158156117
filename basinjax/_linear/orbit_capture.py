"""Capture regions around a forced model's stable periodic orbits, checked on the map.

A forced trial's states at the ends of its forcing periods are iterates of the
stroboscopic map Phi. A stable orbit of period P is P fixed points x_j of Phi^P, with
Floquet matrices all of whose eigenvalues are inside the unit circle. The regions are
checked on Phi^L, L a multiple of P (`_map_periods`: up to `CAPTURE_MAP_PERIODS`, so
that the linear contraction over L is `CAPTURE_CONTRACTION` where it can be; a trial
must converge, not come closer every period): with M_j = dPhi^L(x_j), V_j(z) = z' Q_j z
with M_j' Q_j M_j - Q_j = -I falls from one L-period to the next near x_j (z: the
deviation, angles wrapped). How near is what the nonlinear terms decide, so a level c
is accepted only where the map itself (the run's fixed-step RK4, not its
linearisation) lowers V: V_j(Phi^L(x_j + z)) < V_j(z) at `CAPTURE_ORBIT_SAMPLES`
random points and both ends of every axis on each shell `CAPTURE_SHELLS` of
{V_j < c}, and at points searched near the worst of them. c starts where the region's
extent along some coordinate is `CAPTURE_EXTENT` and halves until it passes; the
engine uses c / `CAPTURE_MARGIN`. A trial inside it at the end of a judged period
stays inside every L periods and converges to the orbit: it is settled on it there,
with the features of a trial settled on that orbit by the test. The check samples, it
does not prove: the margin, the shells and the search are why a trial captured would
have settled on the same attractor anyway, which the tests compare trial by trial.

The orbits come from a pilot (`_run/pilot.py`): the run's first `CAPTURE_PILOT`
trials, integrated without capture for at most `CAPTURE_PILOT_BLOCKS` blocks. Each
distinct stable periodic orbit they settled on is refined by Newton (`refine_orbit`)
from the first of its trials (whose features its trials get); the trials stopped at
the limit that come back near their state after P periods are refined too (their
orbit's own point, integrated by the engine until the test settles it, gives the
features).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import defaults
from .._engine import step
from .._engine.capture import Capture
from .._engine.pool import joined
from .._engine.step import in_dtype
from .._float64 import float64
from .._identify import record, symmetry
from .._identify.record import Layout
from .._model import ODEModel
from .._settings import Settings
from . import floquet, pilot_orbits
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
    """Phi^L of the run's own engine (its step, its fast functions, in float64) on any
    number of rows, in evaluations of a fixed number: one compiled period for every
    L, level and orbit."""

    def __init__(self, model: ODEModel, s: Settings, rows: int):
        self.core = in_dtype(symmetry.resolve(model), np.float64)
        self.s, self.lay, self.rows = s.engine, Layout.of(model), rows
        self.floquet = floquet._forced_setup(model, s)  # Newton's (native functions)

    def __call__(self, Y: np.ndarray, periods: int) -> np.ndarray:
        return np.concatenate([self._rows(Y[i : i + self.rows], periods)
                               for i in range(0, max(len(Y), 1), self.rows)])  # fmt: skip

    def _rows(self, Y: np.ndarray, periods: int) -> np.ndarray:
        full = np.zeros((self.rows, Y.shape[1]))
        full[: len(Y)] = Y
        Z = jnp.asarray(full)
        for _ in range(periods):
            Z = _period(self.core, self.s, Z)
        return np.asarray(Z)[: len(Y)]


def _map_periods(P: int, rho: float) -> int:
    """The forcing periods L of the map a period-P orbit's regions are checked on: the
    least multiple of P over which its linear contraction (`rho` a P-period, the
    slowest multiplier's modulus) is at most `CAPTURE_CONTRACTION`, but at most the
    least multiple of P from `CAPTURE_MAP_PERIODS` on."""
    m, most = 1, -(-defaults.CAPTURE_MAP_PERIODS // P)
    while rho**m > defaults.CAPTURE_CONTRACTION and m < most:
        m += 1
    return m * P


def _rows(dim: int) -> int:
    """Points a map evaluation takes: `CAPTURE_ORBIT_SAMPLES`, or more where the
    ladder's rungs need room for both ends of every axis and a few random points."""
    return _RUNGS * max(defaults.CAPTURE_ORBIT_SAMPLES // _RUNGS, 2 * dim + 16)


def prepare(model: ODEModel, s: Settings) -> None:
    """Compile the map the regions are checked on, so that a caller can do it on a
    spare thread while the pilot runs."""
    phi = _Map(model, s, _rows(model.dim))
    phi(np.zeros((1, model.dim)), 1)


def _ratios(phi: _Map, x, Q, L: int, Z) -> np.ndarray:
    """V(Phi^L(x + z)) / V(z) at the deviations `Z` (row, state)."""
    d = phi.lay.wrap(phi(x[None] + Z, L) - x[None])
    return np.einsum("li,ij,lj->l", d, Q, d) / np.einsum("li,ij,lj->l", Z, Q, Z)


def _on_shells(Z1, levels) -> np.ndarray:
    """The points `Z1` (on V = 1) scaled onto each of the shells V = level."""
    return np.concatenate([Z1 * np.sqrt(c) for c in levels])


def _ladder(phi: _Map, x, Q, L: int, c0: float) -> int | None:
    """The first rung j of the levels c0 / 2^j such that the map lowers V on the shell
    of every rung from j down (the whole region {V < c0 / 2^j}: on a map, V falling on
    its boundary alone would not keep a trial inside), at a few random points each,
    all rungs in one evaluation of the map; None if none."""
    rungs = _RUNGS
    Z1 = _directions(Q, phi.rows // rungs - 2 * len(Q))
    levels = c0 / 2.0 ** np.arange(rungs)
    ok = (_ratios(phi, x, Q, L, _on_shells(Z1, levels)) < 1).reshape(rungs, -1).all(axis=1)
    span = len(defaults.CAPTURE_SHELLS)
    return next((j for j in range(rungs - span + 1) if ok[j:].all()), None)


def _contracts(phi: _Map, x, Q, L: int, c: float) -> bool:
    """Whether the map lowers V on every shell of {V < c}: at `CAPTURE_ORBIT_SAMPLES`
    points in all and both ends of every axis, then near the worst of each shell."""
    shells = [c * k for k in defaults.CAPTURE_SHELLS]
    per = phi.rows // len(shells)
    Z = _on_shells(_directions(Q, per - 2 * len(Q)), shells)
    ratio = _ratios(phi, x, Q, L, Z)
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
        ratio = _ratios(phi, x, Q, L, Z)
        per = starts * each
    return bool(np.all(ratio < 1))


def _metric(M: np.ndarray, m: int) -> np.ndarray:
    """Q with (M^m)' Q M^m - Q = -I: V = z' Q z falls on Phi^(mP) near the orbit's
    point whose P-period Floquet matrix is M."""
    import scipy.linalg  # here: off `import basinjax`

    Mm = np.linalg.matrix_power(M, m)
    Q = scipy.linalg.solve_discrete_lyapunov(Mm.T, np.eye(len(M)))
    return (Q + Q.T) / 2


def _level(phi: _Map, x, M, P: int, rho: float) -> tuple[float, np.ndarray] | None:
    """(level, metric) of the region at the orbit's point `x` (P-period Floquet matrix
    `M`, slowest multiplier `rho`), on Phi^P or on Phi^L (`_map_periods`): the ladder
    picks a level for each, the wider region (its volume's radius) is checked first;
    its level, or one of the `CAPTURE_RETRIES` halvings below it, whose shells pass
    `_contracts` (the first that does); None if none."""
    options = []
    for L in dict.fromkeys((P, _map_periods(P, rho))):
        Q = _metric(M, L // P)
        extent = np.sqrt(np.diag(np.linalg.inv(Q)))  # of {V < 1} along each coordinate
        c0 = float(np.min(defaults.CAPTURE_EXTENT / extent) ** 2)
        j = _ladder(phi, x, Q, L, c0)
        if j is not None:
            c = c0 / 2.0**j
            options.append((np.sqrt(c) * np.linalg.det(Q) ** (-0.5 / len(x)), L, Q, c))
    for _, L, Q, c in sorted(options, key=lambda o: -o[0]):
        for k in range(defaults.CAPTURE_RETRIES):
            if _contracts(phi, x, Q, L, c / 2.0**k):
                return c / 2.0**k, Q
    return None


@float64
def regions(model: ODEModel, s: Settings, rows, dtype, *, stopped=None, settle=None
            ) -> tuple[Capture, dict]:  # fmt: skip
    """(a `Capture` of `CAPTURE_REGIONS` regions, padded with empty ones; a dict that
    describes them) around the stable periodic orbits of the pilot: those its finished
    `rows` (`pool.Finished`, on the host) settled on, and those its `stopped` trials
    (rows at the pilot's block limit) are approaching, whose features are those of
    the orbit's own point integrated by `settle` (states -> `Finished` rows, in index
    order, as the run's engine gives them)."""
    from .._status import Status

    phi = _Map(model, s, _rows(model.dim))
    found, slow = pilot_orbits.from_settled(model, s, phi, rows)
    new = []
    if stopped is not None and int(stopped.count) and settle is not None:
        new = pilot_orbits.from_stopped(model, s, phi, np.asarray(stopped.final, np.float64), found)
    stable, found = len(found) + len(new), [f for f, w in zip(found, slow, strict=True) if w]
    sources, unsettled = rows, 0
    if new:  # the orbits' own points, settled by the test: the features of their trials
        own = settle(np.array([f.points[0] for f in new]))
        period = np.asarray(own.features.disc["period"])
        ok = (np.asarray(own.status) == Status.SETTLED) & (period == [len(f.points) for f in new])
        unsettled = int(np.sum(~ok))
        found += [f._replace(source=len(rows.idx) + j) for j, f in enumerate(new) if ok[j]]
        sources = joined([rows, own])
    cap, about = _assembled(phi, sources, found, dtype)
    if not about["capture_orbit_count"]:
        why = ("no stable periodic orbit among the pilot's trials" if not stable else
               "its orbits' trials settle at min_blocks already" if not found and not unsettled
               else "the settle test did not settle its orbits' own points" if not found else
               "no region around the pilot's orbits was verified")  # fmt: skip
        about["capture"] = f"off: {why}"
    return cap, about


def _assembled(phi: _Map, rows, found: list, dtype) -> tuple[Capture, dict]:
    """The verified regions of the orbits `found`, most visited first (ties: the
    first found), as a `Capture`; `rows`: the features' sources."""
    K, dim = defaults.CAPTURE_REGIONS, rows.final.shape[1]
    centre, metric = np.zeros((K, dim)), np.zeros((K, dim, dim))
    level, owner = np.zeros(K), np.zeros(K, int)
    k, verified = 0, []
    for o in np.argsort(-np.array([f.count for f in found], int), kind="stable"):
        f = found[o]
        P = len(f.points)
        if k + P > K:
            continue
        got = [_level(phi, x, M, P, f.rho) for x, M in zip(f.points, f.floquets, strict=True)]
        if any(g is None for g in got):
            continue
        for x, (c, Q) in zip(f.points, got, strict=True):
            centre[k], metric[k], level[k], owner[k] = x, Q, c / defaults.CAPTURE_MARGIN, f.source
            k += 1
        verified.append((f.source, P, min(c for c, _ in got)))
    blank = record.blank(jax.tree.map(lambda a: jax.ShapeDtypeStruct(a.shape[1:], a.dtype),
                                      rows.features), (K,))  # fmt: skip
    used = np.arange(K) < k
    if k:  # (the pilot may have finished no trial, and found no orbit)
        features = jax.tree.map(lambda a: np.asarray(a)[owner], rows.features)
        pick = lambda f, b: np.where(record.lead(used, f.ndim), f, b)  # noqa: E731
        blank = jax.tree.map(pick, features, blank)
    cap = Capture(centre.astype(dtype), metric.astype(dtype), level.astype(dtype), blank)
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
