"""Single-node basin stability of the 100-node grid (issue 24), two source trees
taking turns in fresh processes (each tree on PYTHONPATH, this one's benchmarks/
for the grid).

    python benchmarks/single_node_ab.py OLD_TREE NEW_TREE [ROUNDS] [NODES]

Each process (its cwd the tree, so that the tree's own basinjax is imported, not an
installed one; no persistent compilation cache) runs the grid's single-node basin
stability of the first NODES nodes (500 trials a node, the defaults; the first call,
compilation included) and reports its wall time, the
basin stability of every node, the mean blocks a trial (where the tree reports
them) and how many trials were captured. Writes `single_node_ab.json` after every
round. Timings only: nothing is asserted.
"""

import json
import os
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).parent

CHILD = r"""
import json, sys, time
import numpy as np
import basinjax as bj
from networks import grid
m = grid()
state = bj.models.synchronous_state(m)
t = time.perf_counter()
r = bj.single_node_basin_stability(
    m, state, {"phi": (-np.pi, np.pi), "w": (-15.0, 15.0)}, 500,
    nodes=list(range(int(sys.argv[1]))), progress=False,
)
wall = time.perf_counter() - t
print(json.dumps({
    "wall_s": round(wall, 1),
    "basin_stability": [round(float(v), 4) for v in r.basin_stability.values],
    "mean_blocks": round(float(r.blocks.mean()), 1) if "blocks" in r else None,
    "captured": int(r.attrs.get("captured", 0)),
    "capture": r.attrs.get("capture", "absent"),
}))
"""


def _child(tree: str, nodes: int) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_")}
    env |= {"PYTHONPATH": f"{tree}{os.pathsep}{HERE}", "BASINJAX_NO_CACHE": "1"}
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(nodes)], cwd=tree, env=env, capture_output=True,
        text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(old: str, new: str, rounds: int = 1, nodes: int = 4) -> None:
    result = {"machine": "2-core AVX-512 VM (CPU)", "nodes": nodes, "n_per_node": 500,
              "old": old, "new": new, "rounds": []}  # fmt: skip
    for r in range(rounds):
        order = (("old", old), ("new", new))
        row = {name: _child(tree, nodes) for name, tree in (order if r % 2 == 0 else order[::-1])}
        result["rounds"].append(row)
        print(r, json.dumps(row), flush=True)
        HERE.joinpath("single_node_ab.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(args[0], args[1], *(int(a) for a in args[2:4]))
