"""Numerical settings of a run, grouped by the role they play in the method.

A `Settings` is resolved in three layers: the constants of `basinjax.defaults`, then
what a model carries (`ODEModel(settings=...)`), then keyword arguments of the call
(`basin_stability(..., max_blocks=5000)`). Users give flat keywords; each is routed
to its role by name:

- `Integration`, `Settling`, `Irregular`: what the compiled engine is built from
  (`Settings.engine`); changing one compiles a new program;
- `Grouping`, `Analysis`, `Execution`: decided on the host; changing one (or `n`, or
  the seed) reuses the compiled engine. `Execution` never changes a result.
"""

import dataclasses
from typing import Any

from . import defaults
from ._validate import check_settings


@dataclasses.dataclass(frozen=True)
class Integration:
    """How a block is integrated: `steps_per_period` fixed RK4 steps per forcing
    period (forced models), or steps of `dt` and blocks of `sample_dt` (autonomous);
    `solver` a diffrax solver instead of RK4, stepped inside the lane pool, at fixed
    steps, or with `stepsize_controller` (a diffrax controller, e.g.
    `PIDController(rtol=1e-8, atol=1e-10)`) at adaptive steps per lane; `fast_math`
    vectorisable float64 `sin`/`cos` (`basinjax.fastmath`; `None`: on CPU, for smooth
    models); `dtype` `"float64"` or `"float32"`."""

    steps_per_period: int = defaults.STEPS_PER_PERIOD
    dt: float = defaults.DT_AUTONOMOUS
    sample_dt: float = defaults.SAMPLE_DT
    solver: Any = None
    stepsize_controller: Any = None
    fast_math: bool | None = None
    dtype: str = "float64"


@dataclasses.dataclass(frozen=True)
class Settling:
    """When a trial has settled: its last `window` blocks repeat within `settle_tol`
    (period up to `max_period`, told at `period_tol`), tested every `judge_every`
    blocks, between `min_blocks` and `max_blocks`; beyond `divergence_bound` it has
    diverged."""

    window: int = defaults.WINDOW
    max_period: int = defaults.MAX_PERIOD
    min_blocks: int = defaults.MIN_BLOCKS
    max_blocks: int = defaults.MAX_BLOCKS
    judge_every: int = defaults.JUDGE_EVERY
    settle_tol: float = defaults.SETTLE_TOL
    period_tol: float = defaults.PERIOD_TOL
    divergence_bound: float = defaults.DIVERGENCE_BOUND


@dataclasses.dataclass(frozen=True)
class Irregular:
    """Irregular (chaotic, quasi-periodic) motion: a trial not settled after
    `observe_after` blocks is observed over spans of `observe_blocks` blocks in
    `observe_batches` batches; statistics agree within `stat_z` standard errors."""

    observe_after: int = defaults.OBSERVE_AFTER
    observe_blocks: int = defaults.OBSERVE_BLOCKS
    observe_batches: int = defaults.OBSERVE_BATCHES
    stat_z: float = defaults.STAT_Z


@dataclasses.dataclass(frozen=True)
class Grouping:
    """The attractor table: features agree within `cluster_tol`; an orbit whose range
    is below `rest_tol` is a fixed point; at most `max_attractors` entries."""

    cluster_tol: float = defaults.CLUSTER_TOL
    rest_tol: float = defaults.REST_TOL
    max_attractors: int = defaults.MAX_ATTRACTORS


@dataclasses.dataclass(frozen=True)
class Analysis:
    """The linear analysis of each attractor found (`linear_stability`): Lyapunov
    exponents over `lyapunov_blocks` blocks in `lyapunov_batches` batches, zero within
    `lyapunov_zero_tol` plus `lyapunov_z` standard errors; Newton's method to
    `newton_tol` in at most `newton_iterations` steps; orbits traced over
    `orbit_blocks` blocks. `recheck`: chaotic and quasi-periodic entries checked on a
    few of their trials at a finer step and over a longer observation
    (`_run/recheck.py`). `proximity`: unresolved trials placed on a known irregular
    attractor they are within its own scale of (`_run/proximity.py`). `capture_orbits`:
    a forced model's trials settled once inside a verified region around a stable
    periodic orbit its first trials found (`_run/pilot.py`)."""

    linear_stability: bool = True
    lyapunov_blocks: int = defaults.LYAPUNOV_BLOCKS
    lyapunov_batches: int = defaults.LYAPUNOV_BATCHES
    lyapunov_zero_tol: float = defaults.LYAPUNOV_ZERO_TOL
    lyapunov_z: float = defaults.LYAPUNOV_Z
    newton_tol: float = defaults.NEWTON_TOL
    newton_iterations: int = defaults.NEWTON_ITERATIONS
    orbit_blocks: int = defaults.ORBIT_BLOCKS
    recheck: bool = True
    proximity: bool = True
    capture_orbits: bool = defaults.CAPTURE_ORBITS


@dataclasses.dataclass(frozen=True)
class Execution:
    """How the work is run, never what it gives: `lanes` trials side by side per
    worker, queues of at most `chunk_size`, `workers` lane pools (`None`: one per CPU
    core, or per device), and `diagnose`: when many trials fail, run a few again to
    say why."""

    lanes: int = defaults.LANES
    chunk_size: int = defaults.CHUNK_SIZE
    workers: int | None = None
    diagnose: bool = True


ROLES: dict[str, type] = {
    "integration": Integration,
    "settling": Settling,
    "irregular": Irregular,
    "grouping": Grouping,
    "analysis": Analysis,
    "execution": Execution,
}
_OWNER = {f.name: role for role, cls in ROLES.items() for f in dataclasses.fields(cls)}
NAMES = tuple(_OWNER)
"""Every setting's name, as `Settings(...)`, `replace` and the calls take them."""
_FIELDS = [f for cls in ROLES.values() for f in dataclasses.fields(cls)]
FLAGS = tuple(f.name for f in _FIELDS if f.type in (bool, bool | None))
"""The settings that are True or False (`fast_math` also None): stored as 0 or 1."""


@dataclasses.dataclass(frozen=True, init=False)
class Settings:
    """The settings of a run, by role; see `basinjax.defaults` for every value's reason.

    Made and changed with flat keywords, `Settings(max_blocks=5000)`,
    `s.replace(dt=0.01)`, and read flat too (`s.max_blocks`); each name belongs to one
    role: `integration` (`steps_per_period`, `dt`, `sample_dt`, `solver`, `fast_math`,
    `dtype`), `settling` (`window`, `max_period`, `min_blocks`, `max_blocks`,
    `judge_every`, `settle_tol`, `period_tol`, `divergence_bound`), `irregular`
    (`observe_after`, `observe_blocks`, `observe_batches`, `stat_z`), `grouping`
    (`cluster_tol`, `rest_tol`, `max_attractors`), `analysis` (`linear_stability`,
    `lyapunov_blocks`, `lyapunov_batches`, `lyapunov_zero_tol`, `lyapunov_z`,
    `newton_tol`, `newton_iterations`, `orbit_blocks`) and `execution` (`lanes`,
    `chunk_size`, `workers`, `diagnose`). Each role's class documents its fields.

    **Raises:** `TypeError` for an unknown name (listing the known ones), and the
    errors of `basinjax._validate.check_settings` for bad values.
    """

    integration: Integration
    settling: Settling
    irregular: Irregular
    grouping: Grouping
    analysis: Analysis
    execution: Execution

    def __init__(self, **settings):
        unknown = set(settings) - set(_OWNER)
        if unknown:
            raise TypeError(
                f"unknown setting(s) {sorted(unknown)}; the settings are: {', '.join(NAMES)}."
            )
        for role, cls in ROLES.items():
            mine = {k: v for k, v in settings.items() if _OWNER[k] == role}
            object.__setattr__(self, role, cls(**mine))
        check_settings(self)

    def __getattr__(self, name: str):
        role = _OWNER.get(name)
        if role is None:  # also Python's own look-ups (pickle's __setstate__, ...)
            raise AttributeError(f"'Settings' has no setting {name!r}")
        return getattr(object.__getattribute__(self, role), name)

    def flat(self) -> dict[str, Any]:
        """Every setting by name."""
        return {name: getattr(self, name) for name in NAMES}

    def replace(self, **changes) -> "Settings":
        return Settings(**{**self.flat(), **changes})

    @property
    def engine(self) -> "EngineSettings":
        """The settings the compiled engine depends on (its static argument)."""
        return EngineSettings(**{f.name: getattr(self, f.name) for f in ENGINE_FIELDS})

    def as_attrs(self) -> dict[str, Any]:
        """The settings as netCDF-safe attributes (prefixed `setting_`)."""
        out = {}
        for name, value in self.flat().items():
            if name == "solver":
                value = "RK4 (basinjax)" if value is None else type(value).__name__
            elif name == "stepsize_controller":
                value = "constant" if value is None else repr(value)
            elif value is None:
                value = "auto"
            elif isinstance(value, bool):
                value = int(value)  # netCDF has no boolean attributes
            out[f"setting_{name}"] = value
        return out


NEUTRAL = tuple(f.name for f in dataclasses.fields(Execution))
"""The settings that never change a result (a store may be resumed with others)."""


@dataclasses.dataclass(frozen=True)
class EngineSettings:
    """The part of `Settings` that the compiled engine (`_engine.pool.run_queue`, the
    block step, the settle test and the irregular-motion observer) is built from: a
    change here compiles a new program. Everything else (lanes, chunk size, workers,
    the table's size, the linear analysis, the diagnosis) is decided on the host, so
    changing it, or `n`, or the seed, reuses the compiled engine. Made by
    `Settings.engine`; fields as there."""

    steps_per_period: int
    dt: float
    sample_dt: float
    window: int
    max_period: int
    min_blocks: int
    max_blocks: int
    judge_every: int
    settle_tol: float
    period_tol: float
    divergence_bound: float
    observe_after: int
    observe_blocks: int
    observe_batches: int
    stat_z: float
    solver: Any
    stepsize_controller: Any
    fast_math: bool | None

    def replace(self, **changes) -> "EngineSettings":
        return dataclasses.replace(self, **changes)


ENGINE_FIELDS = dataclasses.fields(EngineSettings)
