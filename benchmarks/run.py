"""Benchmarks: basinjax against the code a user would otherwise write, in one run.

    python benchmarks/run.py                 # everything that fits in ~10 minutes
    python benchmarks/run.py --only numba    # one measurement
    python benchmarks/run.py --large         # scaling up to n = 1e6 too
    python benchmarks/run.py --paper         # Case 1 at the paper's 2.5 million trials

Every measurement runs in its own process (so that peak memory is its own) on the
same machine, one after the other. Results go to benchmarks/results.json and a
Markdown table on stdout; the scaling plot to benchmarks/scaling.png. Timings are
not tests: nothing here asserts a speed.
"""

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PYBASIN_VENV = Path(os.environ.get("PYBASIN_VENV", "/tmp/basinjax-pybasin-venv"))


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _compile_seconds():
    """Sum of JAX's trace/lower/compile event durations, via jax.monitoring."""
    import jax

    total = {"s": 0.0}

    def listen(event, duration, **kw):
        if "/jax/core/compile/" in event:
            total["s"] += duration

    jax.monitoring.register_event_duration_secs_listener(listen)
    return total


def one_basinjax(case: str, n: int) -> dict:
    compiled = _compile_seconds()
    t_import = time.perf_counter()
    import basinjax as bj
    from basinjax.models import duffing, pendulum

    imported = time.perf_counter() - t_import

    bj.enable_compilation_cache()  # as the `basinjax` command does: measured warm and cold

    if case == "pendulum":
        model, ranges = bj.models.driven_pendulum(), pendulum.PAPER_RANGES
    else:
        model, ranges = bj.models.duffing_pendulum(**duffing.CASES[int(case)]), duffing.PAPER_RANGES
    t0 = time.perf_counter()
    res = bj.basin_stability(model, ranges, n, seed=0, progress=False)
    first = time.perf_counter() - t0
    first_compile = compiled["s"]
    t0 = time.perf_counter()
    bj.basin_stability(model, ranges, n, seed=1, progress=False)
    second = time.perf_counter() - t0
    name = res.attractor.values[0]
    return {
        "what": f"basinjax case {case}",
        "n": n,
        "trials_per_s_cold": n / first,
        "trials_per_s_warm": n / second,
        # end to end as a user's script sees it: the import and the first call
        "trials_per_s_end_to_end": n / (imported + first),
        "import_s": imported,
        "compile_s_first_call": first_compile,
        "probability": {
            str(a): float(p)
            for a, p in zip(res.attractor.values, res.probability.values, strict=True)
            if p > 0
        },
        "first_attractor": str(name),
        "mean_periods": float(res.blocks.mean()),
        # Trajectory-steps per second and core: the blocks integrated, times the RK4
        # steps a block, over the warm call's time (Case 1: one period = 64 steps).
        "steps_per_s_per_core": float(res.blocks.sum())
        * res.attrs["setting_steps_per_period"]
        / second
        / (os.cpu_count() or 1),
        "peak_mb": _peak_mb(),
    }


def one_numba(n: int, simd: bool = False) -> dict:
    """The scalar numba kernel, or (`simd`) the lanes-innermost one with vectorisable
    sin/cos (`baselines.py`), on all cores."""
    sys.path.insert(0, str(HERE))
    import baselines

    y0 = baselines.initial_conditions(n)
    solve = baselines.numba_simd_kernel() if simd else baselines.numba_kernel()
    solve(y0[:2])  # compile
    t0 = time.perf_counter()
    swing = solve(y0)
    el = time.perf_counter() - t0
    import numba

    kind = "SIMD RK4 (lanes innermost, polynomial sin/cos)" if simd else "RK4"
    return {
        "what": f"numba {kind}, {baselines.PERIODS} periods x {baselines.SPP} steps, "
        f"{numba.get_num_threads()} threads",
        "n": n,
        "trials_per_s_warm": n / el,
        "steps_per_s_per_core": n
        * baselines.PERIODS
        * baselines.SPP
        / el
        / numba.get_num_threads(),
        "probability": {"I": float((swing < 0.05).mean())},
        "peak_mb": _peak_mb(),
    }


def one_paper(n: int, store: str) -> dict:
    """Case 1 at the paper's n with a progress bar and a store (resumable)."""
    import basinjax as bj
    from basinjax.models import duffing

    bj.enable_compilation_cache()

    model = bj.models.duffing_pendulum(**duffing.CASES[1])
    t0 = time.perf_counter()
    res = bj.basin_stability(model, duffing.PAPER_RANGES, n, seed=0, store=store, keep_trials=False)
    el = time.perf_counter() - t0
    r = res.sel(attractor="I")
    return {
        "what": f"basinjax Case 1 at n = {n:,}, store {store}",
        "n": n,
        "seconds": el,
        "trials_per_s": n / el,
        "P_I": float(r.probability),
        "P_I_interval": [float(r.ci_low), float(r.ci_high)],
        "P_I_stderr": float(r.stderr),
        "peak_mb": _peak_mb(),
    }


def one_scipy(n: int) -> dict:
    sys.path.insert(0, str(HERE))
    import baselines

    y0 = baselines.initial_conditions(n)
    t0 = time.perf_counter()
    baselines.scipy_solve(y0)
    el = time.perf_counter() - t0
    return {
        "what": "scipy solve_ivp RK45 rtol 1e-6, per trajectory",
        "n": n,
        "trials_per_s_warm": n / el,
        "peak_mb": _peak_mb(),
    }


PYBASIN_SCRIPT = r"""
# pyBasin 0.2.0 on its damped driven pendulum case (alpha=0.1, T=0.5, K=1, its
# default solver over t in [0, 1000], N=10,000), with its defaults for features and
# clustering. Written against pyBasin's public API; nothing is copied from it.
import json, math, time
t0 = time.perf_counter()
import jax.numpy as jnp
from pybasin.basin_stability_estimator import BasinStabilityEstimator
from pybasin.sampler import UniformRandomSampler
from pybasin.solvers.jax_ode_system import JaxODESystem

class Pendulum(JaxODESystem):
    def ode(self, t, y, p):
        return jnp.stack([y[1], -p[0] * y[1] + p[1] - p[2] * jnp.sin(y[0])])

ode = Pendulum({"alpha": 0.1, "T": 0.5, "K": 1.0})
off = math.asin(0.5)
sampler = UniformRandomSampler([-math.pi + off, -10.0], [math.pi + off, 10.0], device="cpu")
bse = BasinStabilityEstimator(ode_system=ode, sampler=sampler, n=10_000)
t1 = time.perf_counter()
res = bse.run()
t2 = time.perf_counter()
print(json.dumps({"n": int(res["n_samples"]), "seconds": t2 - t1, "import_setup_s": t1 - t0,
                  "bs": {str(k): float(v) for k, v in res["basin_stability"].items()}}))
"""


def one_pybasin() -> dict:
    py = PYBASIN_VENV / "bin" / "python"
    if not py.exists():
        msg = _install_pybasin()
        if msg:
            return {"what": "pyBasin 0.2.0", "skipped": msg}
    # pyBasin looks for a project root (pyproject.toml or .git) for its cache: give it one.
    work = Path(tempfile.mkdtemp())
    (work / "pyproject.toml").write_text("")
    t0 = time.perf_counter()
    proc = subprocess.run(
        [str(py), "-c", PYBASIN_SCRIPT], capture_output=True, text=True, timeout=3600, cwd=work
    )
    wall = time.perf_counter() - t0
    if proc.returncode:
        return {
            "what": "pyBasin 0.2.0",
            "skipped": "its pendulum case failed: " + proc.stderr[-800:],
        }
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["bs"]["FP"] = min(out["bs"].values())  # its clusters are unnamed; FP is the smaller
    return {
        "what": "pyBasin 0.2.0, its own damped pendulum case",
        "n": out["n"],
        "seconds_estimate": out["seconds"],
        "seconds_end_to_end": wall,
        "trials_per_s_end_to_end": out["n"] / wall,
        "probability": out["bs"],
    }


def _install_pybasin() -> str:
    """Install pyBasin in its own environment (Python >= 3.12); '' on success."""
    candidates = [
        Path(p)
        for p in (
            os.environ.get("PYBASIN_PYTHON", ""),
            str(Path.home() / ".pyenv/versions/3.12.1/bin/python"),
            "/usr/bin/python3.12",
        )
        if p
    ]
    python = next((p for p in candidates if p.exists()), None)
    if python is None:
        return "no Python >= 3.12 found (set PYBASIN_PYTHON)"
    steps = [
        [str(python), "-m", "venv", str(PYBASIN_VENV)],
        [str(PYBASIN_VENV / "bin" / "pip"), "install", "-q", "pybasin[jax]==0.2.0"],
    ]
    for cmd in steps:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode:
            return f"could not install pyBasin ({' '.join(cmd[-2:])}): {proc.stderr[-400:]}"
    return ""


def _child(args) -> dict:
    kind, *rest = args.only.split(":")
    n = args.n
    if kind == "basinjax":
        return one_basinjax(rest[0] if rest else "1", n or 4000)
    if kind == "numba":
        return one_numba(n or 2000)
    if kind == "simd":
        return one_numba(n or 8000, simd=True)
    if kind == "scipy":
        return one_scipy(n or 6)
    if kind == "pybasin":
        return one_pybasin()
    if kind == "memory":
        return one_memory(n or 10_000)
    raise SystemExit(f"unknown measurement {args.only!r}")


def _spawn(only: str, n: int | None = None, env=None) -> dict:
    cmd = [sys.executable, __file__, "--child", "--only", only] + (["--n", str(n)] if n else [])
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if proc.returncode:
        return {"what": only, "error": proc.stderr[-1500:]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _second_run_compile() -> dict:
    """Two identical processes sharing a fresh compilation cache: what the second compiles."""
    cache = tempfile.mkdtemp()
    env = {**os.environ, "BASINJAX_CACHE_DIR": cache}
    first = _spawn("basinjax:1", 500, env)
    second = _spawn("basinjax:1", 500, env)
    return {
        "what": "compile time of the first call, fresh cache then warm cache",
        "first_process_s": first.get("compile_s_first_call"),
        "second_process_s": second.get("compile_s_first_call"),
    }


def one_memory(n: int) -> dict:
    """Peak memory of a run of n trials, each cut short (48 periods, then unresolved):
    memory does not depend on how long trials integrate, only on n and the batch."""
    import basinjax as bj
    from basinjax.models import duffing

    model = bj.models.duffing_pendulum(**duffing.CASES[1])
    t0 = time.perf_counter()
    bj.basin_stability(model, duffing.PAPER_RANGES, n, progress=False, min_blocks=48, max_blocks=48)
    return {"n": n, "seconds": time.perf_counter() - t0, "peak_mb": _peak_mb()}


def _scaling(ns) -> list[dict]:
    out = []
    for n in ns:
        r = _spawn("basinjax:1", n)
        out.append(
            {"n": n, "trials_per_s": r.get("trials_per_s_warm"), "peak_mb": r.get("peak_mb")}
        )
    return out


def _plot_scaling(rows, path):
    import matplotlib as mpl

    mpl.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4), layout="constrained")
    ns = [r["n"] for r in rows]
    ax[0].semilogx(ns, [r["trials_per_s"] for r in rows], "o-")
    ax[0].set(xlabel="trials n", ylabel="trials / s (warm)", title="throughput, Case 1")
    ax[1].loglog(ns, [r["peak_mb"] for r in rows], "o-")
    ax[1].set(xlabel="trials n", ylabel="peak RSS (MB)", title="peak memory")
    fig.savefig(path, dpi=130)


def main():
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--only", default=None)
    p.add_argument("--n", type=int, default=None)
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--large", action="store_true", help="scaling up to n = 1e6")
    p.add_argument("--no-pybasin", action="store_true")
    p.add_argument(
        "--paper",
        action="store_true",
        help="Case 1 at the paper's 2.5 million trials (--n to change), with a progress "
        "bar and a store (--store, default paper.store: rerun to resume); writes paper.json",
    )
    p.add_argument("--store", default="paper.store", help=argparse.SUPPRESS)
    p.add_argument(
        "--memory",
        action="store_true",
        help="peak memory at n = 1e4 and 1e6 with trials cut at 48 periods (~10 min)",
    )
    args = p.parse_args()
    if args.child:
        print(json.dumps(_child(args)))
        return
    if args.only:
        print(json.dumps(_spawn(args.only, args.n), indent=1))
        return
    if args.paper:  # in this process: the progress bar is the point
        out = one_paper(args.n or 2_500_000, args.store)
        (HERE / "paper.json").write_text(json.dumps(out, indent=1))
        print(json.dumps(out, indent=1))
        return
    if args.memory:
        rows = [_spawn("memory", n) for n in (10_000, 1_000_000)]
        (HERE / "memory.json").write_text(json.dumps(rows, indent=1))
        print(json.dumps(rows, indent=1))
        return
    results = {
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
        "command": " ".join(["python", "benchmarks/run.py"] + sys.argv[1:]),
        "date": time.strftime("%Y-%m-%d %H:%M"),
    }
    results["basinjax_case1"] = _spawn("basinjax:1", 10_000)
    results["numba_case1"] = _spawn("numba", 2000)
    results["numba_simd_case1"] = _spawn("simd", 8000)
    results["scipy_case1"] = _spawn("scipy", 6)
    # The pendulum twice, in fresh processes sharing a new compilation cache: the very
    # first run (everything compiled) and a second run (the persistent cache warm).
    env = {**os.environ, "BASINJAX_CACHE_DIR": tempfile.mkdtemp()}
    results["basinjax_pendulum_fresh_cache"] = _spawn("basinjax:pendulum", 10_000, env)
    results["basinjax_pendulum"] = _spawn("basinjax:pendulum", 10_000, env)
    results["pybasin_pendulum"] = (
        {"skipped": "--no-pybasin"} if args.no_pybasin else _spawn("pybasin")
    )
    results["second_run_compile"] = _second_run_compile()
    ns = [100, 1_000, 10_000] + ([100_000, 1_000_000] if args.large else [])
    results["scaling"] = _scaling(ns)
    _plot_scaling(results["scaling"], HERE / "scaling.png")
    (HERE / "results.json").write_text(json.dumps(results, indent=1))
    print(_table(results))


def _table(r) -> str:
    b, nb, sp = r["basinjax_case1"], r["numba_case1"], r["scipy_case1"]
    bp, pb = r["basinjax_pendulum"], r["pybasin_pendulum"]
    rows = [
        "| measurement | n | trials/s | P(first attractor) | peak MB |",
        "|---|---|---|---|---|",
    ]

    def row(name, d, key="trials_per_s_warm", att="I"):
        if "error" in d or "skipped" in d:
            rows.append(f"| {name} | - | {d.get('skipped') or 'error'} | - | - |")
            return
        prob = d.get("probability", {}).get(att, float("nan"))
        rows.append(
            f"| {name} | {d['n']} | {d[key]:.0f} | {prob:.3f} | {d.get('peak_mb', math.nan):.0f} |"
        )

    row("basinjax Case 1 (warm)", b)
    row("basinjax Case 1 (cold, with compile)", b, "trials_per_s_cold")
    row("numba RK4 baseline, all cores", nb)
    row("numba SIMD RK4 (lanes innermost), all cores", r.get("numba_simd_case1", {}))
    row("scipy solve_ivp per trajectory", sp)
    row("basinjax damped pendulum (warm)", bp, att="FP")
    bf = r.get("basinjax_pendulum_fresh_cache", {})
    row("basinjax damped pendulum (first call, empty cache)", bf, "trials_per_s_cold", att="FP")
    row("basinjax damped pendulum (first call, warm cache)", bp, "trials_per_s_cold", att="FP")
    row("pyBasin damped pendulum (end to end)", pb, "trials_per_s_end_to_end", att="FP")
    lines = rows + [""]
    if "trials_per_s_warm" in b and "trials_per_s_warm" in nb:
        lines.append(
            "basinjax / numba (Case 1, warm): "
            f"{b['trials_per_s_warm'] / nb['trials_per_s_warm']:.2f}x"
        )
        lines.append(f"basinjax / scipy: {b['trials_per_s_warm'] / sp['trials_per_s_warm']:.0f}x")
    simd = r.get("numba_simd_case1", {})
    if "steps_per_s_per_core" in simd and "steps_per_s_per_core" in b:
        lines.append(
            "trajectory-steps/s per core: basinjax "
            f"{b['steps_per_s_per_core'] / 1e6:.1f} M, numba SIMD "
            f"{simd['steps_per_s_per_core'] / 1e6:.1f} M "
            f"({b['steps_per_s_per_core'] / simd['steps_per_s_per_core']:.2f}x)"
        )
    if "trials_per_s_end_to_end" in pb and "trials_per_s_cold" in bp:
        ref = pb["trials_per_s_end_to_end"]
        for what, d, key in (
            ("import + first call, empty compilation cache", bf, "trials_per_s_end_to_end"),
            ("import + first call, warm compilation cache", bp, "trials_per_s_end_to_end"),
            ("first call, empty compilation cache", bf, "trials_per_s_cold"),
            ("first call, warm compilation cache", bp, "trials_per_s_cold"),
            ("warm", bp, "trials_per_s_warm"),
        ):
            if key in d:
                lines.append(f"basinjax / pyBasin (pendulum, {what}): {d[key] / ref:.1f}x")
    c = r["second_run_compile"]
    lines.append(
        f"compile time: first process {c['first_process_s']:.2f} s, "
        f"second process {c['second_process_s']:.2f} s"
    )
    lines.append(
        "scaling: "
        + ", ".join(
            f"n={s['n']}: {s['trials_per_s']:.0f}/s, {s['peak_mb']:.0f} MB" for s in r["scaling"]
        )
    )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
