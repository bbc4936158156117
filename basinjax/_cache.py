"""JAX's persistent compilation cache, so that a second run does not recompile."""

import os
from pathlib import Path

import jax


def enable_compilation_cache() -> None:
    if os.environ.get("BASINJAX_NO_CACHE") == "1":
        return
    if jax.config.jax_compilation_cache_dir:  # the user chose one: leave it
        return
    default = Path.home() / ".cache" / "basinjax" / "xla"
    path = Path(os.environ.get("BASINJAX_CACHE_DIR", default))
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:  # read-only home: run without a cache rather than fail
        return
    jax.config.update("jax_compilation_cache_dir", str(path))
    # Cache every compilation: the engine's take ~1-3 s, below JAX's 1 s default
    # threshold only for the small helpers, which are cheap to store.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
