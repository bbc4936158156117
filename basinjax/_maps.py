"""Discrete-time maps: `y_{k+1} = step(y_k, args)` as first-class models.

A `MapModel` is an `ODEModel` whose block is one iteration: the engine applies `step`
once per block where it would integrate a forcing period, so everything built on the
stroboscopic samples of a forced model holds for a map unchanged. Periods are counted
in iterations, the settle test finds fixed points and periodic orbits, the irregular
observer chaos, `refine_orbit` a period-p orbit and its multipliers (the eigenvalues
of the p-th iterate's Jacobian), `lyapunov_spectrum` exponents per iteration.

Its `vector_field` is the displacement `step(y) - y` (angles wrapped to [-pi, pi)):
what `features`, shift symmetries and provenance hashes read. An angle's advance per
iteration is the nearest lift (in [-pi, pi)), which is how rotations are counted.
"""

from collections.abc import Callable, Mapping
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp

from ._model import ODEModel
from ._settings import Settings
from ._validate import check_run_settings, check_vector_field_output


class _Displacement(eqx.Module):
    """`step(y, args) - y` as a vector field `f(t, y, args)`, angles wrapped."""

    step: Callable = eqx.field(static=True)
    angles: tuple[int, ...] = eqx.field(static=True)

    def __call__(self, t, y, args):
        return advance(self.step, self.angles, y, args) - y


def advance(step: Callable, angles: tuple[int, ...], y, args):
    """One iteration from `y` (state last axis, any batch in front): `step(y, args)`,
    each angle put on the lift nearest `y` (its advance in [-pi, pi))."""
    y1 = step(y, args)
    if not angles:
        return y1
    ang = jnp.array(angles, dtype=int)
    turn = y1[..., ang] - y[..., ang]
    return y1.at[..., ang].set(y[..., ang] + jnp.mod(turn + jnp.pi, 2 * jnp.pi) - jnp.pi)


class MapModel(ODEModel):
    """A discrete-time system `y_{k+1} = step(y_k, args)`.

    **Arguments:**

    - `step`: a pure JAX function of one state `y` (1-D, ordered as `names`) and
        `args`, returning the next state; written for one trial, basinjax vmaps it.
    - `names`: the state coordinates, e.g. `("x", "y")`.
    - `args`, `angles`, `templates`, `settings`, `name`, `labels`, `constraint`, `features`:
        as for `ODEModel`. An angle may be returned wrapped or not.
    - `symmetry`: `None` by default (no continuous shift symmetry): a map's are not
        looked for; declare groups (as for `ODEModel`) where the map has them.

    Periods, period times and Lyapunov exponents are in iterations. Trials that
    escape (a coordinate beyond `divergence_bound`, or not finite) are reported as
    diverged: the escape share. Hybrid hooks (`events`, `reset`, `section`) and
    diffrax solvers do not apply to maps.
    """

    step: Callable = eqx.field(static=True, default=None)

    def __init__(
        self,
        step: Callable,
        names,
        *,
        args: Any = None,
        angles=(),
        templates=(),
        settings: Settings | None = None,
        name: str = "MapModel",
        labels: Mapping[str, str] | None = None,
        constraint: Callable | None = None,
        features: Callable | None = None,
        symmetry=None,
    ):
        if not callable(step):
            raise TypeError(f"`step` must be callable, step(y, args) -> next y; got {step!r}.")
        super().__init__(
            step,  # checked as a callable; replaced by the displacement below
            names,
            args=args,
            period=1.0,
            angles=angles,
            templates=templates,
            settings=settings,
            name=name,
            labels=labels,
            constraint=constraint,
            features=features,
            symmetry=symmetry,
        )
        self.step = step
        self.vector_field = _Displacement(step, self.angle_index)
        if settings is not None:  # a solver for a map: refused here already
            check_run_settings(self, settings)

    @property
    def discrete(self) -> bool:
        return True

    def core(self) -> "MapModel":
        return MapModel(self.step, self.names, args=self.args, angles=self.angles)

    def check_vector_field(self, dtype) -> None:
        """Trace `step` once abstractly and check its output shape and dtype."""
        y = jax.ShapeDtypeStruct((self.dim,), dtype)
        try:
            out = jax.eval_shape(self.step, y, self.args)
        except Exception as e:  # the user's function failed to trace: say so plainly
            raise ValueError(
                f"`step` of {self.name} failed when called as step(y, args) with y of "
                f"shape ({self.dim},): {type(e).__name__}: {e}"
            ) from e
        check_vector_field_output(out, self.dim, self.name, what="step")
