import jax

# The tests compare with references written in jax.numpy at float64, so this test
# process opts into float64 itself, as a user's script may; basinjax never sets it
# (tests/test_float64.py checks a process that does not).
jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")

import pytest  # noqa: E402

import basinjax  # noqa: E402

basinjax.enable_compilation_cache()  # opted into, as a user may; CI points it at a new dir

MAX_MAPS = 30_000
"""Each compiled XLA CPU executable holds its own memory maps (~370 for one run of a
new model); Linux refuses mappings past vm.max_map_count (65,530 by default) and XLA
then segfaults while compiling. The suite compiles thousands of programs (hypothesis
makes a new model per example), so compiled code is dropped when the process nears
the limit: the cause of the segfaults that three full runs hit in test_properties."""


def _maps() -> int:
    try:
        with open("/proc/self/maps") as f:
            return sum(1 for _ in f)
    except OSError:  # not Linux: no such limit to watch
        return 0


@pytest.fixture(autouse=True)
def _bounded_compiled_code():
    yield
    if _maps() > MAX_MAPS:
        jax.clear_caches()
