"""The description of one attractor: a typed, immutable record that templates read.

`naming.describe` builds an `Attractor` from a table entry's features; the linear
analysis (`basinjax._linear.kinds`) returns a copy with its kind and stability filled
in; the result Dataset, the table, the merging of entries and the names read it.
A model's `AttractorTemplate` predicates see it too, through the read-only mapping
interface of a description: `d["kind"]`, `d.get("period_time", nan)`,
`"mean" in d`, `dict(d)`.
"""

import dataclasses
import enum
from collections.abc import Iterator, Mapping
from typing import Any


class Kind(enum.StrEnum):
    """The kind of an attractor. A `str`: each member equals its value, so
    `d["kind"] == "chaotic"` holds for a chaotic attractor, as it always has."""

    FIXED_POINT = "fixed_point"  # at rest: every state coordinate constant
    PERIODIC = "periodic"  # a periodic orbit of a forced model (period >= 1, or 0: long)
    ROTATION = "rotation"  # a periodic orbit along which an angle turns
    LIMIT_CYCLE = "limit_cycle"  # a periodic orbit of an autonomous model
    CHAOTIC = "chaotic"  # irregular, largest Lyapunov exponent > 0
    QUASIPERIODIC = "quasiperiodic"  # irregular, largest exponent(s) zero: a torus
    IRREGULAR = "irregular"  # irregular, not (or not yet) told apart by its exponents
    TRANSIENT = "transient"  # chaotic, but trials leave it: a chaotic saddle (`escape_time`)

    @property
    def statistical(self) -> bool:
        """Kinds whose generated names are ordered by their statistics (`mean`)."""
        return self in (Kind.CHAOTIC, Kind.QUASIPERIODIC, Kind.IRREGULAR, Kind.TRANSIENT)


class _FrozenDict(dict):
    """A dict that refuses changes (equal to, and serialised as, a plain dict)."""

    def _refuse(self, *args, **kwargs):
        raise TypeError("an attractor's description is read-only; copy it with dict(...)")

    __setitem__ = __delitem__ = __ior__ = _refuse
    clear = pop = popitem = setdefault = update = _refuse

    def __reduce__(self):
        return _FrozenDict, (dict(self),)


class _FrozenList(list):
    """A list that refuses changes (equal to, and serialised as, a plain list)."""

    def _refuse(self, *args, **kwargs):
        raise TypeError("an attractor's description is read-only; copy it with list(...)")

    __setitem__ = __delitem__ = __iadd__ = __imul__ = _refuse
    append = extend = insert = pop = remove = clear = sort = reverse = _refuse

    def __reduce__(self):
        return _FrozenList, (list(self),)


def _freeze(value):
    if isinstance(value, dict):
        return _FrozenDict({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, list):
        return _FrozenList(_freeze(v) for v in value)
    if isinstance(value, tuple):
        return tuple(_freeze(v) for v in value)
    return value


State = Mapping[str, float]
"""`{coordinate: value}`, in the model's order (`names`, or `embedded_names`)."""


@dataclasses.dataclass(frozen=True, kw_only=True, repr=False)
class Attractor(Mapping):
    """What basinjax knows of one attractor.

    A frozen dataclass, not an `equinox.Module`: it lives on the host only (Python
    numbers, dicts and lists, never an array that a JAX transformation sees), so
    being a pytree would buy nothing, and a plain class is what a template's
    predicate, `pickle` and `json` expect. It is immutable, nested dicts and lists
    included; a changed copy is made with `dataclasses.replace` (or `.replace`).

    It is also a read-only `Mapping` of its fields to their values, the interface
    templates have always used: a field that is None is *absent* (`"lyapunov" in d`
    is False, `d["lyapunov"]` raises `KeyError`, `d.get("lyapunov", x)` is x), which
    is exactly when a description has lacked that key. `dict(d)` holds the fields
    present.

    Dicts map coordinate names to floats: state coordinates (`model.names`) or
    embedded ones (`model.embedded_names`: an angle `a` embeds as `cos(a)`,
    `sin(a)`). Lists run over the event surfaces, the Lyapunov spectrum, or the modes.

    **Always present:**

    - `kind`: a `Kind` (equal to its string: `"fixed_point"`, `"periodic"`,
        `"rotation"`, `"limit_cycle"`, `"chaotic"`, `"quasiperiodic"`, `"irregular"`;
        the last only with `linear_stability=False` or when the exponents decide
        nothing).
    - `period`: forcing periods of a forced model; returns to the Poincare `section`
        of an autonomous model that has one, else 0; 0 also when unknown (a forced
        orbit longer than `max_period`, or an irregular attractor).
    - `winding`: `{angle: turns per period}` (forced); autonomous: the direction of
        rotation, -1, 0 or +1. 0 for every angle of an irregular attractor.
    - `lo`, `hi`: `{state: extreme over the orbit}` (its steps; 0 for a rotating
        angle); for an irregular attractor the extremes over the Lyapunov run (NaN
        with `linear_stability=False`).

    **Present where they apply (else None):**

    - `min`, `max`: `{embedded: extreme over the stroboscopic samples}`, forced
        regular attractors.
    - `mean`: `{embedded: mean}`, over the stroboscopic samples (forced regular) or
        over the observed window (irregular).
    - `std`: `{embedded: standard deviation over the observed window}`, irregular.
    - `winding_rate`: `{angle: mean rate in radians per time unit}`, autonomous
        regular attractors.
    - `events_hit`: per event surface, 1 if the orbit reaches it, else 0 (NaN for an
        irregular attractor), hybrid models.
    - `events`: per event surface, events per period (NaN where the period is unknown:
        an autonomous model without `section`, or an irregular attractor), hybrid
        models.
    - `event_min`, `event_max`: per event surface, `{state: extreme of the state at
        its events}`, hybrid autonomous models.
    - `period_time`: the period in model time units (NaN: not found), autonomous
        models with a `section`, or whose orbit Newton refined.
    - `lyapunov`, `lyapunov_errors`: the leading Lyapunov exponents (per time unit,
        descending; the whole spectrum up to `defaults.LYAPUNOV_KIND_EXPONENTS`
        coordinates) and their standard errors, irregular attractors analysed.
    - `lyapunov_max`: the largest Lyapunov exponent per time unit (regular: from the
        multipliers, log|mu| / period, or the eigenvalues), every attractor analysed
        (regular ones whose orbit could be refined).
    - `lyapunov_error`: the standard error of `lyapunov_max` (NaN: from the
        linearisation).
    - `stable`: 1.0 linearly stable, 0.0 a saddle, 0.5 neutral (a multiplier on the
        unit circle, or an eigenvalue on the imaginary axis, within
        `defaults.NEUTRAL_TOL`'s tolerance, and none beyond), NaN undefined (chaotic,
        quasi-periodic) or unknown (Newton did not converge: see `stability_note`).
    - `stability_note`: why `stable` is unknown for a regular attractor: Newton's
        refinement did not converge (its residual, `newton_tol`, `newton_iterations`);
        absent when it converged, and for irregular attractors.
    - `multipliers`: Floquet multipliers (complex; for a fixed point of an autonomous
        model exp of the eigenvalues), regular attractors analysed.
    - `eigenvalues`: the Jacobian's eigenvalues (complex), fixed points of autonomous
        models; else an empty list.
    - `multiplier_max`: the largest modulus of `multipliers` (NaN: none).
    - `newton_residual`: the final residual (max norm) of the Newton refinement;
        `stable` is known only where it is below `newton_tol`.
    - `family_dim`: the dimension of the continuous family of such attractors it
        belongs to (0: isolated; 1: e.g. a circle of equilibria, every global phase
        shift of a synchronous state): the model's shift symmetries
        (`_identify.symmetry`), quotiented out before grouping, so the family is one
        attractor; its neutral directions are left out of `stable`. Regular
        attractors analysed.
    - `refined_state`: a state on the Newton-refined orbit (on the section where the
        model has one), ordered as `model.names`.
    - `kind_note`: why `kind` is `irregular` though the exponents said `chaotic` or
        `quasiperiodic`: that kind is impossible for the model (chaos in an autonomous
        flow of dimension 2 or less, or in a forced flow of dimension 1; a torus in an
        autonomous planar flow that is not itself a torus): a numerical artefact.
    - `escape_time`: for a `transient` entry, the mean time (model units) trials stay
        on it before they leave, estimated on the probes of `_run/recheck.py`.
    - `escape_time_min`: for a chaotic entry that none of those probes left, the 95%
        lower bound on the mean lifetime a transient would need: how far "attractor"
        was checked.
    - `user_features`: the means of the model's own `features` over its first trial's
        last `window` blocks (models with `features`: they decided the grouping).
    - `features`: `{name: value}`, every regular feature of the settle test
        (`_identify/settle.py`) by name, as the attractor table matched them: a
        feature added there is seen here with no other edit. Regular attractors.
    """

    kind: Kind
    period: int
    winding: State
    lo: State
    hi: State
    min: State | None = None
    max: State | None = None
    mean: State | None = None
    std: State | None = None
    winding_rate: State | None = None
    events_hit: list[float] | None = None
    events: list[float] | None = None
    event_min: list[State] | None = None
    event_max: list[State] | None = None
    period_time: float | None = None
    lyapunov: list[float] | None = None
    lyapunov_errors: list[float] | None = None
    lyapunov_max: float | None = None
    lyapunov_error: float | None = None
    stable: float | None = None
    stability_note: str | None = None
    multipliers: list[complex] | None = None
    eigenvalues: list[complex] | None = None
    multiplier_max: float | None = None
    newton_residual: float | None = None
    family_dim: int | None = None
    refined_state: list[float] | None = None
    features: dict[str, Any] | None = None
    kind_note: str | None = None
    escape_time: float | None = None
    escape_time_min: float | None = None
    user_features: list[float] | None = None

    def __post_init__(self):
        object.__setattr__(self, "kind", Kind(self.kind))
        for f in _FIELDS:
            value = getattr(self, f)
            if isinstance(value, dict | list | tuple):
                object.__setattr__(self, f, _freeze(value))

    def replace(self, **changes) -> "Attractor":
        """A copy with `changes` (a field set to None becomes absent)."""
        return dataclasses.replace(self, **changes)

    # The mapping of a description: the fields that are not None.
    def __getitem__(self, key: str) -> Any:
        value = getattr(self, key) if key in _FIELD_SET else None
        if value is None:
            raise KeyError(key)
        return value

    def __iter__(self) -> Iterator[str]:
        return (f for f in _FIELDS if getattr(self, f) is not None)

    def __len__(self) -> int:
        return sum(1 for _ in self)

    def __repr__(self) -> str:  # the fields present, `kind` as its string
        shown = (f"{k}={str(v)!r}" if k == "kind" else f"{k}={v!r}" for k, v in self.items())
        return f"Attractor({', '.join(shown)})"


_FIELDS = tuple(f.name for f in dataclasses.fields(Attractor))
_FIELD_SET = frozenset(_FIELDS)
