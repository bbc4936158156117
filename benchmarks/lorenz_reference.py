"""Independent reference for the Lorenz shares at r = 24.5 (docs/attractors.md).

Plain numpy, no basinjax: N initial conditions drawn uniformly from
x, y in [-20, 20], z in [0, 40] (numpy's generator, not JAX's keys), all integrated
side by side with classical RK4 at dt = 0.005 for t = 3000, then classified by the
final state: within 0.5 of C+ or C- = (+-sqrt(b(r-1)), +-sqrt(b(r-1)), r-1), else
the chaotic attractor. Also checks that the classification of every trial is the
same at t = 2000 (no trial still in transit).

    python benchmarks/lorenz_reference.py [N]
"""

import json
import sys
import time

import numpy as np

S, R, B = 10.0, 24.5, 8.0 / 3.0


def f(u):
    x, y, z = u
    return np.stack([S * (y - x), x * (R - z) - y, x * y - B * z])


def classify(u):
    c = np.sqrt(B * (R - 1))
    near = lambda sx: np.max(np.abs(u - np.array([[sx * c], [sx * c], [R - 1]])), axis=0) < 0.5  # noqa: E731
    return np.where(near(1), 1, np.where(near(-1), 2, 0))  # 0 chaotic, 1 C+, 2 C-


def main(n: int = 4000, dt: float = 0.005, t_end: float = 3000.0, t_check: float = 2000.0):
    rng = np.random.default_rng(12345)
    u = np.stack([rng.uniform(-20, 20, n), rng.uniform(-20, 20, n), rng.uniform(0, 40, n)])
    start = time.time()
    steps, check = int(round(t_end / dt)), int(round(t_check / dt))
    early = None
    for i in range(steps):
        k1 = f(u)
        k2 = f(u + dt / 2 * k1)
        k3 = f(u + dt / 2 * k2)
        k4 = f(u + dt * k3)
        u = u + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if i + 1 == check:
            early = classify(u)
    final = classify(u)
    counts = np.bincount(final, minlength=3)
    out = {
        "n": n,
        "dt": dt,
        "t_end": t_end,
        "chaotic": int(counts[0]),
        "C+": int(counts[1]),
        "C-": int(counts[2]),
        "changed_after_t_check": int(np.sum(early != final)),
        "seconds": round(time.time() - start, 1),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4000)
