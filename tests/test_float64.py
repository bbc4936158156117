"""Importing basinjax changes no global JAX setting, and its results are float64
anyway (issue 13). Run in a fresh process: this test process opts into float64."""

import json
import subprocess
import sys

SCRIPT = r"""
import json
import jax, jax.numpy as jnp
keys = ("jax_enable_x64", "jax_compilation_cache_dir",
        "jax_persistent_cache_min_compile_time_secs", "jax_persistent_cache_min_entry_size_bytes")
before = {k: getattr(jax.config, k) for k in keys}
import basinjax as bj
after_import = {k: getattr(jax.config, k) for k in keys}
model = bj.models.driven_pendulum()
res = bj.basin_stability(model, {"theta": (-2.62, 3.67), "omega": (-10, 10)}, 128,
                         seed=0, progress=False)
orbit = bj.fixed_point(model, res.representative.sel(attractor="FP").values)
after_run = {k: getattr(jax.config, k) for k in keys}
print(json.dumps({
    "before": before, "after_import": after_import, "after_run": after_run,
    "user_dtype": str(jnp.asarray(0.1).dtype),
    "theta": str(res.theta.dtype), "rep": str(res.representative.dtype),
    "p_fp": float(res.probability.sel(attractor="FP")),
    "orbit_state": str(orbit.state.dtype),
    "args": str(model.args["alpha"].dtype),
}))
"""


def test_import_changes_no_jax_setting_and_results_are_float64():
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["before"]["jax_enable_x64"] is False
    assert r["after_import"] == r["before"] and r["after_run"] == r["before"]
    assert r["user_dtype"] == "float32"  # the user's own JAX code is untouched
    assert r["theta"] == r["rep"] == r["orbit_state"] == r["args"] == "float64"
    # FP share as in a float64 process: bSTAB's 0.152, n = 128 (3 standard errors)
    assert abs(r["p_fp"] - 0.152) < 3 * (0.152 * 0.848 / 128) ** 0.5
