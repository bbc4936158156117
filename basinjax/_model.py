"""Models: pure JAX vector fields with the metadata the method needs.

`ODEModel` is a smooth system `dy/dt = f(t, y, args)`. `period` tells whether it is
forced (stroboscopic sampling once per period) or autonomous; `angles` names the
coordinates that live on the circle. A model may carry `templates`, which name the
attractors it is known to have.
"""

import copy
from collections.abc import Callable, Mapping
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._settings import Settings
from ._validate import check_args, check_model_fields, check_vector_field_output


class AttractorTemplate(eqx.Module):
    """Names an attractor by what it looks like.

    **Arguments:**

    - `name`: the name reported in results (e.g. `"I"`).
    - `predicate`: `predicate(desc) -> bool`, called on the host with the attractor's
        description, an immutable `Attractor` record (`basinjax._identify.attractor`,
        where each field is documented) read like a dict: `desc["kind"]` (a `Kind`,
        equal to `"fixed_point"`, `"periodic"`, `"rotation"`, `"limit_cycle"`,
        `"chaotic"`, `"quasiperiodic"` or `"irregular"`), `desc["period"]`,
        `desc["winding"]`, `desc["lo"]`, `desc["hi"]` always; `min`, `max`, `mean`,
        `std`, `winding_rate`, `events_hit`, `events`, `event_min`, `event_max`,
        `period_time`, and with `linear_stability` `stable`, `stability_note`,
        `lyapunov_max`, `lyapunov_error`, `lyapunov`, `multipliers`, `eigenvalues`,
        `multiplier_max`, `newton_residual`, `refined_state` where they apply: a field
        that does not apply is absent (`"mean" in desc` is False, `desc.get("mean",
        x)` is x). Dicts are keyed by state coordinate, or by embedded coordinate
        (angles embed as `cos(name)`, `sin(name)`). See `docs/attractors.md`; e.g.
        `lambda d: d["kind"] == "chaotic" and d["mean"]["s"] > 0`.
    - `description`: one line for people, stored with the result.
    """

    name: str = eqx.field(static=True)
    predicate: Callable[[dict], bool] = eqx.field(static=True)
    description: str = eqx.field(static=True, default="")


class ODEModel(eqx.Module):
    """A dynamical system `dy/dt = vector_field(t, y, args)`.

    **Arguments:**

    - `vector_field`: a pure JAX function of one state `y` (1-D, ordered as `names`);
        written for one trial, basinjax vmaps it.
    - `names`: the state coordinates, e.g. `("x", "phi", "xdot", "phidot")`.
    - `args`: parameters passed to `vector_field` (a dict of floats is recorded as
        provenance).
    - `period`: forcing period of a forced system (samples are taken once a period);
        `None` for an autonomous system.
    - `angles`: names of coordinates on the circle; `vector_field` must be 2*pi
        periodic in them. They are wrapped and their rotations are detected.
    - `templates`: `AttractorTemplate`s naming known attractors.
    - `settings`: a `Settings` overriding `basinjax.defaults` for this model.
    - `name`: recorded in results.
    - `labels`: LaTeX labels for plots, `{name: r"$\\dot{x}$"}`.
    - `events`, `reset`: make the model hybrid (impacts, switches).
        `events(y, args)` returns an array of surfaces, positive where the state is
        admissible; when one reaches 0 during a step, the crossing is located, the
        state is put on the surface and replaced by `reset(y, j, args)` (j: which
        surface), and integration goes on. See docs/models.md (hybrid models).
    - `constraint`: `constraint(y, args) -> bool`, the admissible initial conditions;
        sampling draws only those. Defaults to "every event surface positive".
    - `section`: `section(y, args) -> scalar`, a Poincare section of an autonomous
        model: one *return* is counted each time it goes from positive to
        non-positive (e.g. a velocity: one return per swing). With it, each attractor
        is described by its period (returns per period, and time) and its events per
        period (see docs/attractors.md).
    - `symmetry`: continuous shift symmetries of the field, quotiented out before
        trials are grouped (see `basinjax._identify.symmetry` and docs/attractors.md):
        `"auto"` (default) finds them (smooth models only), `None` declares none, or
        groups of coordinate names that shift together, e.g.
        `[("theta0", "theta1", "theta2")]` (checked on the field: a group that is not
        a symmetry is refused).
    - `features`: `features(y, args) -> 1-D array`, what decides the outcome where the
        researcher knows it (e.g. each node's frequency: synchronous or not). Every
        settled trial is followed `window` blocks more; trials whose features agree
        within basinjax's statistical rule are one attractor (`_run/featurize.py`).
    """

    vector_field: Callable = eqx.field(static=True)
    names: tuple[str, ...] = eqx.field(static=True)
    args: Any = None
    period: float | None = eqx.field(static=True, default=None)
    angles: tuple[str, ...] = eqx.field(static=True, default=())
    templates: tuple[AttractorTemplate, ...] = eqx.field(static=True, default=())
    settings: Settings | None = eqx.field(static=True, default=None)
    name: str = eqx.field(static=True, default="ODEModel")
    labels: tuple[tuple[str, str], ...] = eqx.field(static=True, default=())
    events: Callable | None = eqx.field(static=True, default=None)
    reset: Callable | None = eqx.field(static=True, default=None)
    constraint: Callable | None = eqx.field(static=True, default=None)
    section: Callable | None = eqx.field(static=True, default=None)
    n_events: int = eqx.field(static=True, default=0)  # event surfaces; 0 if smooth
    symmetry: object = eqx.field(static=True, default="auto")  # as given
    shifts: tuple[tuple[int, ...], ...] | None = eqx.field(static=True, default=None)  # None: auto
    features: Callable | None = eqx.field(static=True, default=None)

    def __init__(
        self,
        vector_field: Callable,
        names,
        *,
        args: Any = None,
        period: float | None = None,
        angles=(),
        templates=(),
        settings: Settings | None = None,
        name: str = "ODEModel",
        labels: Mapping[str, str] | None = None,
        events: Callable | None = None,
        reset: Callable | None = None,
        constraint: Callable | None = None,
        section: Callable | None = None,
        symmetry="auto",
        features: Callable | None = None,
    ):
        names, angles, period = check_model_fields(vector_field, names, period, angles)
        for t in templates:
            if not isinstance(t, AttractorTemplate):
                raise TypeError(f"`templates` must hold AttractorTemplate; got {t!r}.")
        if settings is not None and not isinstance(settings, Settings):
            raise TypeError(f"`settings` must be a basinjax.Settings; got {settings!r}.")
        check_args(args, str(name))
        self.vector_field = vector_field
        self.names = names
        self.args = args
        self.period = period
        self.angles = angles
        self.templates = tuple(templates)
        self.settings = settings
        self.name = str(name)
        self.labels = tuple((labels or {}).items())
        if (events is None) != (reset is None):
            raise ValueError("`events` and `reset` go together: give both or neither.")
        hooks = {"events": events, "reset": reset, "constraint": constraint, "section": section}
        for name_, fn in hooks.items():
            if fn is not None and not callable(fn):
                raise TypeError(f"`{name_}` must be callable; got {fn!r}.")
        if section is not None and period is not None:
            raise ValueError("`section` is for autonomous models (`period` must be None).")
        self.events = events
        self.reset = reset
        self.constraint = constraint
        self.section = section
        if features is not None and not callable(features):
            raise TypeError(
                f"`features` must be callable, features(y, args) -> array; got {features!r}."
            )
        self.features = features
        if features is not None:
            _feature_count(features, len(names), args)
        self.n_events = 0 if events is None else _count_surfaces(events, len(names), args)
        if reset is not None:
            _check_reset(reset, len(names), args)
        self.symmetry, self.shifts = _symmetry_spec(symmetry, names, angles)

    @property
    def dim(self) -> int:
        return len(self.names)

    @property
    def discrete(self) -> bool:
        """Whether this is a discrete-time map (`MapModel`): one block, one iteration."""
        return False

    def core(self) -> "ODEModel":
        """The dynamics alone (no templates, names or settings): models that differ only
        in those share compiled functions."""
        return ODEModel(
            self.vector_field, self.names, args=self.args, period=self.period,
            angles=self.angles, events=self.events, reset=self.reset, section=self.section,
        )  # fmt: skip

    @property
    def angle_index(self) -> tuple[int, ...]:
        return tuple(self.names.index(a) for a in self.angles)

    @property
    def embedded_names(self) -> tuple[str, ...]:
        """Coordinates of the embedded state: angles become `cos(a)`, `sin(a)`."""
        out = []
        for n in self.names:
            out += [f"cos({n})", f"sin({n})"] if n in self.angles else [n]
        return tuple(out)

    @property
    def constrained(self) -> bool:
        """Whether initial conditions must satisfy a constraint (see `admissible`)."""
        return self.constraint is not None or self.events is not None

    def admissible(self, y, args=None):
        """Whether initial condition `y` is admissible (JAX, one state)."""
        args = self.args if args is None else args
        if self.constraint is not None:
            return jnp.asarray(self.constraint(y, args), bool)
        if self.events is not None:
            return jnp.all(self.events(y, args) > 0)
        return jnp.asarray(True)

    def label_of(self, name: str) -> str:
        return dict(self.labels).get(name, name)

    def params(self) -> dict[str, float]:
        """Scalar parameters in `args`, for provenance (other args are not recorded)."""
        if not isinstance(self.args, Mapping):
            return {}
        out = {}
        for key, value in self.args.items():
            arr = np.asarray(value)
            if arr.ndim == 0 and np.issubdtype(arr.dtype, np.number):
                out[str(key)] = float(arr)
        return out

    def with_args(self, **changes) -> "ODEModel":
        """A copy with some `args` entries replaced (models are immutable)."""
        new = dict(self.args or {})
        unknown = set(changes) - set(new)
        if unknown:
            raise ValueError(
                f"`{sorted(unknown)}` are not parameters of {self.name}; it has {sorted(new)}."
            )
        for key, value in changes.items():
            old = new[key]  # a number where an array was: the same type, no retracing
            number = not isinstance(value, jax.Array) and np.ndim(value) == 0
            if isinstance(old, np.ndarray | jax.Array) and number:
                value = np.asarray(value, old.dtype)
            new[key] = value
        check_args(new, self.name)
        out = eqx.tree_at(lambda m: m.args, self, new)
        if self.symmetry == "auto":  # found again for the new parameters, when needed
            object.__setattr__(out, "shifts", None)
        return out

    def with_shifts(self, shifts) -> "ODEModel":
        """A copy with its shift symmetries resolved (`_identify.symmetry.resolve`)."""
        out = copy.copy(self)
        object.__setattr__(out, "shifts", tuple(tuple(int(i) for i in g) for g in shifts))
        return out

    def check_vector_field(self, dtype) -> None:
        """Trace `vector_field` once abstractly and check its output shape and dtype."""
        y = jax.ShapeDtypeStruct((self.dim,), dtype)
        t = jax.ShapeDtypeStruct((), dtype)
        try:
            out = jax.eval_shape(self.vector_field, t, y, self.args)
        except Exception as e:  # the user's function failed to trace: say so plainly
            raise ValueError(
                f"`vector_field` of {self.name} failed when called as "
                f"f(t, y, args) with y of shape ({self.dim},): "
                f"{type(e).__name__}: {e}"
            ) from e
        check_vector_field_output(out, self.dim, self.name)


def batch_field(model) -> Callable | None:
    """The model's own field of a batch of states (state, lane), lanes last, where its
    vector field offers one (`basinjax_batch_field`: a network's, `models.network`) and
    the model has no events; None otherwise. The engine steps it instead of the vmapped
    vector field, and a store's model identity hashes it (one rule for both)."""
    if model.discrete or model.events is not None:
        return None
    return getattr(model.vector_field, "basinjax_batch_field", None)


def _symmetry_spec(symmetry, names, angles):
    """(`symmetry` as given, its groups as indices or None for "auto")."""
    if isinstance(symmetry, str):
        if symmetry != "auto":
            raise ValueError(
                f'`symmetry` must be "auto", None or groups of names; got {symmetry!r}.'
            )
        return "auto", None
    if symmetry is None:
        return None, ()
    groups = []
    try:
        groups = [tuple(str(n) for n in g) for g in symmetry]
    except TypeError:
        raise TypeError(
            f"`symmetry` must be groups of coordinate names, e.g. [('a', 'b')]; got {symmetry!r}."
        ) from None
    seen: set = set()
    for g in groups:
        unknown = [n for n in g if n not in names]
        if unknown or len(set(g)) < len(g) or len(g) < 2 or seen & set(g):
            raise ValueError(
                f"`symmetry` group {g} must name >= 2 coordinates of {names}, each once and "
                f"in one group only{f'; unknown: {unknown}' if unknown else ''}."
            )
        if len({n in angles for n in g}) > 1:
            raise ValueError(f"`symmetry` group {g} mixes angles and other coordinates.")
        seen |= set(g)
    spec = tuple(groups)
    return spec, tuple(tuple(names.index(n) for n in g) for g in spec)


def _feature_count(features: Callable, dim: int, args) -> int:
    """Trace `features` once abstractly: it must return a non-empty 1-D array."""
    return _traced_length(features, "features", dim, args, "a non-empty 1-D array", empty=False)


def _count_surfaces(events: Callable, dim: int, args) -> int:
    """Trace `events` once abstractly: how many surfaces it returns (a 1-D array)."""
    return _traced_length(events, "events", dim, args, "a 1-D array of surfaces", empty=True)


def _check_reset(reset: Callable, dim: int, args) -> None:
    """Trace `reset` once abstractly: it must return a state of shape (dim,)."""
    y = jax.ShapeDtypeStruct((dim,), np.float64)
    j = jax.ShapeDtypeStruct((), np.int32)
    try:
        out = jax.eval_shape(lambda y, j: reset(y, j, args), y, j)
    except Exception as e:  # the user's function failed to trace: say so plainly
        raise ValueError(
            f"`reset` failed when called as reset(y, j, args) with y of shape ({dim},) and "
            f"j a surface index: {type(e).__name__}: {e}"
        ) from e
    if getattr(out, "shape", None) != (dim,):
        raise ValueError(
            f"`reset` must return the state after the event, shape ({dim},); got "
            f"{getattr(out, 'shape', type(out).__name__)}."
        )


def _traced_length(fn: Callable, name: str, dim: int, args, what: str, *, empty: bool) -> int:
    """The length of the 1-D array `fn(y, args)` returns, traced abstractly; a clear
    error naming `name` where it fails or returns anything else."""
    y = jax.ShapeDtypeStruct((dim,), np.float64)
    try:
        out = jax.eval_shape(lambda y: fn(y, args), y)
    except Exception as e:  # the user's function failed to trace: say so plainly
        raise ValueError(
            f"`{name}` failed when called as {name}(y, args) with y of shape ({dim},): "
            f"{type(e).__name__}: {e}"
        ) from e
    if getattr(out, "ndim", None) != 1 or not (empty or out.shape[0]):
        raise ValueError(f"`{name}` must return {what}; got shape {getattr(out, 'shape', out)}.")
    return int(out.shape[0])
