"""Field-design benchmark: each method's time next to the time of one sparse
factorization of a system of the same size and sparsity (the floor it cannot beat),
measured in the same run, on ~10k, ~100k and ~1M faces (decimated-knight subdivided).

Usage: python bench/bench_design.py [max_faces]

Each method's peak memory at the largest size is measured in a process of its own
(``bench_design.py --memory METHOD FACES``; ``--memory-table FACES`` prints only that
table). Floors are double-precision factorizations; the methods themselves factorize
large systems in single precision with iterative refinement (see core/linear_solvers.py).
"""

import os
import resource
import subprocess
import sys
import time

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
import core  # noqa: E402
from bench_foundation import DATA, midpoint_subdivide  # noqa: E402
from core.linear_solvers import factorize  # noqa: E402
from core.polyvector import _interleave  # noqa: E402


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
            floor, _ = timed(lambda: factorize(L, single_precision=False))
            rng = np.random.default_rng(0)
            spaces = rng.choice(tb.n_spaces, 20, replace=False)
            hard, _ = timed(lambda: core.power_field(tb, 4, spaces, np.exp(1j * rng.uniform(0, 6, 20))))
            free, _ = timed(lambda: core.power_field(tb, 4))
            # PolyVector (N = 4, sign-symmetric: coefficients of degree 4 and 2 per face)
            pv_floor, _ = timed(lambda: factorize(_interleave([L, core.connection_laplacian(tb, 2)], tb.n_spaces),
                                                  single_precision=False))
            pv, _ = timed(lambda: core.polyvector_field(tb, 4, spaces, np.exp(1j * rng.uniform(0, 6, 20))))
            # index prescription: eight +1/4 singularities (the knight is a sphere), and
            # the factorization of H W^-1 H^T it needs
            solver = core.IndexPrescriptionSolver(tb, 4)
            vertices = rng.choice(len(V), 8, replace=False)
            ip, _ = timed(lambda: core.index_prescription(tb, 4, vertices, np.ones(8, dtype=int)))
            rows_kept = np.setdiff1d(np.arange(tb.n_cycles), solver._dependent)
            Hr = tb.cycles.tocsr()[rows_kept]
            ip_floor, _ = timed(lambda: factorize(Hr @ sp.diags(solver._w_inv) @ Hr.T, single_precision=False))
            rows.append((len(F), floor, hard, free, pv_floor, pv, ip_floor, ip))
        V, F, dummy = midpoint_subdivide(V, F, dummy)
    print("\nField design on decimated-knight subdivided (face bundle, N = 4); ratio = time / floor")
    print(f"{'faces':>10}{'floor':>9}{'power 20 hard':>15}{'ratio':>7}{'power optimal':>15}{'ratio':>7}"
          f"{'PV floor':>10}{'PolyVector':>12}{'ratio':>7}{'IP floor':>10}{'index presc.':>14}{'ratio':>7}")
    for n, floor, hard, free, pv_floor, pv, ip_floor, ip in rows:
        print(f"{n:>10,}{floor:>8.3f}s{hard:>14.3f}s{hard / floor:>7.2f}{free:>14.3f}s{free / floor:>7.2f}"
              f"{pv_floor:>9.3f}s{pv:>11.3f}s{pv / pv_floor:>7.2f}{ip_floor:>9.3f}s{ip:>13.3f}s{ip / ip_floor:>7.2f}")
    memory_table(rows[-1][0])
    print("targets (issue 3): power field and index prescription within 2x of their floor, "
          "PolyVector within 3x; memory under 4 GB at 1M faces")


def memory_table(largest):
    print(f"\npeak memory of each method at {largest:,} faces, in a process of its own (mesh and bundle included)")
    for method in METHODS:
        out = subprocess.run([sys.executable, __file__, "--memory", method, str(largest)], capture_output=True,
                             text=True, check=True).stdout.split()
        print(f"{method:>24}: {float(out[0]):.2f} GB (mesh and bundle alone {float(out[1]):.2f} GB)")


METHODS = ["power (20 hard)", "power (optimal)", "PolyVector (20 hard)", "index prescription"]


def knight(faces):
    pm = core.read_mesh(os.path.join(DATA, "decimated-knight.off"))
    V, F = pm.V, pm.F
    dummy = np.zeros((len(F), 1, 3))
    while len(F) < faces:
        V, F, dummy = midpoint_subdivide(V, F, dummy)
    return V, F


def peak_gb():
    """This process's peak resident memory in GB (VmHWM: ru_maxrss would report the
    parent's peak in a child process)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024 ** 2
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 ** 2


def memory(method, faces):
    """Print the peak RSS (GB) of one method, and that before it ran."""
    V, F = knight(faces)
    tb = core.FaceTangentBundle(core.TriMesh(V, F))
    before = peak_gb()
    rng = np.random.default_rng(0)
    spaces, directions = rng.choice(tb.n_spaces, 20, replace=False), np.exp(1j * rng.uniform(0, 6, 20))
    if method == "power (20 hard)":
        core.power_field(tb, 4, spaces, directions)
    elif method == "power (optimal)":
        core.power_field(tb, 4)
    elif method == "PolyVector (20 hard)":
        core.polyvector_field(tb, 4, spaces, directions)
    else:
        core.index_prescription(tb, 4, rng.choice(len(V), 8, replace=False), np.ones(8, dtype=int))
    print(peak_gb(), before)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--memory":
        memory(sys.argv[2], int(sys.argv[3]))
    elif len(sys.argv) > 1 and sys.argv[1] == "--memory-table":
        memory_table(int(sys.argv[2]))
    else:
        main(int(sys.argv[1]) if len(sys.argv) > 1 else 1_100_000)
