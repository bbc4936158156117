"""The `basinjax` console script.

`basinjax run` (no arguments) runs Case 1 of Brzeski et al. (2018) at a modest n,
prints the probability table with 95% intervals and writes a netCDF file.
"""

import argparse
import sys
import time

from . import defaults

CASES = {
    "1": "Duffing oscillator with pendulum, Case 1 (f=0.5, omega=1.1): attractors I, II",
    "2": "Duffing oscillator with pendulum, Case 2 (f=1.0, omega=3.0): attractors I-VI",
    "pendulum": "damped pendulum with constant torque (bSTAB's case): FP, LC",
}


def _case(name: str):
    from . import models

    if name == "pendulum":
        return models.driven_pendulum(), models.pendulum.PAPER_RANGES
    forcing = models.duffing.CASES[int(name)]
    return models.duffing_pendulum(**forcing), models.duffing.PAPER_RANGES


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="basinjax",
        description=(
            "Sample-based basin stability (Brzeski et al. 2018). "
            "`basinjax run` with no options runs Case 1 of the paper."
        ),
    )
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser(
        "run",
        help="run a built-in case and write a netCDF result",
        description="Run a built-in case: " + "; ".join(f"{k}: {v}" for k, v in CASES.items()),
    )
    run.add_argument("--case", choices=sorted(CASES), default="1", help="which case (default 1)")
    run.add_argument(
        "-n",
        type=int,
        default=defaults.DEFAULT_N,
        help=f"trials (default {defaults.DEFAULT_N})",
    )
    run.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    run.add_argument(
        "-o",
        "--output",
        default=None,
        help="output file (.nc or .zarr; default case<CASE>.nc)",
    )
    run.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return p


def _run(args) -> int:
    import basinjax

    model, ranges = _case(args.case)
    print(f"basinjax run: {CASES[args.case]}; n={args.n}, seed={args.seed}", flush=True)
    start = time.perf_counter()
    res = basinjax.basin_stability(
        model, ranges, args.n, seed=args.seed, progress=not args.no_progress
    )
    elapsed = time.perf_counter() - start
    print(basinjax.results.table(res))
    output = args.output or f"case{args.case}.nc"
    basinjax.save(res, output)
    print(f"{args.n} trials in {elapsed:.1f} s ({args.n / elapsed:.0f} trials/s); wrote {output}")
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "run":
            return _run(args)
    except (TypeError, ValueError) as e:
        print(f"basinjax: error: {e}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":
    sys.exit(main())
