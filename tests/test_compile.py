"""One compilation per model and engine settings, whatever n (issue #20, point 4):
lanes and queue shapes come from the settings, and only `Settings.engine` is static,
so another n, seed or host-only setting reuses the compiled engine."""

import logging

import jax
import pytest

import basinjax as bj
from basinjax.models.duffing import CASES, PAPER_RANGES


class _Compiles(logging.Handler):
    def __init__(self):
        super().__init__()
        self.names: list[str] = []

    def emit(self, record):
        msg = record.getMessage()
        if msg.startswith("Compiling "):
            self.names.append(msg.split(" ")[1])


@pytest.fixture
def compiles():
    handler, logger = _Compiles(), logging.getLogger("jax")
    logger.addHandler(handler)
    before = jax.config.jax_log_compiles
    jax.config.update("jax_log_compiles", True)
    try:
        yield handler
    finally:
        jax.config.update("jax_log_compiles", before)
        logger.removeHandler(handler)


def test_other_n_and_host_settings_reuse_the_compiled_engine(compiles):
    model = bj.models.duffing_pendulum(**CASES[1])
    quiet = {"seed": 0, "progress": False}
    bj.basin_stability(model, PAPER_RANGES, 1000, **quiet)
    first = list(compiles.names)
    assert "jit(run_queue)" in first or not first  # compiled now, or found compiled
    compiles.names.clear()
    bj.basin_stability(model, PAPER_RANGES, 3000, **quiet)
    bj.basin_stability(model, PAPER_RANGES, 5000, **quiet)
    bj.basin_stability(model, PAPER_RANGES, 5000, diagnose=False, keep_trials=False, **quiet)
    bj.basin_stability(model, PAPER_RANGES, 5000, seed=1, progress=False, max_attractors=32)
    engine = [n for n in compiles.names if n == "jit(run_queue)"]
    assert engine == [], compiles.names
    # The first call compiled the engine once (not once per call signature): the
    # queue position goes back to the host after every call.
    assert first.count("jit(run_queue)") <= 1, first


def test_the_engine_depends_on_engine_settings_only():
    s = bj.Settings()
    host = s.replace(diagnose=False, linear_stability=False, lanes=64, chunk_size=1024,
                     max_attractors=8, workers=1, cluster_tol=0.1, lyapunov_blocks=100)  # fmt: skip
    assert host.engine == s.engine and hash(host.engine) == hash(s.engine)
    assert s.replace(dt=0.01).engine != s.engine
    assert s.replace(max_blocks=100).engine != s.engine


def test_import_leaves_the_heavy_optional_modules_unloaded():
    """Issue 25.3 (import only what a call needs): `import basinjax` loads neither
    scipy.stats (~1 s; the intervals use scipy.special's betaincinv, checked against
    beta.ppf in test_intervals), nor matplotlib, nor scipy.optimize/ndimage."""
    import subprocess
    import sys

    code = (
        "import sys, basinjax; "
        "print(sorted(m for m in ('scipy.stats', 'matplotlib', 'scipy.optimize', "
        "'scipy.ndimage') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
