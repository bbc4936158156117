"""A capture region around a stable fixed point, found and checked on the field.

For the engine's capture (`_engine/capture.py`): in the quotient coordinates z (shift
symmetries quotiented out) the linearisation dz/dt = A z at the fixed point x* has a
quadratic Lyapunov function V(z) = z' P z, P solving A' P + P A = -I. Near x* the
field makes V fall; how near is what the nonlinear terms decide. A candidate region
{V < c} is accepted when the field itself (not its linearisation) points inward,
dV/dt = 2 z' P C f(x* + C+ z) < 0, at `CAPTURE_SAMPLES` random points and both ends of
every axis on each of the shells `CAPTURE_SHELLS` of it, and where a gradient ascent of
(dV/dt) / V from the worst of them ends; c starts where the region's
extent along some coordinate is `CAPTURE_EXTENT` and halves until it passes. The
engine uses c / `CAPTURE_MARGIN`. The check samples, it does not prove: the margin
and the shells are why a trial captured there would have settled on x* anyway (the
tests compare the two, trial by trial). A swing network's synchronous state also gets
the energy region of `_linear/energy.py`, proved rather than sampled, and much larger.
"""

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import defaults
from .._engine import capture as engine_capture
from .._engine.pool import rest_features
from .._engine.step import as_dtype, in_dtype
from .._float64 import float64
from .._identify import symmetry
from .._identify.record import Layout
from .._model import ODEModel
from .._settings import Settings
from .energy import certificate
from .floquet import field_and_jacobian

_SEED = 20261221  # fixed: the same region for the same model and state


class Linearised(NamedTuple):
    """x*, the quotient map C (q, state) and a right inverse C+, and P of V = z' P z."""

    x: np.ndarray
    C: np.ndarray
    Cp: np.ndarray
    P: np.ndarray


def _rate_one(model: ODEModel, lin: Linearised, z):
    """(dV/dt) / V at x* + C+ z, of the field itself."""
    f = model.vector_field(0.0, lin.x + lin.Cp @ z, model.args)
    return 2 * (z @ lin.P @ (lin.C @ f)) / (z @ lin.P @ z)


@eqx.filter_jit
def _rates(model: ODEModel, lin: Linearised, Z):
    return jax.vmap(lambda z: _rate_one(model, lin, z))(Z)


def _ascent_step(model: ODEModel, lin: Linearised, Z, level):
    """One step up the gradient of the rate, back onto the shell V = level: towards
    where the field points least inward (the random points may miss it in many
    dimensions)."""
    g = jax.vmap(jax.grad(lambda z: _rate_one(model, lin, z)))(Z)
    size = jnp.linalg.norm(Z, axis=1, keepdims=True) / jnp.linalg.norm(g, axis=1, keepdims=True)
    Z = Z + defaults.CAPTURE_ASCENT_STEP * jnp.nan_to_num(size) * g
    return Z * jnp.sqrt(level / jnp.einsum("ti,ij,tj->t", Z, lin.P, Z))[:, None]


@eqx.filter_jit
def _worst_after_ascent(model: ODEModel, lin: Linearised, Z, level):
    """The highest rate met on `CAPTURE_ASCENT_STEPS` steps up from the points `Z`."""

    def body(_, carry):
        Z, worst = carry
        Z = _ascent_step(model, lin, Z, level)
        return Z, jnp.maximum(worst, jnp.max(_rates(model, lin, Z)))

    start = (Z, jnp.max(_rates(model, lin, Z)))
    return jax.lax.fori_loop(0, defaults.CAPTURE_ASCENT_STEPS, body, start)[1]


def _directions(P: np.ndarray, count: int) -> np.ndarray:
    """(count + 2 q, q) points with V = z' P z = 1: random ones, uniform on the
    ellipsoid's sphere image, and both ends of every axis."""
    import scipy.linalg  # here, as below: 0.14 s off `import basinjax` (forced models skip it)

    q = len(P)
    u = np.random.default_rng(_SEED).normal(size=(count, q))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    L = np.linalg.cholesky(P)
    w, Q = np.linalg.eigh(P)
    axes = (Q / np.sqrt(w)).T
    return np.concatenate([scipy.linalg.solve_triangular(L.T, u.T).T, axes, -axes])


def _inward(model: ODEModel, lin: Linearised, Z1, level: float) -> bool:
    """Whether dV/dt < 0 on the shell V = level: at the points `Z1` (on V = 1) scaled
    to it, and after `CAPTURE_ASCENT_STEPS` steps up the rate from the
    `CAPTURE_ASCENT_STARTS` of them where it is highest."""
    lin = Linearised(*(jnp.asarray(a) for a in lin))
    rates = np.asarray(_rates(model, lin, jnp.asarray(Z1 * np.sqrt(level))))
    if not np.all(rates < 0):
        return False
    starts = Z1[np.argsort(rates)[-defaults.CAPTURE_ASCENT_STARTS :]] * np.sqrt(level)
    level = jnp.asarray(level)  # traced: one compilation for every level
    return bool(_worst_after_ascent(model, lin, jnp.asarray(starts), level) < 0)


def _linearised(model: ODEModel, lay: Layout, x: np.ndarray):
    """(`Linearised`, decay rate) at x*, or a string saying why there is no region."""
    f, J = (np.asarray(a) for a in field_and_jacobian(model, jnp.asarray(x)))
    if not np.all(np.abs(f) < defaults.CAPTURE_REST_TOL):
        return f"the reference state is not at rest (|f| = {np.max(np.abs(f)):.2g})"
    C = engine_capture.basis(lay)
    Cp = np.linalg.pinv(C)
    A = C @ J @ Cp
    decay = -float(np.max(np.linalg.eigvals(A).real))
    if not decay > 0:
        return (
            "the reference state is not linearly stable once the shift symmetries are "
            "left out (a neutral direction of a symmetry not found or declared counts)"
        )
    import scipy.linalg

    P = scipy.linalg.solve_continuous_lyapunov(A.T, -np.eye(len(A)))
    P = (P + P.T) / 2
    if not np.all(np.linalg.eigvalsh(P) > 0):
        return "no Lyapunov function of the linearisation was found (ill-conditioned)"
    return Linearised(x, C, Cp, P), decay


def _verified_level(model: ODEModel, lin: Linearised) -> float | None:
    """The largest candidate level whose shells all pass `_inward`, or None."""
    Z1 = _directions(lin.P, defaults.CAPTURE_SAMPLES)
    extent = np.sqrt(np.diag(np.linalg.inv(lin.P)))  # of {V < 1} along each coordinate
    c = float(np.min(defaults.CAPTURE_EXTENT / extent) ** 2)
    for _ in range(defaults.CAPTURE_HALVINGS):
        if all(_inward(model, lin, Z1, c * k) for k in defaults.CAPTURE_SHELLS):
            return c
        c /= 2
    return None


@float64
def region(model: ODEModel, s: Settings, state) -> tuple:
    """(`Capture` or None, a dict describing it, or saying why there is none) around
    the fixed point `state` of `model` (autonomous, smooth)."""
    model = symmetry.resolve(model)
    lay = Layout.of(model)
    if lay.forced or lay.n_events:
        return None, {"capture": "off: only autonomous models without events"}
    if model.features is not None:  # read from each trial's last state, at its settling
        return None, {"capture": "off: a model with its own `features` (read at settling)"}
    x = np.asarray(state, np.float64)
    found = _linearised(model, lay, x)
    if isinstance(found, str):
        return None, {"capture": f"off: {found}"}
    lin, decay = found
    dtype = as_dtype(s.dtype)
    verified = _verified_level(model, lin)
    energy, about_energy = certificate(model, x, dtype)
    if verified is None and energy is None:
        why = "off: no region around the reference state was verified"
        return None, {"capture": why} | about_energy
    at_rest, features = rest_features(in_dtype(model, dtype), s.engine, jnp.asarray(x, dtype))
    if not bool(at_rest):
        why = "off: the settle test does not pass at the reference state"
        return None, {"capture": why} | about_energy
    # Without a verified quadratic region its level is 0: V < 0 holds nowhere.
    level = 0.0 if verified is None else verified / defaults.CAPTURE_MARGIN
    one = lambda a: np.asarray(a)[None]  # noqa: E731  (one region: K = 1)
    cap = engine_capture.Capture(
        centre=one(x.astype(dtype)), metric=one(lin.P.astype(dtype)),
        level=one(np.asarray(level, dtype)), features=jax.tree.map(one, features), energy=energy,
    )  # fmt: skip
    about = {
        "capture": "on",
        "capture_level": level,
        "capture_verified_level": np.nan if verified is None else verified,
        "capture_decay": decay,
        "capture_samples": defaults.CAPTURE_SAMPLES,
    }
    return cap, about | about_energy
