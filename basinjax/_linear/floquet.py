"""Fixed points and periodic orbits refined by Newton's method, with their stability.

Everything is differentiated through the engine's own integrator (RK4 with fixed
steps; located impacts and resets for hybrid models, so the monodromy matrix carries
the saltation matrices), with `jax.jacfwd`:

- **fixed points** of autonomous models: Newton on f(y) = 0; the eigenvalues of the
  Jacobian df/dy at the root;
- **periodic orbits of forced models**: Newton on the stroboscopic map over P forcing
  periods, F(y) = Phi_P(y) - y (angles compared modulo 2 pi, so rotations are
  periodic); the Floquet multipliers are the eigenvalues of dPhi_P/dy;
- **periodic orbits of autonomous models**: Newton on (y, T) with
  Phi_T(y) - y = 0 and a phase condition: the model's Poincare `section`(y) = 0
  where it has one, otherwise (y - y_guess) . f(y_guess) = 0. Phi_T integrates the
  time-rescaled field T f over [0, 1] in ceil(T / dt) steps, so T is a smooth
  unknown. The multiplier closest to 1 (along the flow) is removed. A model with
  shift groups (indicators v_k) closes up to a shift, Phi_T(y) - y = sum c_k v_k, with
  v_k . (y - y_guess) = 0 picking one member of the family: a relative periodic orbit
  (a grid's solitary state); not where the flow runs along the groups.

An orbit with a multiplier (or a fixed point with an eigenvalue) outside the unit
circle (right half plane) is a saddle: trials that end there have only shadowed it.
One with no such multiplier but one on the circle (an eigenvalue on the imaginary
axis), within what the computation can tell (`_verdict`), is neutral: neither.
Stability is claimed only for an orbit Newton converged on: otherwise `Orbit.stable`
is None (unknown), whatever the multipliers at the last iterate say.
"""

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import defaults
from .._engine import step
from .._float64 import float64
from .._identify import symmetry
from .._identify.record import Layout
from .._model import ODEModel
from .._settings import Settings
from .._validate import INT32_MAX, check_positive_int, check_settings_arg, check_state, is_real


@dataclasses.dataclass(frozen=True)
class Orbit:
    """A refined fixed point or periodic orbit and its linear stability.

    - `state`: a point on it (for autonomous orbits, on the section where there is one);
    - `period`: forcing periods (forced), 0 for a fixed point, or returns (autonomous);
    - `period_time`: its period in model time units (0 for a fixed point);
    - `multipliers`: Floquet multipliers (the trivial one removed for autonomous
        orbits), or for a fixed point `exp(eigenvalues * 1)`;
    - `eigenvalues`: of the Jacobian (fixed points of autonomous models; else empty);
    - `stable`: True when all multipliers are inside the unit circle (eigenvalues in
        the left half plane) by more than `_verdict`'s tolerance, False otherwise;
        None (unknown) when Newton did not converge (`converged` False): the
        multipliers are then those at the last iterate, which is not on an orbit,
        and decide nothing;
    - `neutral`: not a saddle, but a multiplier on the unit circle (an eigenvalue on
        the imaginary axis) within that tolerance: linearly neither stable nor
        unstable (`stable` is then False); False when Newton did not converge;
    - `residual`: the final Newton residual (max norm; NaN when the iteration gave
        up on a NaN); `converged`: below `newton_tol`;
    - `autonomous`: an orbit of an autonomous model (its trivial multiplier removed).
    - `family`: the dimension of the continuous family it belongs to (the model's
        shift symmetries, `_identify.symmetry`): 0 for an isolated one. Its neutral
        directions are left out of `stable`.
    """

    state: np.ndarray
    period: int
    period_time: float
    multipliers: np.ndarray
    eigenvalues: np.ndarray
    stable: bool | None
    residual: float
    converged: bool

    @property
    def multiplier_max(self) -> float:
        return float(np.max(np.abs(self.multipliers))) if self.multipliers.size else math.nan

    autonomous: bool = False
    neutral: bool = False
    family: int = 0  # dimension of the family of such orbits (`_identify.symmetry`)
    note: str | None = None  # why `stable` is unknown, when it is not Newton's residual

    @property
    def lyapunov_max(self) -> float:
        """Largest Lyapunov exponent implied by the linearisation (per time unit; 0
        for an autonomous orbit, whose exponent along the flow is 0)."""
        if self.eigenvalues.size:
            return float(np.max(self.eigenvalues.real))
        if self.period_time <= 0 or not self.multipliers.size:
            return math.nan
        top = math.log(self.multiplier_max) / self.period_time
        return max(top, 0.0) if self.autonomous else top


class _Scaled(eqx.Module):
    """`fn` with the rescaled time of an autonomous orbit: args = {"T": T, "p": args}."""

    fn: object = eqx.field(static=True)
    scale: bool = eqx.field(static=True, default=False)

    def __call__(self, *a):
        *head, args = a
        out = self.fn(*head, args["p"])
        return args["T"] * out if self.scale else out


def _rescaled(model: ODEModel, steps: int) -> ODEModel:
    """The model on tau in [0, 1] with dy/dtau = T f(y): one block of `steps` steps."""
    hooks = {}
    if model.events is not None:
        hooks = {"events": _Scaled(model.events), "reset": _Scaled(model.reset)}
    return ODEModel(
        _Scaled(model.vector_field, scale=True),
        model.names,
        args={"T": jnp.asarray(1.0), "p": model.args},
        angles=model.angles,
        settings=Settings(dt=1.0 / steps, sample_dt=1.0),
        **hooks,
    )


def _wrap(model, d):
    return Layout.of(model).wrap(d)


@eqx.filter_jit
def _forced_period(model: ODEModel, s: Settings, y, z, T):
    """One forcing period from `z` with the tangents `T` (columns) pushed through it:
    (Phi(z), dPhi(z) T, wrap(Phi(z) - y), dPhi(z) T - I). Periods are chained on the
    host (`_forced_residual`), so one compiled function serves every period."""

    def advance(t):
        return jax.jvp(lambda y: step.integrate_block(model, s, 0, y)[0], (z,), (t,))

    z1, T1 = jax.vmap(advance, in_axes=1, out_axes=(None, 1))(T)
    return z1, T1, _wrap(model, z1 - y), T1 - jnp.eye(model.dim, dtype=T1.dtype)


def _forced_residual(model: ODEModel, s: Settings, y, periods: int):
    """F(y) = Phi_P(y) - y (angles wrapped) and its Jacobian dPhi_P/dy - I: the
    tangents carried through the P periods as `jacfwd` through a loop carries them."""
    z, T = y, np.eye(model.dim, dtype=y.dtype)
    for _ in range(periods):
        z, T, r, J = _forced_period(model, s, y, z, T)
    return r, J


def prepare(model: ODEModel, settings: Settings | None = None) -> None:
    """Compile what `refine_orbit` will run on this forced model (one period), so
    that a caller can do it on a spare thread while other work goes on."""
    core, s = _forced_setup(model, settings)
    y = np.zeros(core.dim)  # float64 whatever the run's dtype, as `_newton` calls it
    jax.block_until_ready(_forced_period(core, s.engine, y, y, np.eye(core.dim)))


def _forced_setup(model: ODEModel, settings: Settings | None):
    """The model's dynamics alone and the settings its orbits are refined with: the
    run's own fixed step, with the native transcendental functions. The fast ones
    (`fastmath`) agree with them to about an ulp, and Newton calls the map a few
    times, while their program compiled 1.7x longer (Case 1: 1.12 s against 0.67 s)."""
    s = check_settings_arg(settings) or model.settings or Settings()
    return model.core(), step.differentiable(model, s.replace(fast_math=False))


@eqx.filter_jit
def _flow(scaled: ODEModel, y, T):
    m = scaled.with_args(T=T)
    return step.integrate_block(m, m.settings, 0, y)[0]


@eqx.filter_jit
def _autonomous_residual(model: ODEModel, scaled: ODEModel, z, y_ref, f_ref, shifts=()):
    """(Phi_T(y) - y - sum_k c_k v_k, phase(y), v_k . (y - y_ref)) over z = (y, T, c),
    and its Jacobian. With shift groups (indicators v_k) the orbit may close only up
    to a shift, c_k: a relative periodic orbit (a grid's solitary state, whose locked
    nodes drift); the last rows pick one member of its family."""
    d, v = model.dim, np.zeros((len(shifts), model.dim))
    for k, g in enumerate(shifts):
        v[k, list(g)] = 1.0

    def F(z):
        y, T, c = z[:d], z[d], z[d + 1 :]
        if model.section is not None:
            phase = model.section(y, model.args)
        else:
            phase = jnp.dot(f_ref, y - y_ref)
        gap = _wrap(model, _flow(scaled, y, T) - y - c @ v)
        return jnp.concatenate([gap, phase[None], v @ (y - y_ref)])

    return F(z), jax.jacfwd(F)(z)


@eqx.filter_jit  # the model's args are traced: one compilation for all its parameters
def field_and_jacobian(model: ODEModel, y):
    """f(x) and its Jacobian at one state (autonomous fields: t = 0)."""
    f = lambda y: model.vector_field(0.0, y, model.args)  # noqa: E731
    return f(y), jax.jacfwd(f)(y)


def _newton(fun, z0, s: Settings):
    """Newton's method on fun(z) -> (residual, jacobian), on the host, to
    `s.newton_tol` in at most `s.newton_iterations` steps.

    Returns the last iterate, its residual's max norm and its Jacobian."""
    z = np.asarray(z0, float)
    r, J = (np.asarray(a) for a in jax.device_get(fun(jnp.asarray(z))))
    for _ in range(s.newton_iterations):
        if not np.max(np.abs(r)) >= s.newton_tol:  # converged (or NaN: give up)
            break
        z = z - np.linalg.lstsq(J, r, rcond=None)[0]
        r, J = (np.asarray(a) for a in jax.device_get(fun(jnp.asarray(z))))
    return z, float(np.max(np.abs(r))), J


def _eigvals(matrix: np.ndarray) -> np.ndarray:
    """Eigenvalues, NaN where Newton gave up on a NaN (its Jacobian is not finite):
    the orbit is then reported not converged, rather than an error raised."""
    if not np.all(np.isfinite(matrix)):
        return np.full(len(matrix), np.nan + 0j)
    return np.linalg.eigvals(matrix)


def _verdict(
    margin: np.ndarray, matrix: np.ndarray, residual: float, s: Settings, family: int = 0
) -> dict:
    """`stable` and `neutral` from the margins of stability (the eigenvalues' real
    parts, or the multipliers' moduli less 1) of `matrix` (the Jacobian, or the
    monodromy matrix) at a root that Newton left at `residual`; `stable` None
    (unknown) and `neutral` False unless Newton converged (`residual < newton_tol`).

    A margin within `tol` of 0 is zero: `defaults.NEUTRAL_TOL` times the matrix's norm
    (rounding), plus 2 sqrt(norm x residual): a root where an eigenvalue passes through
    zero (f ~ a y^2, a ~ the norm) is met at |f| = residual with an eigenvalue of
    2 sqrt(a residual), which no finer verdict can tell from zero."""
    scale = float(np.linalg.norm(matrix))  # Frobenius: no SVD, NaN for a NaN matrix
    tol = defaults.NEUTRAL_TOL * scale
    if math.isfinite(residual):
        tol += 2 * math.sqrt(scale * residual)
    if family:
        near = np.argsort(np.abs(margin))[:family]
        margin = np.delete(margin, near[np.abs(margin[near]) <= tol])
    stable = bool(np.all(margin < -tol))
    if not residual < s.newton_tol:
        return {"stable": None, "neutral": False}
    return {"stable": stable, "neutral": not stable and bool(np.all(margin <= tol))}


@float64
def fixed_point(model: ODEModel, guess, *, settings: Settings | None = None) -> Orbit:
    """A fixed point of an autonomous model near `guess`, with its eigenvalues
    (Newton's method to `settings.newton_tol`; the model's settings by default).
    `stable` is None when Newton did not converge, as for `refine_orbit`. For a
    `MapModel`, a fixed point of the map: `refine_orbit(model, guess, 1)`."""
    if model.discrete:
        return refine_orbit(model, guess, 1, settings=settings)
    if model.period is not None:
        raise ValueError("`fixed_point` is for autonomous models; use `refine_orbit`.")
    guess = check_state(guess, model.dim, "guess")
    s = check_settings_arg(settings) or model.settings or Settings()
    fun = lambda y: field_and_jacobian(model, y)  # noqa: E731
    y, res, J = _newton(fun, np.asarray(guess, float), s)
    eig = _eigvals(J)
    family = symmetry.family_dimension(symmetry.resolve(model).shifts)
    return Orbit(
        state=y,
        period=0,
        period_time=0.0,
        multipliers=np.exp(eig),
        eigenvalues=eig,
        residual=res,
        converged=res < s.newton_tol,
        family=family,
        **_verdict(eig.real, J, res, s, family),
    )


def _collapsed(T: float, guess: float, s: Settings) -> str | None:
    """Why Newton's period `T` is no orbit's (it fell to the trivial root T -> 0)."""
    if T > max(s.dt, 0.25 * guess):
        return None
    return (
        f"Newton's period collapsed ({T:.3g} from a guess of {guess:.3g}): no periodic "
        "orbit near the guess (a torus, or an orbit periodic only up to a symmetry the "
        "model does not declare?); stability unknown"
    )


@float64
def refine_orbit(
    model: ODEModel,
    guess,
    period: int = 1,
    *,
    time: float | None = None,
    settings: Settings | None = None,
) -> Orbit:
    """Refine a periodic orbit from a `guess` state by Newton's method; stable or not.

    **Arguments:**

    - `model`: any `ODEModel`, smooth or hybrid.
    - `guess`: a state near the orbit (e.g. a trial's final state, or an attractor's
        `representative`).
    - `period`: forced models: the period in forcing periods. Autonomous models:
        the number of returns to the section (reported only).
    - `time`: autonomous models: a guess of the period in time units (required).
    - `settings`: integration settings (the model's by default): the orbit is that
        of the discretised flow the ensemble integrates.

    **Returns:** an `Orbit` with the refined state, period, multipliers and `stable`.
    A saddle (a multiplier of modulus > 1) is returned like any other orbit: this is
    how to characterise the unstable orbits that sampling only glimpses. When Newton
    does not converge (`orbit.converged` False: the residual stayed at or above
    `newton_tol` after `newton_iterations` steps), `orbit.stable` is None: unknown,
    neither stable nor a saddle; check `converged` (or `stable is not None`) before
    reading `stable` as a bool.
    """
    guess = check_state(guess, model.dim, "guess")
    period = check_positive_int(period, "period", maximum=INT32_MAX)
    if time is not None and not (is_real(time) and math.isfinite(time) and time > 0):
        raise ValueError(f"`time` (a guess of the period) must be finite and > 0; got {time!r}.")
    shifts = symmetry.resolve(model).shifts
    # The orbit of the run's own fixed step; the dynamics alone (`core`): one compiled
    # Newton function for models alike.
    model, s = _forced_setup(model, settings)
    if model.period is not None:
        fun = lambda y: _forced_residual(model, s.engine, y, period)  # noqa: E731
        y, res, J = _newton(fun, guess, s)
        mult = _eigvals(J + np.eye(model.dim))  # dPhi_P/dy
        family = symmetry.family_dimension(shifts)
        return Orbit(
            state=_wrap(model, np.asarray(y)),
            period=period,
            period_time=period * float(model.period),
            multipliers=mult,
            eigenvalues=np.zeros(0, complex),
            residual=res,
            converged=res < s.newton_tol,
            family=family,
            **_verdict(np.abs(mult) - 1, J + np.eye(model.dim), res, s, family),
        )
    if time is None or not time > 0:
        raise ValueError(
            f"`time` (a guess of the period, > 0) is needed for autonomous models; got {time!r}."
        )
    # Steps rounded up to a multiple of 32: orbits of similar periods share one
    # compiled function (a step at most ~10% below dt for periods above ~3 s at 0.01).
    steps = 32 * max(1, math.ceil(time / s.dt / 32))
    scaled = _rescaled(model, steps)
    y_ref = jnp.asarray(guess)
    f_ref = model.vector_field(0.0, y_ref, model.args)
    # A shift per group unless the flow runs along the groups (a rigid rotation of the
    # family, where the period and the shift would be one unknown): then it closes.
    drift = shifts if symmetry.family_dimension(shifts, np.asarray(f_ref)) == len(shifts) else ()
    fun = lambda z: _autonomous_residual(model, scaled, z, y_ref, f_ref, drift)  # noqa: E731
    z, res, J = _newton(fun, np.concatenate([guess, [time], np.zeros(len(drift))]), s)
    y, T, d = z[: model.dim], float(z[model.dim]), model.dim
    note = _collapsed(T, time, s)
    if note:  # Phi_0(y) = y: the trivial root, no orbit
        res, T = math.nan, math.nan
    mult = _eigvals(J[:d, :d] + np.eye(d))  # dPhi_T/dy
    mult = np.delete(mult, np.argmin(np.abs(mult - 1)))  # the trivial one, along the flow
    family = symmetry.family_dimension(shifts, np.asarray(model.vector_field(0.0, y, model.args)))
    return Orbit(
        state=_wrap(model, np.asarray(y)),
        period=period,
        period_time=T,
        multipliers=mult,
        eigenvalues=np.zeros(0, complex),
        residual=res,
        converged=res < s.newton_tol,
        autonomous=True,
        family=family,
        note=note,
        **_verdict(np.abs(mult) - 1, J[:d, :d] + np.eye(d), res, s, family),
    )
