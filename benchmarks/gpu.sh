#!/usr/bin/env bash
# Case 1 at n = 1e6 on a GPU, in one short run: installs basinjax with CUDA JAX,
# runs a warm-up at n = 1e4 (compiles), then n = 1e6, and writes trials/s to
# $OUT/gpu.json (or ./gpu.json). Budget: under 5 minutes of device time.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${OUT:-.}"
python3 -m pip install -q "jax[cuda12]" . 2>&1 | tail -2 || true
PYTHONUNBUFFERED=1 timeout 280 python3 - "$out" <<'PY'
import json, sys, time
import jax
import basinjax as bj
from basinjax.models.duffing import CASES, PAPER_RANGES

model = bj.models.duffing_pendulum(**CASES[1])
# One worker per GPU; lanes sized for a GPU (thousands side by side, not hundreds).
kw = dict(seed=0, progress=False, lanes=65536, chunk_size=262144)
t = time.perf_counter(); bj.basin_stability(model, PAPER_RANGES, 10_000, **kw); warm = time.perf_counter() - t
t = time.perf_counter(); res = bj.basin_stability(model, PAPER_RANGES, 1_000_000, **kw); el = time.perf_counter() - t
out = {"device": str(jax.devices()[0]), "n": 1_000_000, "seconds": el, "trials_per_s": 1e6 / el,
       "warmup_seconds_n1e4": warm, "P_I": float(res.probability.sel(attractor="I"))}
print(json.dumps(out))
json.dump(out, open(f"{sys.argv[1]}/gpu.json", "w"), indent=1)
PY
