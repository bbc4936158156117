"""`basin_stability`: the probability of reaching each attractor from random starts."""

import contextlib
import json

import numpy as np
import xarray as xr

from .. import defaults
from .._engine import sampling
from .._engine.step import as_dtype
from .._float64 import float64
from .._io import results
from .._model import ODEModel
from .._settings import Settings
from .._validate import (
    INT32_MAX,
    check_memory,
    check_positive_int,
    check_ranges,
    check_run_settings,
    check_seed,
    warn_user,
)
from . import diagnose, driver, proximity
from . import precision as sequential
from .collect import per_trial_bytes
from .featurize import featurize
from .recheck import recheck


def resolve_settings(model: ODEModel, overrides: dict) -> Settings:
    """Defaults, then the model's settings, then the call's keyword arguments."""
    base = model.settings or Settings()
    s = base.replace(**overrides) if overrides else base
    check_run_settings(model, s)
    return s


def check_model(model) -> None:
    if not isinstance(model, ODEModel):
        raise TypeError(f"`model` must be a basinjax.ODEModel; got {type(model).__name__}.")


def initial_conditions(model: ODEModel, seed: int, low, high, dtype=np.float64):
    """indices -> initial conditions of those trials: uniform in [low, high), and
    admissible (by rejection) for a constrained model. Trial i's depend on (seed, i).
    Drawn in float64 and rounded to `dtype`: a float32 run starts from the float64
    run's initial conditions, so the two compare trial by trial."""
    low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)

    def initial(index):
        if model.constrained:
            y0 = sampling.draw_admissible(model, seed, index, low, high)[0]
        else:
            y0 = sampling.draw(seed, index, low, high)
        return np.asarray(y0, dtype)

    return initial


def admissible_volume(model, seed, low, high) -> dict:
    """Check the constraint can be met and estimate the admissible share of the box."""
    for size in (256, 16_384):  # a quick probe first, then a fixed sample (se ~1.5%)
        index = np.arange(size)
        _, attempts = sampling.draw_admissible(model, seed, index, low, high)
        attempts = np.asarray(attempts)
        if (attempts >= defaults.SAMPLING_MAX_ATTEMPTS).any():
            break
    if (attempts >= defaults.SAMPLING_MAX_ATTEMPTS).any():
        raise ValueError(
            "`ranges` and the model's constraint admit (almost) no initial condition: "
            f"{defaults.SAMPLING_MAX_ATTEMPTS} draws found none for some trials."
        )
    fraction = len(index) / attempts.sum()  # accepted draws / all draws
    box = float(np.prod(np.where(high > low, high - low, 1.0)))
    rule = model.constraint or model.events
    name = f"{getattr(rule, '__module__', '')}.{getattr(rule, '__qualname__', repr(rule))}"
    return {
        "constraint": name if model.constraint else f"all event surfaces > 0 ({name})",
        "admissible_fraction": fraction,
        "admissible_volume": fraction * box,
    }


def _open_store(path, model, s, n, attrs):
    """The store for this call: its identity is everything that decides the result."""
    from .._io.identity import code_identity, model_identity
    from .._io.store import Store

    fingerprint = results.provenance(model, s, {"n": n, **attrs})
    fingerprint = {k: v for k, v in fingerprint.items() if not k.startswith("version_")}
    fingerprint["version_basinjax"] = results.versions()["version_basinjax"]
    fingerprint["code_basinjax"] = code_identity()
    fingerprint.update(model_identity(model, as_dtype(s.dtype)))
    return Store(path, fingerprint, n)


@float64
def basin_stability(
    model: ODEModel,
    ranges: dict,
    n: int,
    *,
    seed: int = 0,
    progress: bool = True,
    store=None,
    client=None,
    keep_trials: bool = True,
    precision: float | None = None,
    **settings,
) -> xr.Dataset:
    """Basin stability: draw `n` random initial conditions, integrate each to its
    attractor, and report the probability of each attractor.

    **Arguments:**

    - `model`: an `ODEModel` (e.g. `basinjax.models.duffing_pendulum()`).
    - `ranges`: `{name: (low, high)}` for every state coordinate; a single number holds
        that coordinate fixed (a section through phase space).
    - `n`: number of trials.
    - `seed`: trial `i` draws from `fold_in(key(seed), i)`: the same seed gives the same
        answer whatever the chunk size.
    - `progress`: show a progress bar.
    - `store`: a directory; finished trials are written there as they complete, and
        the same call after an interruption resumes from it (see docs/long-runs.md).
    - `client`: a `dask.distributed.Client`; queues of trials then run as tasks on its
        cluster (e.g. `dask_jobqueue.SLURMCluster`), with the same result as locally.
    - `keep_trials`: keep the per-trial data (labels, initial conditions) in the
        result, as histograms and density plots need. `False` keeps only counts, so
        that memory does not grow with `n` (with a `store`, the per-trial data is on
        disk in its parts); the result then has no `trial` dim.
    - `precision`: choose n for this interval half-width: trials are drawn in looks
        of 1,000, 2,000, 4,000, ... until every attractor's interval is at most this
        wide on each side, with `n` as the budget (see `_run/precision.py`: the
        intervals keep their 95% coverage whatever look the rule stops at). `n` in
        the result's attrs is the number used.
    - `**settings`: any field of `basinjax.Settings` (e.g. `max_blocks=5000`,
        `steps_per_period=128`, `dtype="float32"`), overriding model and defaults.

    **Returns:** an `xarray.Dataset` with dims `trial` and `attractor` (schema in
    `basinjax.results`); `res.probability.sel(attractor="I")` is the basin stability
    of attractor I. Probabilities sum to 1 over `attractor`, which always ends with
    `unresolved` and `diverged`.

    **Raises:** `TypeError` / `ValueError` naming the argument, before any tracing.
    """
    low, high, n, seed, precision = _checked(model, ranges, n, seed, keep_trials, precision)
    check_client(client)
    check_memory(n, per_trial_bytes(model, keep_trials), keep_trials)
    s = resolve_settings(model, settings)
    dtype = as_dtype(s.dtype)
    model.check_vector_field(dtype)
    low_j, high_j = np.asarray(low, dtype), np.asarray(high, dtype)

    admissible = {}
    if model.constrained:
        admissible = admissible_volume(model, seed, low_j, high_j)
    initial = initial_conditions(model, seed, low, high, dtype)

    attrs = {
        "seed": seed,
        "ranges": json.dumps(
            {k: [float(lo), float(hi)] for k, lo, hi in zip(model.names, low, high, strict=True)}
        ),
        "method": "basin_stability",
        **admissible,
    }
    opened = _open_store(store, model, s, n, attrs) if store is not None else None
    if precision is not None:
        with opened or contextlib.nullcontext():
            return _until_precise(model, s, initial, n, attrs, target=precision,
                                  progress=progress, keep_trials=keep_trials, store=opened,
                                  client=client)  # fmt: skip
    try:
        out = driver.run(
            model,
            s,
            initial,
            n,
            progress=progress,
            description=model.name,
            store=opened,
            client=client,
            keep_trials=keep_trials,
        )
    finally:
        if opened is not None:
            opened.close()
    return results.build(model, s, *after_run(model, s, out, n, attrs))


def _checked(model, ranges, n, seed, keep_trials, precision):
    """`basin_stability`'s arguments checked, before any work: (low, high, n, seed,
    precision)."""
    check_model(model)
    low, high = check_ranges(ranges, model.names)
    n = check_positive_int(n, "n", maximum=INT32_MAX)  # trial indices are int32
    seed = check_seed(seed)
    if not isinstance(keep_trials, bool):
        raise TypeError(f"`keep_trials` must be True or False; got {keep_trials!r}.")
    if model.features is not None and not keep_trials:
        raise ValueError(
            "a model with `features` needs keep_trials=True: its trials are regrouped "
            "by them after the run, from their last states."
        )
    if precision is not None:
        precision = sequential.check_precision(precision)
    return low, high, n, seed, precision


def check_client(client) -> None:
    """`client` is None or a Dask client (anything with `map` and `gather`)."""
    methods = ("map", "gather")
    if client is not None and not all(callable(getattr(client, a, None)) for a in methods):
        raise TypeError(
            "`client` must be a dask.distributed.Client, e.g. Client('tcp://host:8786'); "
            f"got {type(client).__name__} {client!r}."
        )


def placed(model, s, out):
    """(outcome, notes): unconverged trials placed by proximity and trials regrouped by
    the model's features; the notes say where proximity was refused. What every run
    of initial conditions gets, grids included."""
    out, refused = proximity.assign(model, s, out)
    return featurize(model, s, out), refused


def after_run(model, s, out, n: int, attrs: dict, *, label: str = ""):
    """(outcome, attrs) once the run is done: trials `placed`, irregular verdicts
    rechecked, and the hints of all of it and of the diagnosis (warned after `label`,
    where given)."""
    if out.capture:  # the orbit capture's account (`_run/pilot.py`)
        attrs = {**attrs, **out.capture, "captured": out.captured}
    out, refused = placed(model, s, out)
    out, checked = recheck(model, s, out, n)
    return out, _explained(model, s, out, n, attrs, checked + refused, label=label)


def _explained(model, s, out, n: int, attrs: dict, checked=(), *, label: str = "") -> dict:
    """attrs with a `hint` (also warned) when many trials failed (`_run/diagnose.py`)
    or an irregular verdict did not hold up (`checked`, from `_run/recheck.py`)."""
    hint = " ".join([*checked, diagnose.explain(model, s, out, n) or ""]).strip()
    if hint:
        warn_user(f"{label}: {hint}" if label else hint)
        return {**attrs, "hint": hint}
    return attrs


def _until_precise(model, s, initial, n_max, attrs, *, target: float, progress, keep_trials,
                   store=None, client=None):  # fmt: skip
    """basin_stability with n chosen by the sequential rule of `_run/precision.py`; the
    looks' trials kept in memory, or in `store` (an open `Store`) when one is given."""
    kept = store if store is not None else sequential.Kept()
    quick = s.replace(linear_stability=False)  # looks need counts only

    def counts_at(m):
        out = driver.run(
            model, quick, initial, m, progress=progress, description=f"{model.name} (n={m})",
            store=sequential.Upto(kept, m), client=client, keep_trials=False,
        )  # fmt: skip
        return out.counts

    n, look, counts = sequential.run_until(counts_at, target, n_max)
    # All n trials are kept: this integrates nothing, it only describes the attractors.
    out = driver.run(model, s, initial, n, progress=False, store=sequential.Upto(kept, n),
                     keep_trials=keep_trials)  # fmt: skip
    level = sequential.look_level(look, defaults.CONFIDENCE)
    reached = sequential.half_width(counts, n, level)
    attrs = {
        **attrs,
        "precision": target,
        "precision_reached": reached,
        "precision_met": int(reached <= target),
        "n_max": n_max,
        "looks": look + 1,
        "confidence": defaults.CONFIDENCE,
        "confidence_per_look": level,
    }
    if reached > target:  # the budget ran out first: said, not hidden in the attrs
        warn_user(
            f"`precision`={target:g} not reached within the budget n={n_max:,}: the widest "
            f"interval's half-width is {reached:.3g} at n={n:,} (attrs['precision_reached']); "
            "raise n."
        )
    return results.build(model, s, *after_run(model, s, out, n, attrs), confidence=level)
