"""Field-design benchmark: each method's CPU and wall time at ~16k, ~64k, ~256k and ~1M
faces (decimated-knight subdivided), next to two references measured or recorded for the
same sizes:

- the floor: one double-precision sparse factorization of a system of the same size and
  sparsity, measured in the same run (what a direct method cannot beat);
- Directional's C++ on its dragon subdivided to 100k, 400k and 1.6M faces
  (../shared/NOTES.md, a 2-core machine under load), interpolated log-log to this face
  count (extrapolated below 100k).

Usage: python bench/bench_design.py [max_faces]

Each method's peak memory at the largest size is measured in a process of its own
(``bench_design.py --memory METHOD FACES``; ``--memory-table FACES`` prints only that
table). The methods factorize large systems in single precision with iterative
refinement (see core/linear_solvers.py); they use numpy and scipy only.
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
from bench_foundation import subdivision_levels  # noqa: E402
from core.linear_solvers import factorize  # noqa: E402
from core.polyvector import _interleave  # noqa: E402

# Directional v3 (C++, Eigen's simplicial LDLT), seconds at 100k, 400k and 1.6M faces
DIRECTIONAL_FACES = np.array([100e3, 400e3, 1.6e6])
DIRECTIONAL = {"power (optimal)": [0.575, 3.7, 38.0], "PolyVector (20 hard)": [1.55, 14.7, 243.0],
               "index prescription": [0.37, 2.8, 27.9]}


def directional_seconds(method, faces):
    """Directional's time for ``method`` at ``faces``, interpolated log-log between its
    recorded sizes (the nearest segment's slope outside them)."""
    x, y = np.log(DIRECTIONAL_FACES), np.log(DIRECTIONAL[method])
    k = int(np.clip(np.searchsorted(x, np.log(faces)) - 1, 0, len(x) - 2))
    slope = (y[k + 1] - y[k]) / (x[k + 1] - x[k])
    return float(np.exp(y[k] + slope * (np.log(faces) - x[k])))


def timed(fn):
    """(wall seconds, CPU seconds of this process, fn's result)."""
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t, time.process_time() - c, out


def main(max_faces=1_100_000):
    print(f"load average at the start: {os.getloadavg()[0]:.2f} (2-core machine; CPU time moves less with load "
          "than wall time)")
    rows = []
    for V, F in subdivision_levels("decimated-knight.off", 10_000, max_faces):
        mesh = core.TriMesh(V, F)
        tb = core.FaceTangentBundle(mesh)
        L = core.connection_laplacian(tb, 4)
        rng = np.random.default_rng(0)
        spaces = rng.choice(tb.n_spaces, 20, replace=False)
        row = dict(faces=len(F))
        row["floor"] = timed(lambda: factorize(L, single_precision=False))[:2]
        row["power (20 hard)"] = timed(lambda: core.power_field(tb, 4, spaces,
                                                                np.exp(1j * rng.uniform(0, 6, 20))))[:2]
        row["power (optimal)"] = timed(lambda: core.power_field(tb, 4))[:2]
        # PolyVector (N = 4, sign-symmetric: coefficients of degree 4 and 2 per face)
        row["PV floor"] = timed(lambda: factorize(_interleave([L, core.connection_laplacian(tb, 2)], tb.n_spaces),
                                                  single_precision=False))[:2]
        row["PolyVector (20 hard)"] = timed(lambda: core.polyvector_field(
            tb, 4, spaces, np.exp(1j * rng.uniform(0, 6, 20))))[:2]
        # index prescription: eight +1/4 singularities (the knight is a sphere), and
        # the factorization of H W^-1 H^T it needs
        solver = core.IndexPrescriptionSolver(tb, 4)
        vertices = rng.choice(len(V), 8, replace=False)
        row["index prescription"] = timed(lambda: core.index_prescription(tb, 4, vertices,
                                                                          np.ones(8, dtype=int)))[:2]
        rows_kept = np.setdiff1d(np.arange(tb.n_cycles), solver._dependent)
        Hr = tb.cycles.tocsr()[rows_kept]
        row["IP floor"] = timed(lambda: factorize(Hr @ sp.diags(solver._w_inv) @ Hr.T, single_precision=False))[:2]
        rows.append(row)
        print(f"  measured {len(F):,} faces", flush=True)
    print("\nField design on decimated-knight subdivided (face bundle, N = 4): wall / CPU seconds; "
          "xDir = CPU / Directional's time at this size (interpolated from ../shared/NOTES.md)")
    methods = [("power (optimal)", "floor"), ("power (20 hard)", "floor"), ("PolyVector (20 hard)", "PV floor"),
               ("index prescription", "IP floor")]
    header = f"{'faces':>10}" + "".join(f"{name:>34}" for name, _ in methods)
    print(header)
    print(f"{'':>10}" + "".join(f"{'wall':>8}{'CPU':>8}{'floor CPU':>10}{'xDir':>8}" for _ in methods))
    for row in rows:
        line = f"{row['faces']:>10,}"
        for name, floor in methods:
            wall, cpu = row[name]
            ref = f"{cpu / directional_seconds(name, row['faces']):>8.2f}" if name in DIRECTIONAL else f"{'-':>8}"
            line += f"{wall:>8.2f}{cpu:>8.2f}{row[floor][1]:>10.2f}{ref}"
        print(line)
    print("Directional at these sizes (s): " + "; ".join(
        f"{name} " + ", ".join(f"{directional_seconds(name, r['faces']):.2f}" for r in rows) for name in DIRECTIONAL))
    memory_table(rows[-1]["faces"])
    print("targets (issue 25): power optimal <= 2x Directional at 100k and 10 s at 1.6M; PolyVector <= 3 s at "
          "100k and 60 s at 1.6M; constrained power and index prescription <= Directional from 400k")


def memory_table(largest):
    print(f"\npeak memory of each method at {largest:,} faces, in a process of its own (mesh and bundle included)")
    for method in METHODS:
        out = subprocess.run([sys.executable, __file__, "--memory", method, str(largest)], capture_output=True,
                             text=True, check=True).stdout.split()
        print(f"{method:>24}: {float(out[0]):.2f} GB (mesh and bundle alone {float(out[1]):.2f} GB)")


METHODS = ["power (20 hard)", "power (optimal)", "PolyVector (20 hard)", "index prescription"]


def knight(faces):
    """(V, F) of decimated-knight split 1-to-4 until it has at least ``faces`` faces."""
    return next(subdivision_levels("decimated-knight.off", faces, np.inf))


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
