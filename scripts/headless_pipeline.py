"""Run the Directional pipeline headless, on a chosen object or on Blender's Suzanne.

Inside Blender (the extension installed and enabled):

    blender -b scene.blend --python scripts/headless_pipeline.py -- --object Suzanne --output out/

With Blender as a Python module (``pip install bpy``), the script installs the built
extension zip into a throwaway Blender user folder first:

    python scripts/headless_pipeline.py -- --install dist/directional_fields-0.1.0-py311-linux_x64.zip

Steps: design a field (aligned to sharp edges and boundaries), mark its
singularities, draw glyphs, trace streamlines, colour by singularity index, integrate a
seamless UV layer, make a quad mesh, render preview images (Cycles, CPU: the field,
a checker texture through the seamless UVs, the quad mesh), save a .blend of the scene
as the previews show it, and print a summary with the time of every stage and the quad
mesh's quality.
Options: --subdivisions for Suzanne, --N, --samples, --resolution, --no-render.
"""

import argparse
import os

import numpy as np
import sys
import tempfile
import time


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    parser = argparse.ArgumentParser(description="Directional Fields pipeline, headless")
    parser.add_argument("--install", help="extension zip to install first (for the bpy module)")
    parser.add_argument("--blend", help=".blend file to open (default: the current file)")
    parser.add_argument("--object", help="mesh object to process (default: add Suzanne)")
    parser.add_argument("--subdivisions", type=int, default=2, help="subdivision levels of Suzanne")
    parser.add_argument("--N", type=int, default=4, help="directions per face")
    parser.add_argument("--quads", type=int, default=2000, help="target faces of the quad mesh")
    parser.add_argument("--output", default="out/pipeline", help="folder for the .blend and images")
    parser.add_argument("--samples", type=int, default=16, help="Cycles samples of the previews")
    parser.add_argument("--resolution", type=int, nargs=2, default=(800, 600))
    parser.add_argument("--no-render", action="store_true", help="skip the preview images")
    return parser.parse_args(argv)


args = parse_args()
if args.install:
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="directional-user-"))

import bpy  # noqa: E402

MODULE = "bl_ext.user_default.directional_fields"


def operator(name, ob, **kwargs):
    with bpy.context.temp_override(active_object=ob, object=ob, selected_objects=[ob],
                                   selected_editable_objects=[ob]):
        return getattr(bpy.ops.directional, name)(**kwargs)


def suzanne(levels):
    bpy.ops.mesh.primitive_monkey_add()
    ob = bpy.context.active_object
    if levels:
        mod = ob.modifiers.new("Subdivision", 'SUBSURF')
        mod.levels = levels
        with bpy.context.temp_override(active_object=ob, object=ob):
            bpy.ops.object.modifier_apply(modifier=mod.name)
    with bpy.context.temp_override(active_object=ob, object=ob, selected_editable_objects=[ob]):
        bpy.ops.object.shade_smooth()
    return ob


def attribute_material(name, attribute, glow=0.0):
    """A material showing a colour attribute (glyphs, markers), glowing in it by ``glow``."""
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = attribute
    shader = nodes.new("ShaderNodeBsdfPrincipled")
    out = nodes.new("ShaderNodeOutputMaterial")
    links.new(attr.outputs["Color"], shader.inputs["Base Color"])
    if glow:
        emission = "Emission Color" if "Emission Color" in shader.inputs else "Emission"
        links.new(attr.outputs["Color"], shader.inputs[emission])
        shader.inputs["Emission Strength"].default_value = glow
    links.new(shader.outputs[0], out.inputs["Surface"])
    return mat


def plain_material(name, rgb):
    """A matte material of one colour."""
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = tuple(rgb) + (1.0,)
    bsdf.inputs["Roughness"].default_value = 0.8
    return mat


def checker_material(name, uv_layer):
    """A material tiling a checker texture through a UV layer: seams show as breaks."""
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    uv = nodes.new("ShaderNodeUVMap")
    uv.uv_map = uv_layer
    checker = nodes.new("ShaderNodeTexChecker")
    checker.inputs["Scale"].default_value = 2.0
    checker.inputs["Color1"].default_value = (0.9, 0.9, 0.9, 1)
    checker.inputs["Color2"].default_value = (0.15, 0.25, 0.6, 1)
    shader = nodes.new("ShaderNodeBsdfPrincipled")
    out = nodes.new("ShaderNodeOutputMaterial")
    links.new(uv.outputs["UV"], checker.inputs["Vector"])
    links.new(checker.outputs["Color"], shader.inputs["Base Color"])
    links.new(shader.outputs[0], out.inputs["Surface"])
    return mat


def frame_camera(ob, resolution):
    import mathutils

    scene = bpy.context.scene
    cam_data = bpy.data.cameras.new("Preview Camera")
    cam = bpy.data.objects.new("Preview Camera", cam_data)
    scene.collection.objects.link(cam)
    corners = [ob.matrix_world @ mathutils.Vector(c) for c in ob.bound_box]
    center = sum(corners, mathutils.Vector()) / 8
    radius = max((c - center).length for c in corners)
    direction = mathutils.Vector((0.0, -1.0, 0.35)).normalized()
    cam.location = center + direction * radius * 3.2
    cam.rotation_euler = (center - cam.location).to_track_quat('-Z', 'Y').to_euler()
    scene.camera = cam
    sun = bpy.data.objects.new("Preview Light", bpy.data.lights.new("Preview Light", 'SUN'))
    sun.rotation_euler = (0.7, 0.2, 0.5)
    scene.collection.objects.link(sun)
    world = scene.world or bpy.data.worlds.new("World")
    scene.world = world
    world.color = (0.6, 0.6, 0.65)
    scene.render.resolution_x, scene.render.resolution_y = resolution


def render(path, samples):
    """Render the scene to a PNG with Cycles on the CPU, its per-sample log kept off the
    terminal."""
    scene = bpy.context.scene
    scene.render.engine = 'CYCLES'
    scene.cycles.device = 'CPU'
    scene.cycles.samples = samples
    scene.render.image_settings.file_format = 'PNG'
    scene.render.filepath = path
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as quiet:
        os.dup2(quiet.fileno(), 1)
        try:
            bpy.ops.render.render(write_still=True)
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def main():
    stages = []
    clock = [time.perf_counter()]

    def stage(name):
        now = time.perf_counter()
        stages.append((name, now - clock[0]))
        clock[0] = now

    if args.install:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.extensions.package_install_files(filepath=os.path.abspath(args.install), repo="user_default",
                                                 enable_on_install=True)
        stage("install the extension")
    if args.blend:
        bpy.ops.wm.open_mainfile(filepath=args.blend)
    if MODULE not in sys.modules and not hasattr(bpy.ops.directional, "design_field"):
        sys.exit("The Directional Fields extension is not enabled (use --install ZIP with the bpy module).")
    ob = bpy.data.objects[args.object] if args.object else suzanne(args.subdivisions)
    if ob.type != 'MESH':
        sys.exit(f"{ob.name} is not a mesh.")
    stage("prepare the mesh")

    operator("design_field", ob, N=args.N, align_by_angle=True)
    stage("design the field")
    operator("show_singularities", ob, as_point_cloud=True)
    stage("singularities")
    operator("show_glyphs", ob, sparsity=max(1.0, len(ob.data.polygons) / 1500))
    stage("glyphs")
    operator("trace_streamlines", ob, seeds=300)
    stage("streamlines")
    operator("show_scalar", ob, quantity='INDEX')
    stage("singularity colours")
    operator("parameterize", ob, spacing=2.5)
    stage("seamless UV layer")
    operator("quad_remesh", ob, target_faces=args.quads, use_modifiers=False)
    stage("quad remesh")

    os.makedirs(args.output, exist_ok=True)
    # the scene as the previews show it, saved with it: the glyphs glowing in their
    # directions' colours and the singularity markers in theirs over a dark surface, the
    # seamless UV layer the active one
    results = {o.get("directional_kind"): o for o in bpy.data.objects if o.get("directional_source") == ob}
    results["glyphs"].data.materials.append(attribute_material("Directional Glyphs", "Color", glow=1.5))
    if results.get("singularities") is not None:
        results["singularities"].data.materials.append(attribute_material("Directional Markers", "Color", glow=1.0))
    ob.data.materials.clear()
    ob.data.materials.append(plain_material("Directional Surface", (0.12, 0.12, 0.14)))
    seamless = ob.data.uv_layers.get("Directional Seamless")
    if seamless is not None:
        ob.data.uv_layers.active = seamless
        seamless.active_render = True
    frame_camera(ob, args.resolution)

    images = []
    if not args.no_render:
        results["quad_remesh"].hide_render = True
        if results.get("streamlines") is not None:
            results["streamlines"].hide_render = True  # over the glyphs they hide both
        path = os.path.abspath(os.path.join(args.output, "preview_field.png"))
        render(path, args.samples)
        images.append(path)
        # the seamless UV layout, with the field objects hidden
        for result in results.values():
            result.hide_render = True
        ob.data.materials.clear()
        ob.data.materials.append(checker_material("Directional Checker", "Directional Seamless"))
        path = os.path.abspath(os.path.join(args.output, "preview_uv.png"))
        render(path, args.samples)
        images.append(path)
        # the quad mesh alone, with its wireframe
        quads = results["quad_remesh"]
        quads.hide_render = False
        ob.hide_render = True
        for name, rgb in (("Directional Quad Faces", (0.85, 0.85, 0.82, 1)), ("Directional Quad Wire", (0.05, 0.05, 0.1, 1))):
            mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
            mat.use_nodes = True
            mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = rgb
            quads.data.materials.append(mat)
        wire = quads.modifiers.new("Wireframe", 'WIREFRAME')
        wire.thickness = 0.006
        wire.use_replace = False
        wire.material_offset = 1
        path = os.path.abspath(os.path.join(args.output, "preview_quads.png"))
        render(path, args.samples)
        images.append(path)
        quads.modifiers.remove(wire)
        ob.hide_render = False
        for kind in ("glyphs", "singularities"):
            if results.get(kind) is not None:
                results[kind].hide_render = False
        ob.data.materials.clear()
        ob.data.materials.append(bpy.data.materials["Directional Surface"])
        stage("render the previews")
    blend = os.path.abspath(os.path.join(args.output, "directional_pipeline.blend"))
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    stage("save the .blend")

    me = ob.data
    markers = [o for o in bpy.data.objects if o.get("directional_source") == ob
               and o.get("directional_kind") == "singularities"]
    n_sing = len(markers[0].data.attributes["index"].data) if markers else 0
    print(f"\nDirectional pipeline on {ob.name}: {len(me.vertices)} vertices, {len(me.polygons)} polygons")
    print(f"  field: N = {me['directional_field']['N']}, {n_sing} singularities")
    quads = [o for o in bpy.data.objects if o.get("directional_source") == ob
             and o.get("directional_kind") == "quad_remesh"]
    if quads:
        core = sys.modules[MODULE + ".core"]
        qme = quads[0].data
        V = np.array([v.co[:] for v in qme.vertices])
        faces = [np.array(p.vertices[:]) for p in qme.polygons]
        me.calc_loop_triangles()
        reference = core.TriMesh(np.array([v.co[:] for v in me.vertices]),
                                 np.array([t.vertices[:] for t in me.loop_triangles]))
        q = core.mesh_quality(V, faces, reference, samples=100_000)
        print(f"  quad mesh: {q.n_faces} faces, {100 * q.quad_fraction:.1f}% quads, {q.irregular_vertices} irregular "
              f"vertices, corner angles {q.mean_angle_deviation:.1f} deg off 90, min scaled Jacobian "
              f"{q.min_scaled_jacobian:.2f}, Hausdorff {100 * q.hausdorff_symmetric:.2f}% of the diagonal, "
              f"{q.flipped_faces} flipped, manifold {q.manifold}, genus {q.genus}")
    for name, seconds in stages:
        print(f"  {name:<28}{seconds:8.2f} s")
    print(f"  saved {blend}")
    for path in images:
        print(f"  rendered {path}")
    if MODULE in sys.modules:
        bpy.ops.preferences.addon_disable(module=MODULE)


main()
