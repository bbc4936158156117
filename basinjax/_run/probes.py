"""A few trials run again with other settings: how the diagnosis, the rechecks and
proximity check what they are about to say (`diagnose`, `recheck`, `proximity`)."""

import numpy as np

from .. import defaults
from .._identify.attractor import Kind
from .._identify.outcome import Outcome
from .._model import ODEModel
from .._settings import Settings
from .._status import Status
from . import driver

REGULAR = (Kind.FIXED_POINT, Kind.PERIODIC, Kind.ROTATION, Kind.LIMIT_CYCLE)
"""The kinds of a regular attractor: at rest, periodic, rotating."""


def finer(model: ODEModel, s: Settings) -> tuple[str, object, Settings]:
    """(setting, value, settings) of a 4x finer step."""
    if model.period is not None:
        value = 4 * s.steps_per_period
        return "steps_per_period", value, s.replace(steps_per_period=value)
    value = s.dt / 4
    return "dt", value, s.replace(dt=value)


def run(model: ODEModel, s: Settings, y0: np.ndarray) -> Outcome:
    """The trials from the states `y0`, without the linear analysis: on one worker up
    to `PROBE_TRIALS` of them (one entry's probes: a second worker would compile a
    second lane count and wait for the first's), on the run's workers for more (the
    probes of several entries, run together)."""
    workers = 1 if len(y0) <= defaults.PROBE_TRIALS else s.workers
    probe = s.replace(linear_stability=False, workers=workers)
    y0 = np.ascontiguousarray(y0)
    return driver.run(model, probe, lambda idx: y0[idx], len(y0), progress=False)


def on_regular(out: Outcome) -> np.ndarray:
    """(trial,) which settled on a regular attractor."""
    regular = np.array([d is not None and d["kind"] in REGULAR for d in out.descs])
    return (out.status == Status.SETTLED) & regular[out.label]


def settled_count(model: ODEModel, s: Settings, y0: np.ndarray) -> int:
    """Trials of `y0` that settle (on an attractor the table had room for or not)."""
    out = run(model, s, y0)
    return int(np.sum(out.status == Status.SETTLED)) + out.overflow


def run_together(model: ODEModel, s: Settings, y0s: list[np.ndarray]):
    """(`Outcome`, [slice]): the sets of states `y0s` run in one run, and where each
    set's trials are in it."""
    ends = np.cumsum([len(y0) for y0 in y0s])
    parts = [slice(int(end - len(y0)), int(end)) for y0, end in zip(y0s, ends, strict=True)]
    return run(model, s, np.concatenate(y0s)), parts


def regular_counts(model: ODEModel, s: Settings, y0s: list[np.ndarray]) -> list[int]:
    """Trials of each set in `y0s` that settle on a regular attractor, all in one run."""
    out, parts = run_together(model, s, y0s)
    regular = on_regular(out)
    return [int(regular[part].sum()) for part in parts]
