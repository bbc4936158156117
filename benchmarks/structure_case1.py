"""Basin structure of the paper's Case 1: the table in docs/structure.md.

    python benchmarks/structure_case1.py            # ~6 minutes on 2 cores

For each section of Brzeski et al. (2018) Fig. 3 (a 2-D slice, the other two
coordinates fixed) a 200 x 200 `basins_grid` gives the basin entropy Sb, Sbb, the
fractal test and alpha on the grid; random pairs in the same slice give alpha without
a grid; random pairs in the whole 4-D box give the boundary's dimension there (no grid
could: 200^4 trials). Roughness (the paper's reading of its histograms) comes from
one basin_stability run. Results go to benchmarks/structure_case1.json.
"""

import json
import math
import time
from pathlib import Path

import basinjax as bj
from basinjax.models.duffing import PAPER_RANGES

HERE = Path(__file__).resolve().parent
POINTS = 200
PAIRS = 2000
ROUGHNESS_N = 200_000  # ~4,800 trials a bin of 42: a standard error of ~0.7% per bin
REGIONS = {
    "phi in (-0.5, 0.5)": {"phi": (-0.5, 0.5)},
    "phi in (2.64, pi)": {"phi": (2.64, math.pi)},
    "phidot in (-0.64, 0.64)": {"phidot": (-0.64, 0.64)},
    "phidot in (3.36, 4)": {"phidot": (3.36, 4.0)},
}
SECTIONS = {
    "(x, xdot) at phi = 0, phidot = 2": (
        {"x": (-2, 2), "xdot": (-2, 2)}, {"phi": 0.0, "phidot": 2.0}),
    "Fig. 3c: (phi, phidot) at x = -0.24, xdot = 0.74": (
        {"phi": (-math.pi, math.pi), "phidot": (-4, 4)}, {"x": -0.24, "xdot": 0.74}),
    "Fig. 3d: (phi, phidot) at x = -0.18, xdot = 1.70": (
        {"phi": (-math.pi, math.pi), "phidot": (-4, 4)}, {"x": -0.18, "xdot": 1.70}),
}  # fmt: skip


def _section(model, axes, fixed):
    grid = {name: (lo, hi, POINTS) for name, (lo, hi) in axes.items()}
    g = bj.basins_grid(model, grid, fixed, progress=False)
    ent, test = bj.basin_entropy(g), bj.fractal_test(g)
    on_grid = bj.uncertainty_exponent_grid(g)
    pairs = bj.uncertainty_exponent(model, {**axes, **fixed}, PAIRS, progress=False)
    names = bj.attractor_names(g)
    return {
        "share": {names[int(c)]: float((g == c).mean()) for c in sorted(set(g.values.ravel()))},
        "Sb": float(ent.Sb), "Sbb": float(ent.Sbb), "fractal_Sbb_log2": bool(ent.fractal),
        "fractal_test": bool(test.fractal), "Sbb_balls": float(test.Sbb),
        "alpha_grid": float(on_grid.alpha), "alpha_grid_se": float(on_grid.alpha_stderr),
        "alpha_pairs": float(pairs.alpha), "alpha_pairs_se": float(pairs.alpha_stderr),
    }  # fmt: skip


def main():
    start = time.time()
    model = bj.models.duffing_pendulum()
    out = {"points": POINTS, "pairs": PAIRS, "sections": {}}
    for title, (axes, fixed) in SECTIONS.items():
        out["sections"][title] = _section(model, axes, fixed)
        print(title, out["sections"][title], flush=True)
    out["random_4d"] = {}
    for perturb in (None, ("x", "xdot"), ("phi", "phidot")):
        full = bj.uncertainty_exponent(model, PAPER_RANGES, PAIRS, perturb=perturb, progress=False)
        out["random_4d"][full.attrs["perturbed"]] = {
            "alpha": float(full.alpha), "alpha_se": float(full.alpha_stderr),
            "dimension": float(full.dimension), "uncertain": full.uncertain.values.tolist(),
        }  # fmt: skip
        print(perturb, out["random_4d"][full.attrs["perturbed"]], flush=True)
    # The paper's reading (Section 3.1.1): basins compact around phi = 0 and phidot = 0,
    # more complex at the ends of their ranges. Random pairs in those regions, with
    # every other coordinate over its whole range, measure it.
    out["regions"] = {}
    for title, region in REGIONS.items():
        r = bj.uncertainty_exponent(model, {**PAPER_RANGES, **region}, PAIRS, progress=False)
        out["regions"][title] = {"alpha": float(r.alpha), "alpha_se": float(r.alpha_stderr),
                                 "uncertain": r.uncertain.values.tolist()}  # fmt: skip
        print(title, out["regions"][title], flush=True)
    res = bj.basin_stability(model, PAPER_RANGES, ROUGHNESS_N, progress=False, keep_trials=True)
    rough = bj.compactness(res)
    out["roughness"] = {
        a: rough.roughness.sel(attractor=a).to_series().to_dict() for a in ("I", "II")
    }
    out["seconds"] = time.time() - start
    (HERE / "structure_case1.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
