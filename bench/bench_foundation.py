"""Foundation benchmark: topology, face tangent bundle and principal matching on a
~1M-face mesh (a shared mesh with its field, subdivided), with time per stage and
peak memory. Target (issue 2): under 5 s in total and under 2 GB peak.

Usage: python bench/bench_foundation.py [levels]   (default 4: train-station, 852,480 faces)
"""

import os
import resource
import sys
import time
import tracemalloc

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
import core  # noqa: E402

TRACE = False
DATA = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data")


def midpoint_subdivide(V, F, vectors):
    """One 1-to-4 split; children inherit their parent's extrinsic vectors."""
    nV = len(V)
    he = np.stack([F, F[:, [1, 2, 0]]], axis=2).reshape(-1, 2)
    key = np.minimum(he[:, 0], he[:, 1]) * nV + np.maximum(he[:, 0], he[:, 1])
    uniq, inv = np.unique(key, return_inverse=True)
    a, b = uniq // nV, uniq % nV
    V2 = np.concatenate([V, 0.5 * (V[a] + V[b])])
    m = (nV + inv).reshape(-1, 3)  # midpoint of edge F[:,k] -> F[:,k+1]
    F2 = np.concatenate([
        np.stack([F[:, 0], m[:, 0], m[:, 2]], 1),
        np.stack([F[:, 1], m[:, 1], m[:, 0]], 1),
        np.stack([F[:, 2], m[:, 2], m[:, 1]], 1),
        m,
    ])
    return V2, F2, np.concatenate([vectors] * 4)


def main(levels=4):
    pm = core.read_mesh(os.path.join(DATA, "train-station.off"))
    N, vectors = core.read_raw_field(os.path.join(DATA, "train-station-5.rawfield"))
    V, F = pm.V, pm.F
    for _ in range(levels):
        V, F, vectors = midpoint_subdivide(V, F, vectors)
    rows = []
    tracemalloc.start() if TRACE else None
    t_all = time.perf_counter()

    t = time.perf_counter()
    mesh = core.TriMesh(V, F)
    rows.append(("mesh topology + validation", time.perf_counter() - t))
    t = time.perf_counter()
    bundle = core.FaceTangentBundle(mesh)
    rows.append(("face tangent bundle (incl. cycles)", time.perf_counter() - t))
    t = time.perf_counter()
    field = core.CartesianField.from_extrinsic(bundle, vectors)
    rows.append(("project raw field", time.perf_counter() - t))
    t = time.perf_counter()
    matched = core.principal_matching(field)
    rows.append(("principal matching + singularities", time.perf_counter() - t))
    total = time.perf_counter() - t_all
    _, traced_peak = tracemalloc.get_traced_memory()
    rss_peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    print(f"\nFoundation benchmark: train-station subdivided x{levels}: "
          f"{mesh.n_faces:,} faces, {mesh.n_vertices:,} vertices, N = {N}")
    print(f"{'stage':<40}{'seconds':>10}")
    for name, sec in rows:
        print(f"{name:<40}{sec:>10.3f}")
    print(f"{'total':<40}{total:>10.3f}   (target < 5 s)")
    print(f"{'peak traced numpy memory (MB)':<40}{traced_peak / 2**20:>10.0f}")
    print(f"{'peak resident memory (MB)':<40}{rss_peak:>10.0f}   (target < 2048 MB)")
    print(f"singularities: {len(matched.sing_indices)}, sum of local + boundary indices "
          f"{matched.sing_indices.sum() + matched.boundary_indices.sum()} = N chi = "
          f"{N * mesh.euler_characteristic}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4)
