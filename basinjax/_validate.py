"""Checks of user input, run in Python before anything is traced by JAX.

One message shape throughout: the argument back-quoted, what was given, what is
allowed. `TypeError` for the wrong kind of thing, `ValueError` for a bad value.
"""

import math
import numbers
import os
import sys
import warnings
from collections.abc import Iterable, Mapping

import numpy as np


def check_positive_int(value, name: str, *, minimum: int = 1, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"`{name}` must be an int; got {value!r}.")
    if value < minimum:
        raise ValueError(f"`{name}` must be an int >= {minimum}; got {value}.")
    if maximum is not None and value > maximum:
        raise ValueError(f"`{name}` must be an int <= {maximum:,}; got {value:,}.")
    return int(value)


def check_state(value, dim: int, name: str) -> np.ndarray:
    """A finite state of shape (dim,), as float64, or an error naming `name`."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"`{name}` must be a state: {dim} numbers; got {value!r}.") from None
    if arr.shape != (dim,):
        raise ValueError(f"`{name}` must be a state of shape ({dim},); got shape {arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be finite; got {arr.tolist()}.")
    return arr


def check_settings_arg(s, name: str = "settings"):
    """None, or a `basinjax.Settings` (checked by type name: no import cycle)."""
    if s is not None and type(s).__name__ != "Settings":
        raise TypeError(f"`{name}` must be a basinjax.Settings or None; got {type(s).__name__}.")
    return s


def coordinate_mask(chosen, names, allowed=None, name: str = "perturb") -> np.ndarray:
    """A bool mask over `names` from one name or a list of them (None: `allowed`, or
    all); each must be in `names` and, where `allowed` (a mask) is given, allowed."""
    allowed = np.ones(len(names), bool) if allowed is None else np.asarray(allowed)
    if chosen is None:
        return allowed
    chosen = [chosen] if isinstance(chosen, str) else list(chosen)
    bad = [c for c in chosen if c not in names or not allowed[list(names).index(c)]]
    if bad or not chosen:
        what = "coordinates" if allowed.all() else "varied coordinates"
        raise ValueError(f"`{name}` must name {what} of {tuple(names)}; got {chosen}.")
    return np.isin(np.array(names), chosen)


def check_positive_float(value, name: str, *, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"`{name}` must be a real number; got {value!r}.")
    value = float(value)
    ok = value >= 0 if allow_zero else value > 0
    if not (math.isfinite(value) and ok):
        what = "non-negative" if allow_zero else "positive"
        raise ValueError(f"`{name}` must be a finite {what} number; got {value}.")
    return value


def check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise TypeError(f"`seed` must be an int; got {seed!r}.")
    if not 0 <= seed < 2**32:
        raise ValueError(f"`seed` must be in [0, 2**32); got {seed}.")
    return int(seed)


INT32_MAX = 2**31 - 1
"""The engine counts blocks and indexes lanes in int32: no integer setting beyond it."""


def check_settings(s) -> None:
    """Every setting of a `Settings` of the right kind and range, and consistent."""
    _check_numbers(s)
    _check_windows(s)
    _check_choices(s)


def _check_numbers(s) -> None:
    ints = ("steps_per_period", "window", "max_period", "min_blocks", "max_blocks",
            "judge_every", "lanes", "chunk_size", "max_attractors", "observe_blocks",
            "observe_batches", "lyapunov_blocks", "orbit_blocks")  # fmt: skip
    for name in ints:
        check_positive_int(getattr(s, name), name, maximum=INT32_MAX)
    check_positive_int(s.lyapunov_batches, "lyapunov_batches", minimum=2, maximum=INT32_MAX)
    check_positive_int(s.newton_iterations, "newton_iterations", minimum=0, maximum=INT32_MAX)
    check_positive_int(s.observe_after, "observe_after", minimum=0, maximum=INT32_MAX)
    floats = ("lyapunov_zero_tol", "lyapunov_z", "newton_tol", "stat_z", "dt",
              "sample_dt", "settle_tol", "period_tol", "cluster_tol", "rest_tol",
              "divergence_bound")  # fmt: skip
    for name in floats:
        check_positive_float(getattr(s, name), name)
    for name in ("linear_stability", "diagnose", "recheck", "proximity", "capture_orbits"):
        if not isinstance(getattr(s, name), bool | np.bool_):
            raise TypeError(f"`{name}` must be True or False; got {getattr(s, name)!r}.")
    if s.workers is not None:
        check_positive_int(s.workers, "workers")


def _check_windows(s) -> None:
    if s.observe_batches < 4 or s.observe_batches % 2 or s.observe_blocks % s.observe_batches:
        raise ValueError(
            "`observe_batches` must be even, at least 4, and divide `observe_blocks`; got "
            f"{s.observe_batches} batches of {s.observe_blocks} blocks."
        )
    if s.judge_every > s.window:
        raise ValueError(f"`judge_every` ({s.judge_every}) must not exceed `window` ({s.window}).")
    if s.observe_after % s.judge_every or s.observe_blocks % s.judge_every:
        raise ValueError(
            f"`judge_every` ({s.judge_every}) must divide `observe_after` ({s.observe_after}) "
            f"and `observe_blocks` ({s.observe_blocks}): spans are judged at their ends."
        )
    if s.window < 2 * s.max_period:
        raise ValueError(
            f"`window` must hold two repeats of the longest period: need window >= "
            f"2 * max_period = {2 * s.max_period}; got {s.window}."
        )
    if not s.settle_tol <= s.period_tol:
        raise ValueError(f"`period_tol` ({s.period_tol}) must be >= `settle_tol` ({s.settle_tol}).")
    if s.window % 2:
        raise ValueError(f"`window` must be even (it is split in halves); got {s.window}.")
    if s.min_blocks < s.window:
        raise ValueError(
            f"`min_blocks` must be at least `window` ({s.window}); got {s.min_blocks}."
        )
    if s.max_blocks < s.min_blocks:
        raise ValueError(f"`max_blocks` ({s.max_blocks}) must be >= `min_blocks` ({s.min_blocks}).")
    if s.dt > s.sample_dt:
        raise ValueError(f"`dt` ({s.dt}) must not exceed `sample_dt` ({s.sample_dt}).")


def _check_choices(s) -> None:
    if s.fast_math not in (None, True, False):
        raise TypeError(f"`fast_math` must be None, True or False; got {s.fast_math!r}.")
    if s.dtype not in ("float64", "float32"):
        raise ValueError(f"`dtype` must be 'float64' or 'float32'; got {s.dtype!r}.")
    if s.solver is not None:
        import diffrax

        if not isinstance(s.solver, diffrax.AbstractSolver):
            raise TypeError(f"`solver` must be None or a diffrax.AbstractSolver; got {s.solver!r}.")
    if s.solver is not None and s.stepsize_controller is None:
        _check_fixed_implicit(s.solver)
    if s.stepsize_controller is not None:
        import diffrax

        if not isinstance(s.stepsize_controller, diffrax.AbstractAdaptiveStepSizeController):
            raise TypeError(
                "`stepsize_controller` must be None or a diffrax adaptive controller, e.g. "
                f"diffrax.PIDController(rtol=1e-8, atol=1e-10); got {s.stepsize_controller!r}."
            )
        tableau = getattr(s.solver, "tableau", None)
        no_estimate = tableau is not None and not np.any(np.asarray(tableau.b_error))
        if not isinstance(s.solver, diffrax.AbstractAdaptiveSolver) or no_estimate:
            raise ValueError(
                "`stepsize_controller` needs a `solver` with an error estimate, e.g. "
                f"diffrax.Tsit5(); got solver={s.solver!r}."
            )


def check_run_settings(model, s) -> None:
    """Settings that do not apply to this model, refused rather than ignored: a
    solver or step-size controller for a map (it is iterated, not integrated), a
    step-size controller for a hybrid model (its events are located at fixed steps)."""
    if model.discrete and (s.solver is not None or s.stepsize_controller is not None):
        raise ValueError(
            "`settings.solver` / `stepsize_controller` do not apply to a MapModel "
            "(a map is iterated, not integrated); leave them None."
        )
    if model.events is not None and s.stepsize_controller is not None:
        raise ValueError(
            "`stepsize_controller` does not apply to a hybrid model (events): its "
            "impacts are located at fixed steps; leave it None."
        )


def unset_root_tolerances(solver) -> list[str]:
    """The root-finder tolerances (`rtol`, `atol`, `norm`) an implicit diffrax solver
    leaves to the step-size controller; [] for an explicit one."""
    import diffrax
    from diffrax._root_finder import use_stepsize_tol

    if not isinstance(solver, diffrax.AbstractImplicitSolver):
        return []
    return [
        a for a in ("rtol", "atol", "norm") if getattr(solver.root_finder, a) is use_stepsize_tol
    ]


def _check_fixed_implicit(solver) -> None:
    """An implicit solver at fixed steps needs its root finder's tolerances."""
    if {"rtol", "atol"} & set(unset_root_tolerances(solver)):
        raise ValueError(
            "An implicit `solver` at fixed steps needs its root finder's tolerances, e.g. "
            "diffrax.Kvaerno5(root_finder=diffrax.VeryChord(rtol=1e-8, atol=1e-8)); or "
            "give a `stepsize_controller`, whose tolerances it then takes."
        )


def check_model_fields(vector_field, names, period, angles):
    if not callable(vector_field):
        raise TypeError(f"`vector_field` must be callable; got {vector_field!r}.")
    if (
        isinstance(names, str)
        or not isinstance(names, Iterable)
        or not all(isinstance(n, str) for n in names)
    ):
        raise TypeError(f"`names` must be a sequence of str; got {names!r}.")
    names = tuple(names)
    if not names:
        raise ValueError("`names` must name at least one state coordinate.")
    if len(set(names)) != len(names):
        raise ValueError(f"`names` must be unique; got {names}.")
    angles = (angles,) if isinstance(angles, str) else tuple(angles)
    unknown = [a for a in angles if a not in names]
    if unknown:
        raise ValueError(f"`angles` {unknown} are not in `names` {names}.")
    if period is not None:
        period = check_positive_float(period, "period")
    return names, angles, period


def check_vector_field_output(out, dim: int, model_name: str, what="vector_field") -> None:
    shape = getattr(out, "shape", None)
    if shape != (dim,):
        raise ValueError(
            f"`{what}` of {model_name} must return an array of shape ({dim},) "
            f"like the state; it returned {shape if shape is not None else type(out)}."
        )
    if not np.issubdtype(out.dtype, np.floating):
        raise TypeError(f"`{what}` of {model_name} must return floats; it returned {out.dtype}.")


def check_ranges(ranges, names) -> tuple[np.ndarray, np.ndarray]:
    """`ranges` -> (low, high) arrays ordered as `names`; low == high for fixed ones."""
    if not isinstance(ranges, Mapping):
        raise TypeError(f"`ranges` must be a dict name -> (low, high) or number; got {ranges!r}.")
    unknown = [k for k in ranges if k not in names]
    if unknown:
        raise ValueError(
            f"`ranges` has unknown coordinate(s) {unknown}; the model's state is {names}."
        )
    missing = [n for n in names if n not in ranges]
    if missing:
        raise ValueError(
            f"`ranges` is missing {missing}: give (low, high) or a fixed number for "
            f"every state coordinate {names}."
        )
    low, high = [], []
    for n in names:
        lo, hi = _bounds(ranges[n], n)
        low.append(lo)
        high.append(hi)
    return np.array(low, dtype=np.float64), np.array(high, dtype=np.float64)


def is_real(value) -> bool:
    """A real number, not a bool or a string (which `float` would also take)."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _bounds(value, name):
    if is_real(value):
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"`ranges[{name!r}]` must be finite; got {value}.")
        return value, value
    ordered = isinstance(value, tuple | list) or (isinstance(value, np.ndarray) and value.ndim == 1)
    if not (ordered and len(value) == 2 and all(is_real(v) for v in value)):
        raise TypeError(
            f"`ranges[{name!r}]` must be a (low, high) tuple of numbers or one number; "
            f"got {value!r}."
        )
    lo, hi = float(value[0]), float(value[1])
    if not (math.isfinite(lo) and math.isfinite(hi) and math.isfinite(hi - lo)):
        raise ValueError(
            f"`ranges[{name!r}]` must be finite, with a finite width; got ({lo}, {hi})."
        )
    if not lo < hi:
        raise ValueError(
            f"`ranges[{name!r}]` needs low < high; got ({lo}, {hi}). "
            "Give a single number to hold a coordinate fixed."
        )
    return lo, hi


def check_args(args, model_name: str) -> None:
    """Every numeric leaf of a model's `args` finite: a NaN parameter would make every
    trial "diverge" without saying why."""
    import jax

    leaves = jax.tree_util.tree_flatten_with_path(args)[0]
    for path, leaf in leaves:
        if isinstance(leaf, jax.core.Tracer):  # inside a transformation: no value
            continue
        arr = np.asarray(leaf)
        if np.issubdtype(arr.dtype, np.number) and not np.all(np.isfinite(arr)):
            where = jax.tree_util.keystr(path)
            raise ValueError(f"`args{where}` of {model_name} must be finite; got {leaf!r}.")


def available_memory() -> float:
    """Bytes of memory available to this process (Linux's MemAvailable, else physical)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def check_memory(n: int, per_trial: float, keep_trials: bool) -> None:
    """Refuse, before any work, a run whose per-trial arrays cannot fit in memory."""
    need, have = n * per_trial, available_memory()
    if need > 0.8 * have:
        hint = (
            "Pass keep_trials=False to keep only counts (with store=..., the per-trial "
            "data goes to disk), or use a smaller n."
            if keep_trials
            else "Run several calls with different seeds and add their counts."
        )
        raise ValueError(
            f"`n` = {n:,} needs about {need / 2**30:,.1f} GiB for its per-trial arrays; "
            f"{have / 2**30:,.1f} GiB is available. {hint}"
        )


_PACKAGE = os.path.dirname(os.path.abspath(__file__))


def warn_user(message: str) -> None:
    """A RuntimeWarning that points at the user's line, not at basinjax's."""
    frame, level = sys._getframe(1), 2  # 1 is this function, 2 its caller
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(_PACKAGE):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, RuntimeWarning, stacklevel=level)
