"""Quad remeshers side by side, same target face count, same run: this project's
quad_remesh (as it comes, and with Even Out Cones: relax_field), Blender's QuadriFlow
(bpy.ops.object.quadriflow_remesh) and Instant Meshes (pyinstantmeshes, pure-quad mode). Every (mesh, method) runs in its own
process so that its peak memory is its own. Prints one table per mesh.

Usage (in an environment with bpy, scipy and pyinstantmeshes; `make bench-remesh`):
    python bench/bench_remesh.py [target_faces [mesh ...]]
    python bench/bench_remesh.py dense     # the dense inputs at 5,000 quads
    python bench/bench_remesh.py mirror    # Suzanne at 3,000 quads, with and without symmetry X

A mesh is a Blender primitive (suzanne-L: Suzanne with L levels of subdivision surface),
a file of ../shared/data, or such a file with every triangle split in 4 L times
("rocker-arm1250.off*4": the same surface, features kept).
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

MESHES = ["suzanne-2", "suzanne-3", "uv-sphere", "torus", "open-cylinder",
          "bumpy.off", "decimated-knight.off", "rocker-arm1250.off", "spherers.obj", "torus.obj"]
DENSE = ["suzanne-4", "suzanne-5", "rocker-arm1250.off*4"]  # 252k, 1.0M and 320k triangles
METHODS = ["directional", "directional-even", "quadriflow", "instant-meshes"]
MIRRORED = ["suzanne-1", "suzanne-2", "suzanne-3"]
MIRROR_METHODS = ["directional", "directional-mirror", "quadriflow", "quadriflow-mirror"]  # symmetry X


def blender_mesh(name):
    """(V, F triangles) of a benchmark mesh, made in Blender or read from shared data."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    if name.split("*")[0].endswith((".off", ".obj")):
        import core
        from core.subdivision import loop_matrix, split_faces

        file, levels = (name.split("*") + ["0"])[:2]
        pm = core.read_mesh(os.path.join(DATA, file))
        V, F = pm.V, pm.F
        for _ in range(int(levels)):
            m = core.TriMesh(V, F)
            V, F = loop_matrix(m, smooth=False) @ m.V, split_faces(m)
        mesh = bpy.data.meshes.new(name)
        mesh.vertices.add(len(V))
        mesh.vertices.foreach_set("co", np.asarray(V, np.float32).ravel())
        mesh.loops.add(F.size)
        mesh.loops.foreach_set("vertex_index", np.asarray(F, np.int32).ravel())
        mesh.polygons.add(len(F))
        mesh.polygons.foreach_set("loop_start", np.arange(0, F.size, 3, dtype=np.int32))
        mesh.update(calc_edges=True)
        ob = bpy.data.objects.new(name, mesh)
        bpy.context.scene.collection.objects.link(ob)
    else:
        if name.startswith("suzanne"):
            bpy.ops.mesh.primitive_monkey_add()
        elif name == "uv-sphere":
            bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32)
        elif name == "torus":
            bpy.ops.mesh.primitive_torus_add(major_segments=64, minor_segments=24)
        else:
            bpy.ops.mesh.primitive_cylinder_add(vertices=64, depth=3, end_fill_type='NOTHING')
        ob = bpy.context.active_object
        levels = int(name.split("-")[1]) if name.startswith("suzanne") else (2 if name == "open-cylinder" else 0)
        if levels:
            mod = ob.modifiers.new("sub", 'SUBSURF')
            mod.levels = levels
            if name == "open-cylinder":
                mod.subdivision_type = 'SIMPLE'
            with bpy.context.temp_override(active_object=ob, object=ob):
                bpy.ops.object.modifier_apply(modifier=mod.name)
    bpy.context.view_layer.objects.active = ob
    ob.select_set(True)
    if any(len(p.vertices) != 3 for p in ob.data.polygons):
        bpy.ops.object.mode_set(mode='EDIT')
        bpy.ops.mesh.select_all(action='SELECT')
        bpy.ops.mesh.quads_convert_to_tris()
        bpy.ops.object.mode_set(mode='OBJECT')
    me = ob.data
    V = np.empty(3 * len(me.vertices), np.float32)
    me.vertices.foreach_get("co", V)
    F = np.empty(3 * len(me.polygons), np.int32)
    me.polygons.foreach_get("vertices", F)
    V, F = V.reshape(-1, 3).astype(np.float64), F.reshape(-1, 3).astype(np.int64)
    # The triangles come in the order their source gives (the file's, or Blender's). Blender
    # hands the UV sphere's back in an order that differs from run to run: QuadriFlow's and
    # Instant Meshes' results vary with it; ours does not depend on the order.
    return ob, V, F


def run_one(mesh_name, method, target):
    import core

    ob, V, F = blender_mesh(mesh_name)
    reference = core.TriMesh(V, F)
    t, cpu = time.perf_counter(), time.process_time()
    if method.startswith("directional"):
        symmetry = ([0, 0, 0], [1, 0, 0]) if method.endswith("-mirror") else None
        result = core.quad_remesh(reference, target, relax_field=method == "directional-even", symmetry=symmetry)
        out_V, out_F, note = result.V, result.faces, result.message
    elif method.startswith("quadriflow"):
        import bpy

        mirrored = method.endswith("-mirror")
        ob.data.use_mirror_x = mirrored
        with bpy.context.temp_override(active_object=ob, object=ob, selected_objects=[ob],
                                       selected_editable_objects=[ob]):
            status = bpy.ops.object.quadriflow_remesh(mode='FACES', target_faces=target, seed=0,
                                                      use_mesh_symmetry=mirrored)
        me = ob.data
        out_V = np.array([v.co[:] for v in me.vertices])
        out_F = [np.array(p.vertices[:]) for p in me.polygons]
        note = "" if status == {'FINISHED'} and len(out_F) != len(F) else "QuadriFlow did not run"
    else:
        import pyinstantmeshes

        # pure-quad mode subdivides every face once, so it is asked for a quarter of the target;
        # the binding hands quads back as consecutive triangle pairs (a0 a1 a2), (d a0 a2)
        out_V, tris = pyinstantmeshes.remesh(V.astype(np.float32), F.astype(np.int32),
                                             target_face_count=max(1, target // 4), pure_quad=True,
                                             deterministic=True)
        out_V = out_V.astype(np.float64)
        tris = np.asarray(tris)
        a, b = tris[0::2], tris[1::2]
        if len(tris) % 2 == 0 and np.all((b[:, 1] == a[:, 0]) & (b[:, 2] == a[:, 2])):
            out_F = [np.array([x[0], x[1], x[2], y[0]]) for x, y in zip(a, b)]
        else:
            out_F = [np.asarray(f) for f in tris]
        note = ""
    seconds, cpu = time.perf_counter() - t, time.process_time() - cpu
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    q = core.mesh_quality(out_V, out_F, reference, samples=100_000)
    from scipy.spatial import cKDTree

    # how far each vertex's mirror image across x = 0 is from the nearest vertex
    mirror = cKDTree(out_V).query(out_V * [-1, 1, 1])[0] / reference.bounding_box_diagonal
    return dict(mirror95=float(np.percentile(mirror, 95)), mirror_max=float(mirror.max()),mesh=mesh_name, method=method, seconds=seconds, cpu=cpu, peak_mb=peak, triangles=len(F), note=note,
                reference_chi=reference.euler_characteristic, reference_genus=reference.genus,
                reference_loops=len(reference.boundary_loops), **q.__dict__)


def main(target, meshes=MESHES, methods=METHODS):
    print(f"\nQuad remeshers at {target} target faces (Hausdorff in % of the bounding-box diagonal; "
          "peak memory of the whole process, Blender included; wall and CPU seconds; "
          f"load average at the start {os.getloadavg()[0]:.2f})")
    print("irreg: vertices with other than 4 quads around them inside, other than their boundary angle in right "
          "angles on the boundary (2 on a straight stretch, 1 at a corner); H1: to the input, H2: both ways, quads as "
          "bilinear patches; Hflat: both ways with every polygon flat (triangles from its first corner); flip: "
          "normals against the input's; Jflip: quads with a negative scaled Jacobian; manif: judged on the polygons; "
          "mirX95%: 95th percentile distance from a vertex's mirror image across x = 0 to the nearest vertex "
          "(on inputs symmetric about it)")
    for mesh_name in meshes:
        rows = []
        for method in methods:
            proc = subprocess.run([sys.executable, __file__, "--one", mesh_name, method, str(target)],
                                  capture_output=True, text=True)
            line = [l for l in proc.stdout.splitlines() if l.startswith("{")]
            rows.append(json.loads(line[-1]) if line else dict(method=method, error=proc.stderr[-300:]))
        tri = next((r["triangles"] for r in rows if "triangles" in r), "?")
        shape = next((f"chi {r['reference_chi']}, genus {r['reference_genus']}, {r['reference_loops']} boundary loops"
                      for r in rows if "reference_chi" in r), "?")
        print(f"\n{mesh_name} ({tri} triangles, {shape})")
        print(f"{'method':<16}{'wall s':>8}{'CPU s':>8}{'peak MB':>9}{'faces':>9}{'quads%':>8}{'irreg':>7}{'angle°':>8}"
              f"{'minJ':>7}{'meanJ':>7}{'H1%':>7}{'H2%':>7}{'Hflat%':>8}{'flip':>6}{'Jflip':>6}{'manif':>6}{'chi':>5}"
              f"{'genus':>6}{'loops':>6}{'mirX95%':>9}")
        for r in rows:
            if "error" in r:
                print(f"{r['method']:<16}failed: {r['error'].strip().splitlines()[-1] if r['error'].strip() else '?'}")
                continue
            print(f"{r['method']:<16}{r['seconds']:>8.2f}{r['cpu']:>8.2f}{r['peak_mb']:>9.0f}{r['n_faces']:>9}"
                  f"{100 * r['quad_fraction']:>8.1f}{r['irregular_vertices']:>7}{r['mean_angle_deviation']:>8.2f}"
                  f"{r['min_scaled_jacobian']:>7.2f}{r['mean_scaled_jacobian']:>7.3f}"
                  f"{100 * r['hausdorff_to_reference']:>7.2f}{100 * r['hausdorff_symmetric']:>7.2f}"
                  f"{100 * r['hausdorff_flat']:>8.2f}{r['flipped_faces']:>6}{r['jacobian_flips']:>6}"
                  f"{str(r['manifold'])[0]:>6}{r['euler_characteristic']:>5}{r['genus']:>6}{r['boundary_loops']:>6}"
                  f"{100 * r['mirror95']:>9.4f}"
                  + (f"   {r['note']}" if r['note'] else ""))


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--one":
        print(json.dumps(run_one(sys.argv[2], sys.argv[3], int(sys.argv[4]))))
    elif sys.argv[1:2] == ["dense"]:
        main(5000, DENSE)
    elif sys.argv[1:2] == ["mirror"]:
        main(3000, MIRRORED, MIRROR_METHODS)
    else:
        main(int(sys.argv[1]) if len(sys.argv) > 1 else 3000, sys.argv[2:] or MESHES)
