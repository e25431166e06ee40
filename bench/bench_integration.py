"""The integration fallback, batch rounding then greedy, with the integrator kept (one
set-up: cut, seam conditions, factorization, lattice) against two integrators built
afresh (one per rounding), as the remesher did before. Both give the same integers; the
table prints the seconds of each, CPU beside wall, alternating in one process, and the
load average at the start.

Usage (core environment): python bench/bench_integration.py [repeats]
"""

import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(os.path.dirname(ROOT), "shared", "data")
sys.path.insert(0, ROOT)

import core  # noqa: E402
from core.field_design import remesh_fields  # noqa: E402

CASES = [("decimated-knight.off", 1000), ("rocker-arm1250.off", 1000), ("bumpy.off", 3000), ("vase.off", 3000)]


def remesher_field(name, target):
    """The first field the remesher integrates on a shared mesh at a target face count,
    its cones split as it splits them, and the grid scale."""
    pm = core.read_mesh(os.path.join(DATA, name))
    mesh = core.TriMesh(pm.V, pm.F)
    bundle = core.FaceTangentBundle(mesh)
    spacing = np.sqrt(mesh.face_areas.sum() / target)
    field = remesh_fields(bundle, spacing, mesh.is_boundary_edge, core.sharp_edges(mesh, np.radians(40)))[0]
    split = core.split_cones(core.principal_matching(field.to_raw()), cancel_within=0.5 * spacing)
    return split, 1.0 / spacing, bool(mesh.is_boundary_edge.any())


def timed(run):
    wall, cpu = time.perf_counter(), time.process_time()
    result = run()
    return result, time.perf_counter() - wall, time.process_time() - cpu


def main(repeats=3):
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    print(f"{'mesh':24s} {'target':>6s} {'cones':>5s} | {'kept: wall / cpu s':>20s} | {'afresh: wall / cpu s':>21s} "
          f"| {'set-up cpu s':>12s} | same")
    for name, target in CASES:
        field, scale, boundary = remesher_field(name, target)
        options = dict(round_singularities=True, injective=True, boundary_isolines=boundary)

        def kept():
            integrator = core.SeamlessIntegrator(field, scale, **options)
            return [integrator.integrate(r, reround=False) for r in ("batch", "greedy")]

        def afresh():
            return [core.SeamlessIntegrator(field, scale, **options).integrate(r, reround=False)
                    for r in ("batch", "greedy")]

        times = {"kept": [], "afresh": []}
        for _ in range(repeats):
            for label, run in (("kept", kept), ("afresh", afresh)):
                results, wall, cpu = timed(run)
                times[label].append((wall, cpu))
                if label == "kept":
                    reference = results
                else:
                    same = all(np.array_equal(a.translations, b.translations) and a.flipped == b.flipped
                               for a, b in zip(reference, results))
        _, _, setup = timed(lambda: core.SeamlessIntegrator(field, scale, **options))
        k, a = np.median(times["kept"], axis=0), np.median(times["afresh"], axis=0)
        print(f"{name:24s} {target:6d} {len(field.sing_indices):5d} | {k[0]:9.2f} / {k[1]:8.2f} | "
              f"{a[0]:10.2f} / {a[1]:8.2f} | {setup:12.2f} | {same}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
