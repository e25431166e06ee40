"""Integer rounding with many cones: seamless integration, cones rounded onto grid points, of
crowded fields on the bumpy mesh refined (Loop subdivision): a power field with random
hard constraints (seed 1) has one cone per few dozen faces, the regime of scanned and
noisy inputs. Each case runs in its own process; prints CPU beside wall time, the load
average at the start, the solves and factorizations of the seam system, and the result's
folds and unrounded values.

For scale (not the same mesh): Directional's C++ with greedy rounding takes 1,355 s on its
25k-face dragon with about 800 cones (../shared/NOTES.md).

Usage (core environment; `make bench`):
    python bench/bench_rounding.py [levels:constraints ...]     (default 1:800 2:3000)
"""

import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(os.path.dirname(ROOT), "shared", "data")
sys.path.insert(0, ROOT)

CASES = ["1:800", "2:3000"]  # 9,984 faces and 212 cones; 39,936 faces and 780 cones
LIMIT = 900  # seconds of wall time a case may take


def run_one(case):
    import core
    import core.linear_solvers as linear_solvers
    from core.subdivision import loop_matrix, split_faces

    levels, constraints = map(int, case.split(":"))
    read = core.read_mesh(os.path.join(DATA, "bumpy.off"))
    mesh = core.TriMesh(read.V, read.F)
    for _ in range(levels):
        mesh = core.TriMesh(loop_matrix(mesh) @ mesh.V, split_faces(mesh))
    rng = np.random.default_rng(1)
    faces = rng.choice(mesh.n_faces, constraints, replace=False)
    field = core.power_field(core.FaceTangentBundle(mesh), 4, faces, rng.normal(size=(constraints, 3)))
    field = core.split_cones(core.principal_matching(field.to_raw()))
    mean_edge = np.linalg.norm(mesh.V[mesh.EV[:, 0]] - mesh.V[mesh.EV[:, 1]], axis=1).mean()
    factorizations = []
    factor = linear_solvers.ConstrainedSolver._factor
    linear_solvers.ConstrainedSolver._factor = lambda self, *a: (factorizations.append(1), factor(self, *a))[1]
    wall, cpu = time.perf_counter(), time.process_time()
    result = core.SeamlessIntegrator(field, 1 / (3 * mean_edge), round_singularities=True).integrate(
        "batch", reround=False)
    return dict(case=case, faces=mesh.n_faces, cones=len(field.sing_indices), wall=time.perf_counter() - wall,
                cpu=time.process_time() - cpu, solves=result.solves, factorizations=len(factorizations),
                flipped=result.flipped, unrounded=result.unrounded_singularities,
                peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)


def main(cases):
    print(f"\nRounding crowded fields (batch, cones on grid points; load average at the start "
          f"{os.getloadavg()[0]:.2f})")
    print(f"{'levels:constraints':<20}{'faces':>8}{'cones':>7}{'wall s':>9}{'CPU s':>9}{'solves':>8}{'factor.':>8}"
          f"{'folded':>8}{'unrounded':>10}{'peak MB':>9}")
    for case in cases:
        try:
            proc = subprocess.run([sys.executable, __file__, "--one", case], capture_output=True, text=True,
                                  timeout=LIMIT)
        except subprocess.TimeoutExpired:
            print(f"{case:<20}did not finish in {LIMIT} s (wall)", flush=True)
            continue
        line = [l for l in proc.stdout.splitlines() if l.startswith("{")]
        if not line:
            print(f"{case:<20}failed: {proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else '?'}")
            continue
        r = json.loads(line[-1])
        print(f"{r['case']:<20}{r['faces']:>8}{r['cones']:>7}{r['wall']:>9.1f}{r['cpu']:>9.1f}{r['solves']:>8}"
              f"{r['factorizations']:>8}{r['flipped']:>8}{r['unrounded']:>10}{r['peak_mb']:>9.0f}", flush=True)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--one":
        print(json.dumps(run_one(sys.argv[2])))
    else:
        main(sys.argv[1:] or CASES)
