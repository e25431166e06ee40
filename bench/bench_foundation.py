"""Foundation benchmark: topology, face tangent bundle and principal matching on a
~1M-face mesh (a shared mesh with its field, subdivided), with time per stage and
peak memory. Target (issue 2): under 5 s in total and under 2 GB peak.

Usage: python bench/bench_foundation.py
Runs train-station (with its N = 5 field) subdivided 4 times (852,480 faces), and
decimated-knight subdivided 5 times (1,024,000 faces) with a 4-RoSy made by
projecting one fixed direction onto every face.
"""

import os
import resource
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
import core  # noqa: E402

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



def subdivision_levels(name, min_faces, max_faces):
    """(V, F) of a shared mesh split 1-to-4 again and again, at every level with between
    ``min_faces`` and ``max_faces`` faces."""
    pm = core.read_mesh(os.path.join(DATA, name))
    V, F = pm.V, pm.F
    dummy = np.zeros((len(F), 1, 3))
    while len(F) <= max_faces:
        if len(F) >= min_faces:
            yield V, F
        V, F, dummy = midpoint_subdivide(V, F, dummy)


def _projected_rosy(V, F, N=4):
    """(nF, N, 3) N-RoSy: a fixed direction projected on every face, rotated N ways."""
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    d = np.array([0.3, 0.5, 0.8])
    x = d - (n @ d)[:, None] * n
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(n, x)
    a = 2 * np.pi * np.arange(N) / N
    return np.cos(a)[None, :, None] * x[:, None] + np.sin(a)[None, :, None] * y[:, None]


def main(mesh_name, field_name, levels):
    pm = core.read_mesh(os.path.join(DATA, mesh_name))
    V, F = pm.V, pm.F
    if field_name:
        N, vectors = core.read_raw_field(os.path.join(DATA, field_name))
    else:
        N, vectors = 4, _projected_rosy(V, F)
    for _ in range(levels):
        V, F, vectors = midpoint_subdivide(V, F, vectors)
    rows = []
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
    rss_peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    print(f"\nFoundation benchmark: {mesh_name} subdivided x{levels}: "
          f"{mesh.n_faces:,} faces, {mesh.n_vertices:,} vertices, N = {N}")
    print(f"{'stage':<40}{'seconds':>10}")
    for name, sec in rows:
        print(f"{name:<40}{sec:>10.3f}")
    print(f"{'total':<40}{total:>10.3f}   (target < 5 s)")
    print(f"{'peak resident memory so far (MB)':<40}{rss_peak:>10.0f}   (target < 2048 MB)")
    print(f"singularities: {len(matched.sing_indices)}, sum of local + boundary indices "
          f"{matched.sing_indices.sum() + matched.boundary_indices.sum()} = N chi = "
          f"{N * mesh.euler_characteristic}")


if __name__ == "__main__":
    main("train-station.off", "train-station-5.rawfield", 4)
    main("decimated-knight.off", None, 5)
