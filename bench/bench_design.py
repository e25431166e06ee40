"""Field-design benchmark: each method's time next to the time of one sparse
factorization of a system of the same size and sparsity (the floor it cannot beat),
measured in the same run, on ~10k, ~100k and ~1M faces (decimated-knight subdivided).

Usage: python bench/bench_design.py [max_faces]
"""

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
import core  # noqa: E402
from bench_foundation import DATA, midpoint_subdivide  # noqa: E402
from core.linear_solvers import factorize  # noqa: E402


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def main(max_faces=1_100_000):
    pm = core.read_mesh(os.path.join(DATA, "decimated-knight.off"))
    V, F = pm.V, pm.F
    dummy = np.zeros((len(F), 1, 3))
    rows = []
    while len(F) <= max_faces:
        if len(F) >= 10_000:
            mesh = core.TriMesh(V, F)
            tb = core.FaceTangentBundle(mesh)
            L = core.connection_laplacian(tb, 4)
            floor, _ = timed(lambda: factorize(L))
            rng = np.random.default_rng(0)
            spaces = rng.choice(tb.n_spaces, 20, replace=False)
            hard, _ = timed(lambda: core.power_field(tb, 4, spaces, np.exp(1j * rng.uniform(0, 6, 20))))
            free, _ = timed(lambda: core.power_field(tb, 4))
            rows.append((len(F), floor, hard, free))
        V, F, dummy = midpoint_subdivide(V, F, dummy)
    print("\nField design on decimated-knight subdivided (face bundle, N = 4)")
    print(f"{'faces':>10}{'1 factorization':>17}{'power (20 hard)':>17}{'ratio':>7}{'power (optimal)':>17}{'ratio':>7}")
    for n, floor, hard, free in rows:
        print(f"{n:>10,}{floor:>16.3f}s{hard:>16.3f}s{hard / floor:>7.2f}{free:>16.3f}s{free / floor:>7.2f}")
    print("targets (issue 3): power field within 2x of one factorization")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1_100_000)
