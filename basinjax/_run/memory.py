"""Compiled programs released before the process runs out of memory maps.

Every distinct model compiles its own engine, and XLA's CPU backend keeps each
compiled program in memory maps of its own. A parameter study that builds a new model
per value reached the kernel's limit (`vm.max_map_count`, 65,530 by default) after
~177 models and crashed ("LLVM compilation error: Cannot allocate memory"). Before each
run, the process's maps are counted (Linux: `/proc/self/maps`); past
`defaults.MAP_SHARE` of the limit, JAX's caches are cleared (`jax.clear_caches()`:
~3,200 maps down to ~950, measured in issue #22), with a warning saying so: models
seen before compile again, nothing else changes.
"""

from pathlib import Path

import jax

from .. import defaults
from .._validate import warn_user

_MAPS = Path("/proc/self/maps")
_LIMIT = Path("/proc/sys/vm/max_map_count")


def maps() -> int | None:
    """Memory maps of this process (None where the system does not say)."""
    try:
        with open(_MAPS, "rb") as fh:
            return sum(1 for _ in fh)
    except OSError:
        return None


def limit() -> int:
    try:
        return int(_LIMIT.read_text())
    except (OSError, ValueError):
        return 65530


def release_if_needed() -> bool:
    """Clear the compiled programs when the maps pass the share of the limit."""
    count = maps()
    if count is None or count < defaults.MAP_SHARE * limit():
        return False
    from .._engine import pool, step

    jax.clear_caches()
    pool._FEATURE_SHAPES.clear()
    step._RECORD_SHAPES.clear()
    warn_user(
        f"this process holds {count:,} memory maps, over {defaults.MAP_SHARE:.0%} of the "
        f"system's {limit():,}: basinjax cleared JAX's compiled programs "
        "(jax.clear_caches()) so that it does not crash; models run before compile again."
    )
    return True
