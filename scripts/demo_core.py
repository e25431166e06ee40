"""Core demo (the main job until the Blender layer lands).

Reads a shared mesh and its 4-field, matches it, prints the singularities, combs the
field, cuts the mesh to a disc, traces streamlines, and writes the results under
out/demo/: the singularities (.sings, Directional's format), the cut mesh (.obj),
glyph arrows (.obj) and streamlines (.obj polylines).

Usage: python scripts/demo_core.py [mesh.off|obj field.rawfield]
"""

import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
import core  # noqa: E402

DATA = os.path.join(os.path.dirname(ROOT), "shared", "data")


def main(mesh_path, field_path, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    stamps = []
    t = time.perf_counter()

    def stage(name):
        nonlocal t
        now = time.perf_counter()
        stamps.append((name, now - t))
        t = now

    polygons = core.read_mesh(mesh_path)
    mesh = core.TriMesh(polygons.V, polygons.F)
    N, vectors = core.read_raw_field(field_path)
    stage("read mesh and field")
    bundle = core.FaceTangentBundle(mesh)
    field = core.principal_matching(core.CartesianField.from_extrinsic(bundle, vectors))
    stage("tangent bundle + principal matching")
    combed, seams = core.combing(field)
    cut = core.cut_mesh_with_field_singularities(field)
    stage("combing + cut to a disc")
    lines = core.trace_streamlines(field)
    V, F, _, _ = core.glyph_mesh(field, sparsity=3)
    stage("streamlines + glyphs")

    base = os.path.splitext(os.path.basename(mesh_path))[0]
    core.write_singularities(os.path.join(out_dir, base + ".sings"), N, field.sing_local_cycles, field.sing_indices)
    core.write_mesh(os.path.join(out_dir, base + "-cut.obj"), cut.V, cut.F)
    core.write_mesh(os.path.join(out_dir, base + "-glyphs.obj"), V, F)
    with open(os.path.join(out_dir, base + "-streamlines.obj"), "w") as f:
        f.write("".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in lines.points))
        for a, b in zip(lines.offsets[:-1], lines.offsets[1:]):
            if b - a > 1:
                f.write("l " + " ".join(str(i + 1) for i in range(a, b)) + "\n")
    stage("write results")

    cut_mesh = core.TriMesh(cut.V, cut.F)
    print(f"mesh      {mesh_path}: {mesh.n_vertices} vertices, {mesh.n_faces} faces, "
          f"chi = {mesh.euler_characteristic}, genus {mesh.genus}, {len(mesh.boundary_loops)} boundary loop(s)")
    print(f"field     {field_path}: N = {N}")
    print(f"singularities ({len(field.sing_indices)}):")
    for v, k in zip(field.sing_local_cycles, field.sing_indices):
        print(f"  vertex {v:6d}  index {k:+d}/{N}")
    print(f"  sum of indices {field.sing_indices.sum()} + boundary {field.boundary_indices.sum()} "
          f"= {field.sing_indices.sum() + field.boundary_indices.sum()} = N chi = {N * mesh.euler_characteristic}")
    print(f"combing   {seams.sum()} seam edges; cut mesh chi = {cut_mesh.euler_characteristic} (a disc)")
    print(f"streamlines {lines.n_lines} lines, {len(lines.points)} points; glyphs {len(F)} triangles")
    print("times:")
    for name, sec in stamps:
        print(f"  {name:<38}{sec * 1000:8.1f} ms")
    print(f"written to {out_dir}/")


if __name__ == "__main__":
    if len(sys.argv) == 3:
        main(sys.argv[1], sys.argv[2], os.path.join(ROOT, "out", "demo"))
    else:
        main(os.path.join(DATA, "bumpy.off"), os.path.join(DATA, "bumpy.rawfield"), os.path.join(ROOT, "out", "demo"))
