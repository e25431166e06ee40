"""Checksums of the remesher's and the seamless integration's results, for restructuring
that must not change them: run before a change with ``--write FILE`` and after it with
``--check FILE``; the check lists every case whose result moved and exits 1 if any did.

The cases: ``quad_remesh`` on the shared meshes at 1,000 and 3,000 faces (the knight also
with Even Out Cones), and a sweep of ``seamless_integration`` (the remesher's own field on
each mesh: designed, its cones split, at grid spacings of 2, 4 and 8 mean edge lengths,
with and without the cones rounded, batch and greedy), recording the integers, the folds
left and the solves. Times are printed beside each case (wall and CPU seconds).

Usage (core environment): python bench/checksums.py --write before.json | --check before.json
"""

import argparse
import hashlib
import json
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(os.path.dirname(ROOT), "shared", "data")
sys.path.insert(0, ROOT)

import core  # noqa: E402

REMESH = [("bumpy.off", 1000), ("bumpy.off", 3000), ("decimated-knight.off", 1000),
          ("decimated-knight.off", 3000), ("rocker-arm1250.off", 1000), ("rocker-arm1250.off", 3000),
          ("torus.obj", 1000), ("spherers.obj", 3000), ("vase.off", 1000), ("vase.off", 3000)]
RELAXED = [("decimated-knight.off", 1000)]
SWEEP = ["bumpy.off", "torus.obj", "decimated-knight.off", "rocker-arm1250.off", "vase.off"]


def digest(*arrays):
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def mesh(name):
    pm = core.read_mesh(os.path.join(DATA, name))
    return core.TriMesh(pm.V, pm.F)


def remesh_cases():
    cases = [(n, t, False) for n, t in REMESH] + [(n, t, True) for n, t in RELAXED]
    for name, target, relaxed in cases:
        def run(name=name, target=target, relaxed=relaxed):
            result = core.quad_remesh(mesh(name), target, relax_field=relaxed)
            faces = np.concatenate(result.faces) if result.faces else np.zeros(0, np.int64)
            return dict(V=digest(result.V), faces=digest(faces), n_faces=len(result.faces),
                        pure=result.pure_quad, message=result.message)

        yield f"quad_remesh {name} {target}" + (" relaxed" if relaxed else ""), run


def sweep_cases():
    for name in SWEEP:
        m = mesh(name)
        bundle = core.FaceTangentBundle(m)
        exact = m.is_boundary_edge | core.sharp_edges(m, np.radians(40))
        if exact.any():
            faces, directions = core.edge_constraints(m, exact)
            field = core.power_field(bundle, 4, faces, directions)
        else:
            field = core.power_field(bundle, 4)
        edge = float(np.linalg.norm(m.V[m.EV[:, 1]] - m.V[m.EV[:, 0]], axis=1).mean())
        for spacing in (2, 4, 8):
            matched = core.split_cones(core.principal_matching(field.to_raw()), cancel_within=0.5 * spacing * edge)
            for round_singularities in (False, True):
                for rounding in ("batch", "greedy"):
                    if rounding == "greedy" and spacing != 4:
                        continue

                    def run(matched=matched, spacing=spacing, round_singularities=round_singularities,
                            rounding=rounding, m=m, edge=edge):
                        try:
                            r = core.seamless_integration(matched, scale=1 / (spacing * edge),
                                                          round_singularities=round_singularities, rounding=rounding,
                                                          injective=True, boundary_isolines=m.is_boundary_edge.any())
                        except Exception as error:  # raw scipy errors too: they must not change either
                            return dict(error=f"{type(error).__name__}: {error}")
                        return dict(translations=digest(np.rint(r.translations)), functions=digest(r.functions),
                                    flipped=r.flipped, unrounded=r.unrounded_singularities,
                                    unrounded_boundary=r.unrounded_boundary, solves=r.solves)

                    yield f"seamless {name} spacing {spacing} cones {round_singularities} {rounding}", run


def main():
    parser = argparse.ArgumentParser()
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write")
    group.add_argument("--check")
    parser.add_argument("--only", default="", help="run only the cases whose name contains this")
    args = parser.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    found = {}
    total_wall = total_cpu = 0.0
    for cases in (remesh_cases, sweep_cases):
        for key, run in cases():
            if args.only not in key:
                continue
            wall, cpu = time.perf_counter(), time.process_time()
            found[key] = run()
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            total_wall, total_cpu = total_wall + wall, total_cpu + cpu
            print(f"{key:60s} wall {wall:6.2f} s  cpu {cpu:6.2f} s  {found[key]}", flush=True)
    print(f"total: wall {total_wall:.1f} s, cpu {total_cpu:.1f} s")
    if args.write:
        with open(args.write, "w") as f:
            json.dump(found, f, indent=1, sort_keys=True)
        return 0
    with open(args.check) as f:
        before = json.load(f)
    moved = [k for k in found if before.get(k) != found[k]]  # only the cases run
    for k in moved:
        print(f"MOVED {k}:\n  before {before.get(k)}\n  after  {found[k]}")
    print(f"{len(found) - len(moved)} of {len(found)} cases unchanged")
    return 1 if moved else 0


if __name__ == "__main__":
    sys.exit(main())
