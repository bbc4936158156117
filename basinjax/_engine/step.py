"""One block of integration for a batch of trials: fixed steps of RK4 (or of a diffrax
solver, the reference path), impacts located inside the step, each trial reduced to
its `BlockRecord`.

A block is one forcing period for a forced model, `sample_dt` for an autonomous one:
a fixed number of steps (a static trip count, so a GPU syncs with the host once per
block, not once per step). Dense trajectories never leave this module.
"""

import dataclasses
import functools as ft
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from .. import defaults
from .._identify import symmetry
from .._identify.record import BlockRecord, Layout
from .._model import ODEModel, batch_field
from .._settings import Settings
from .._validate import unset_root_tolerances
from . import fastmath
from .rk4 import extremes, rk4_slopes


class Block(NamedTuple):
    """One block of integration: its duration (model time) and its fixed steps."""

    duration: float
    steps: int


def block_steps(model: ODEModel, s: Settings) -> Block:
    """The block of this model and these settings (a map's: one iteration)."""
    if model.discrete:
        return Block(1.0, 1)
    if model.period is not None:
        return Block(model.period, s.steps_per_period)
    return Block(s.sample_dt, max(1, int(round(s.sample_dt / s.dt))))


def _start_time(lay: Layout, duration: float, k):
    # A forced model's vector field is periodic in t with its period, so every block
    # starts at t = 0: the time is then the same for all lanes, and the forcing term
    # is computed once per step for the whole batch instead of once per lane.
    return 0.0 if lay.forced else k * duration


def _same(x):
    """What a block's extremes are taken of: the state (`q` below), or where the lane
    pool asks for them, a model's chained coordinates (`integrate_blocks`)."""
    return x


def _steps_one(model: ODEModel, s: Settings, t0, y, q=_same):
    """One trial through one block with any diffrax solver: (end, lo, hi)."""
    import diffrax

    if s.stepsize_controller is not None:
        return _adaptive_one(model, s, t0, y, q)
    duration, n = block_steps(model, s)
    h = duration / n
    term = diffrax.ODETerm(model.vector_field)
    state = s.solver.init(term, t0, t0 + h, y, model.args)

    def body(i, c):
        y, state, lo, hi = c
        t = t0 + i * h
        y, _, _, state, _ = s.solver.step(term, t, t + h, y, model.args, state, False)
        return y, state, jnp.minimum(lo, q(y)), jnp.maximum(hi, q(y))

    y1, _, lo, hi = jax.lax.fori_loop(0, n, body, (y, state, q(y), q(y)))
    return y1, lo, hi


def _adaptive_one(model: ODEModel, s: Settings, t0, y, q=_same):
    """One trial through one block at its own steps: a diffrax solver's error estimate
    and `s.stepsize_controller` choose them, the last one cut to end on the block's
    end, so every lane ends the block at the same time however many steps it took.
    Under `vmap` the block costs as many steps as its slowest lane needs, at most
    `defaults.ADAPTIVE_STEP_FACTOR` times the fixed steps of the block; a lane that
    reaches that cap takes the rest of the block in one unchecked step."""
    import diffrax

    duration, n = block_steps(model, s)
    t1, h0, cap = t0 + duration, duration / n, defaults.ADAPTIVE_STEP_FACTOR * n
    term, ctrl = diffrax.ODETerm(model.vector_field), s.stepsize_controller
    solver = _root_tolerances(s.solver, ctrl)
    order = solver.error_order(term)
    _, cstate = ctrl.init(term, t0, t0 + h0, y, h0, model.args, solver.func, order)
    state = solver.init(term, t0, t0 + h0, y, model.args)

    def f(t, y):
        return model.vector_field(t, y, model.args)

    def body(c):
        t, h, y, f0, state, cstate, lo, hi, k = c
        last = (t + h >= t1) | (k + 1 >= cap)
        t_next = jnp.where(last, t1, t + h)
        y1, err, _, state1, _ = solver.step(term, t, t_next, y, model.args, state, False)
        keep, t_from, t_to, _, cstate1, _ = ctrl.adapt_step_size(
            t, t_next, y, y1, model.args, err, order, cstate
        )
        keep = keep | (k + 1 >= cap)
        pick = lambda a, b: jax.tree.map(lambda u, v: jnp.where(keep, u, v), a, b)  # noqa: E731
        f1 = f(t_next, y1)  # the slope at the step's end: the next step's start
        hh = t_next - t  # extremes between the steps, as the RK4 path takes them
        lo, hi = pick(extremes(lo, hi, q(y), q(y1), q(hh * f0), q(hh * f1)), (lo, hi))
        y, f0, state = pick(y1, y), pick(f1, f0), pick(state1, state)
        t = jnp.where(keep, t_next, t)
        h = jnp.maximum(t_to - t_from, 1e-12 * duration)  # the controller's next step
        return t, h, y, f0, state, cstate1, lo, hi, k + 1

    def more(c):
        return c[0] < t1

    t0 = jnp.asarray(t0, y.dtype)
    start = (t0, jnp.asarray(h0, y.dtype), y, f(t0, y), state, cstate, q(y), q(y), 0)
    out = jax.lax.while_loop(more, body, start)
    return out[2], out[6], out[7]


def _root_tolerances(solver, ctrl):
    """An implicit solver whose root finder leaves its tolerances to the step-size
    controller gets the controller's, as `diffrax.diffeqsolve` gives them."""
    import equinox as eqx

    names = unset_root_tolerances(solver)
    if not names:
        return solver
    where = lambda x: tuple(getattr(x.root_finder, a) for a in names)  # noqa: E731
    return eqx.tree_at(where, solver, tuple(getattr(ctrl, a) for a in names))


def _steps_batch(model: ODEModel, s: Settings, t0, Y, q=_same):
    """A batch (lane, state) through one block of fixed steps: (end, lo, hi, hits,
    section). Smooth models step with a diffrax solver (`_smooth_batch`), hybrid ones
    with RK4 and located impacts (`_engine.events`), maps by their iteration.

    The loop runs on the transposed (state, lane) arrays, lanes innermost: measured
    13% faster per step on CPU than the lane-major layout `vmap` gives by default.
    `hits` counts, per lane and surface, the events of a hybrid model, `section` holds
    the state at the last event on each surface (see `_engine.events`).
    """
    from . import events

    duration, n = block_steps(model, s)
    h = duration / n
    hybrid = model.events is not None
    t_axis = 0 if hybrid or jnp.ndim(t0) else None
    vf = _batch_field(model, t_axis)
    # Auto: CPU and smooth models. For the bell (hybrid) it measured 14% slower warm,
    # and its compilations longer: the event code calls the vector field in many places.
    auto = False if hybrid else None
    if fastmath.use_on(jax.default_backend(), auto if s.fast_math is None else s.fast_math):
        vf = fastmath.vectorized(vf, strict=False)  # the fallback's flag costs 2-4x

    def f(t, y):
        return vf(t, y, model.args)

    Yt = Y.T
    L = Y.shape[0]
    if not (hybrid or model.discrete):
        y1, lo, hi = _smooth_batch(model, s, f, t0, Yt, q)
        hits = jnp.zeros((0, L), Y.dtype)
        return y1.T, lo.T, hi.T, hits.T, jnp.zeros((L, 0, model.dim), Y.dtype)

    def body(i, c):
        y, lo, hi, hits, last = c
        t = t0 + i * h
        if hybrid:
            y, new, section = events.step(model, f, t, y, h)
            hits = hits + new
            last = jnp.where(new[:, None, :] > 0, section, last)
        else:  # a map: `f` is its iteration (`_iteration`)
            y = f(t, y)
        # Extremes of the raw state: no trigonometry per step. Angles are continuous
        # within a block (wrapped only at its end), so their extremes are too.
        return y, jnp.minimum(lo, y), jnp.maximum(hi, y), hits, last

    hits = jnp.zeros((model.n_events, L), jnp.int32)
    last = jnp.full((model.n_events, model.dim, L), jnp.nan, Y.dtype)
    y1, lo, hi, hits, last = jax.lax.fori_loop(0, n, body, (Yt, Yt, Yt, hits, last))
    return y1.T, lo.T, hi.T, hits.astype(Y.dtype).T, jnp.moveaxis(last, -1, 0)


def _batch_field(model: ODEModel, t_axis):
    """The field of a batch (state, lane): the model's own batch field where its vector
    field offers one (`basinjax_batch_field`: a network's, `models.network`; faster
    than `vmap`, the same values), the vector field (or a map's iteration) vmapped over
    the lanes otherwise."""
    if model.discrete:
        return jax.vmap(_iteration(model), in_axes=(t_axis, 1, None), out_axes=1)
    own = batch_field(model)
    return own or jax.vmap(model.vector_field, in_axes=(t_axis, 1, None), out_axes=1)


def _smooth_batch(model: ODEModel, s: Settings, f, t0, Yt, q):
    """A smooth model's batch (state, lane) through one block of fixed steps:
    (end, lo, hi). The steps are RK4 written out (`s.solver` None) or `solver.step` of
    any explicit diffrax solver, in the same loop. An autonomous model's extremes are
    taken between the steps with the slopes at the step's ends, as its settle test
    compares them; a forced one's at the steps."""
    duration, n = block_steps(model, s)
    h = duration / n
    advance, state = _stepper(s, f, t0, Yt, h)
    autonomous = model.period is None

    def body(i, c):
        y, lo, hi, state = c
        y1, m0, m1, state = advance(i * h, y, state)
        if autonomous and m0 is not None:
            lo, hi = extremes(lo, hi, q(y), q(y1), q(m0), q(m1))
        else:
            lo, hi = jnp.minimum(lo, q(y1)), jnp.maximum(hi, q(y1))
        return y1, lo, hi, state

    y1, lo, hi, _ = jax.lax.fori_loop(0, n, body, (Yt, q(Yt), q(Yt), state))
    return y1, lo, hi


def _stepper(s: Settings, f, t0, Yt, h: float):
    """(advance, state): `advance(t, y, state) -> (y1, h f(y), ~h f(y1), state)`, t
    from the block's start (`t0`: 0, or one per lane), the slopes None where the
    solver's stages do not give them (they are diffrax's k-space values: times h).

    RK4 is written out by default, rather than stepped as diffrax's RK4 tableau
    (`rk4_solver()`), which costs the same: diffrax sums the stages in another
    order, so the last bit of a step differs, and on Case 2's chaotic transients that
    moved 536 of the 2,000 golden trials to another attractor (probabilities within
    paired statistics). The written-out step keeps every golden run bit for bit."""
    if s.solver is None:

        def rk4_step(t, y, state):
            y1, k1, k4 = rk4_slopes(f, t0 + t, y, h)
            return y1, h * k1, h * k4, state

        return rk4_step, None
    import diffrax

    term = diffrax.ODETerm(lambda t, y, args: f(t0 + t, y))
    solver = _lax_stages(s.solver)
    tableau = getattr(solver, "tableau", None)
    # The stages give the slopes at both ends where the last is taken at the step's
    # end (c = 1: RK4, Heun, the FSAL solvers); otherwise extremes at the steps only.
    ends = tableau is not None and float(np.asarray(tableau.c)[-1]) == 1.0

    def solver_step(t, y, state):
        y1, _, dense, state, _ = solver.step(term, t, t + h, y, None, state, False)
        k = dense["k"] if ends else None
        return y1, None if k is None else k[0], None if k is None else k[-1], state

    return solver_step, solver.init(term, 0.0, h, Yt, None)


def _iteration(model: ODEModel):
    """A map's iteration as a field's signature, f(t, y, args) -> next y."""
    from .._maps import advance

    return lambda t, y, args: advance(model.step, model.angle_index, y, args)


def record(lay: Layout, y0, y1, lo, hi, events) -> tuple[Array, BlockRecord]:
    """One trial's block, from its start `y0` and end `y1`, the extremes over its steps
    and its `events` (hits, section): (wrapped end, record)."""
    hits, section = events
    ang = jnp.array(lay.angles, dtype=int)
    advance = y1[ang] - y0[ang]
    # Wrap angles to [-pi, pi) so that long rotations keep full precision.
    y1 = y1.at[ang].set(jnp.mod(y1[ang] + jnp.pi, 2 * jnp.pi) - jnp.pi)
    return y1, BlockRecord(lay.embed(y1), lo, hi, advance, hits.astype(y1.dtype), section)


def batched(model: ODEModel, s: Settings) -> bool:
    """Whether the batch path steps this model: the default RK4, or any explicit diffrax
    solver at fixed steps on a smooth model (an implicit one would solve for the whole
    batch at once; it steps each lane instead, as adaptive steps do)."""
    if s.solver is None:
        return True
    import diffrax

    explicit = not isinstance(s.solver, diffrax.AbstractImplicitSolver)
    return explicit and s.stepsize_controller is None and model.events is None


def differentiable(model: ODEModel, s: Settings) -> Settings:
    """Settings whose block map forward-mode autodiff can enter (Floquet's `jacfwd`,
    Lyapunov's `linearize`): the same explicit solver at the same fixed steps, its
    stages in a plain `lax` loop (diffrax's default loop is reverse-mode only); RK4
    where the batch loop does not step the model (adaptive or implicit steps, a
    solver on a hybrid model)."""
    s = fixed_step(model, s)
    if s.solver is not None and hasattr(s.solver, "scan_kind"):
        return s.replace(solver=dataclasses.replace(s.solver, scan_kind="lax"))
    return s


def _lax_stages(solver):
    """The solver with its stages in a plain `lax` loop where it has the choice: inside
    the engine's loop diffrax's default (a checkpointed loop, for reverse mode) only
    costs; measured 7.8x RK4's time per trial for Tsit5 on Case 1 with it."""
    if hasattr(solver, "scan_kind") and solver.scan_kind is None:
        return dataclasses.replace(solver, scan_kind="lax")
    return solver


def fixed_step(model: ODEModel, s: Settings) -> Settings:
    """The run's own fixed step where the batch loop steps it (`batched`), RK4 at the
    same fixed step otherwise (adaptive or implicit steps, a solver on a hybrid
    model): what the analyses that follow trials block by block integrate with."""
    if batched(model, s):
        return s
    return s.replace(solver=None, stepsize_controller=None)


def integrate_blocks(model: ODEModel, s: Settings, k, Y, chained: bool = False):
    """Integrate a batch of trials over their blocks `k`: (wrapped end states, records).
    With `chained` (the lane pool, for its settle test) the records of a model with
    `Layout.chained` hold the extremes of its chained coordinates; otherwise of the state."""
    lay = Layout.of(model)
    chained = chained and lay.chained
    q = ft.partial(symmetry.chained, lay, axis=0) if chained else _same
    duration, n = block_steps(model, s)
    t0 = _start_time(lay, duration, k)
    if batched(model, s):
        Y1, lo, hi, hits, section = _steps_batch(model, s, t0, Y, q)
    elif model.events is not None:  # the reference path of a hybrid model
        from .events import diffrax_block

        one = lambda t, y: diffrax_block(model, s.solver, t, y, duration, n)  # noqa: E731
        t0 = jnp.broadcast_to(jnp.asarray(t0, Y.dtype), Y.shape[:1])
        Y1, lo, hi, hits, section = jax.vmap(one)(t0, Y)
    else:
        t_axis = None if lay.forced else 0
        one = jax.vmap(lambda t, y: _steps_one(model, s, t, y, q), in_axes=(t_axis, 0))
        Y1, lo, hi = one(t0, Y)
        hits = jnp.zeros((Y.shape[0], 0), Y.dtype)
        section = jnp.zeros((Y.shape[0], 0, lay.dim), Y.dtype)
    if chained:  # each chained angle difference starts its block in [-pi, pi)
        turns = symmetry.chain_turns(lay, Y)
        lo, hi = lo - turns, hi - turns
    return jax.vmap(lambda *a: record(lay, *a))(Y, Y1, lo, hi, (hits, section))


def integrate_block(model: ODEModel, s: Settings, k, y):
    """Integrate one trial over block `k` from `y`: (wrapped end state, record)."""
    Y1, R = integrate_blocks(model, s, jnp.asarray(k)[None], y[None])
    return Y1[0], jax.tree.map(lambda a: a[0], R)


_RECORD_SHAPES: dict = {}


def record_shapes(model: ODEModel, s: Settings, dtype) -> BlockRecord:
    """The shapes of one trial's record (abstract: nothing is integrated). They follow
    from the model's layout, so they are traced once per layout, settings and dtype."""
    key = (Layout.of(model), s, np.dtype(dtype))
    if key not in _RECORD_SHAPES:
        y = jax.ShapeDtypeStruct((1, model.dim), dtype)
        k = jax.ShapeDtypeStruct((1,), jnp.int32)
        one = jax.eval_shape(lambda k, y: integrate_blocks(model, s, k, y)[1], k, y)
        shapes = jax.tree.map(lambda a: jax.ShapeDtypeStruct(a.shape[1:], a.dtype), one)
        _RECORD_SHAPES[key] = shapes
    return _RECORD_SHAPES[key]


def as_dtype(name: str):
    return np.float64 if name == "float64" else np.float32


def in_dtype(model: ODEModel, dtype) -> ODEModel:
    """The model with its floating `args` in the run's dtype (a copy: the user's model
    is unchanged), so that a float32 run is float32 throughout; float64 runs take the
    model as it is (python numbers stay weakly typed, results bit for bit)."""
    if np.dtype(dtype) == np.float64 or model.args is None:
        return model

    def cast(x):
        if isinstance(x, bool | int) or not np.issubdtype(np.asarray(x).dtype, np.floating):
            return x
        return np.asarray(x, dtype)

    return eqx.tree_at(lambda m: m.args, model, jax.tree.map(cast, model.args))
