"""Operators: design a field, show what it is made of, read and write Directional's files.

Every operator reads the active mesh into the core's arrays, calls the core, and
writes new data (result objects, attributes, colour layers); errors from the core or
from the mesh become an error report and the operator cancels with nothing created.
"""

import os
import time
import traceback
from types import SimpleNamespace

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from . import edit_tool, jobs, mesh_data, results
from .properties import DESIGN_METHODS, DESIGN_PROPERTIES, REMESH_PROPERTIES


def _core():
    from .. import core  # heavy (scipy): imported when an operator runs

    return core


def report_failure(operator, error, core):
    """Report an error in one line and cancel: the core's and the mesh reader's own
    messages as they are; anything else as a fault of this add-on, its traceback in the
    system console."""
    if isinstance(error, (core.DirectionalError, mesh_data.BlenderMeshError)):
        operator.report({'ERROR'}, str(error))
    else:
        traceback.print_exception(error)
        first_line = str(error).splitlines()[0] if str(error) else "no message"
        operator.report({'ERROR'}, f"{operator.bl_label} failed unexpectedly ({type(error).__name__}: {first_line}); "
                                   "the details are in the system console. Please report this.")
    return {'CANCELLED'}


class _MeshOperator:
    """Shared poll and error handling for operators on the active mesh object."""

    needs_field = False

    @classmethod
    def poll(cls, context):
        ob = context.active_object
        if ob is None or ob.type != 'MESH':
            cls.poll_message_set("The active object must be a mesh")
            return False
        if cls.needs_field and not mesh_data.has_field(ob.data):
            cls.poll_message_set("Design or import a field first (Directional > Field)")
            return False
        return True

    def execute(self, context):
        core = _core()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            with mesh_data.object_mode(context.active_object):
                return self.run(context, core)
        except Exception as error:
            return report_failure(self, error, core)
        finally:
            wm.progress_end()

    def source_field(self, context, core):
        """TriMesh, face bundle, stored field (CartesianField) and triangle -> polygon map
        of the active object."""
        ob = context.active_object
        V, F, poly = mesh_data.read_mesh(ob)
        mesh = mesh_data.core_mesh(core, V, F, poly)
        bundle = core.FaceTangentBundle(mesh)
        groups = core.polygon_groups(bundle, poly)
        per_polygon, _ = mesh_data.load_field(ob.data)
        raw = groups.expand(bundle.to_intrinsic(groups.reference, per_polygon))
        return mesh, bundle, core.CartesianField.from_raw(bundle, raw), poly


# viewport navigation stays possible while a long operator computes
_NAVIGATION = {'MIDDLEMOUSE', 'WHEELUPMOUSE', 'WHEELDOWNMOUSE', 'TRACKPADPAN', 'TRACKPADZOOM', 'MOUSEMOVE',
               'INBETWEEN_MOUSEMOVE', 'NDOF_MOTION'}


class _LongOperator(_MeshOperator):
    """An operator whose computation can take long.

    Subclasses implement ``prepare(context, core) -> (work, finish)``: ``prepare`` reads
    everything it needs from Blender, ``work(progress)`` computes from those arrays only
    (no Blender data), and ``finish(context, output)`` writes the results and returns the
    operator's result set. Run from a script or in background mode, the three run in a
    row; run interactively, ``work`` runs on a worker thread while a modal handler shows
    progress in the status bar and Esc cancels, leaving everything as it was.
    """

    def run(self, context, core):
        work, finish = self.prepare(context, core)
        wm = context.window_manager
        return finish(context, work(lambda fraction, text="": wm.progress_update(int(100 * fraction))))

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        core = _core()
        try:
            with mesh_data.object_mode(context.active_object):
                work, self._finish = self.prepare(context, core)
        except Exception as error:
            return report_failure(self, error, core)
        self._source = context.active_object
        self._job = jobs.Job(work).start()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        if event.type == 'ESC':
            self._job.cancel()
            self._stop(context)
            self.report({'WARNING'}, f"{self.bl_label} cancelled: nothing was changed.")
            return {'CANCELLED'}
        if event.type != 'TIMER':
            return {'PASS_THROUGH'} if event.type in _NAVIGATION else {'RUNNING_MODAL'}
        job = self._job
        context.window_manager.progress_update(int(100 * job.fraction))
        if context.workspace is not None:
            context.workspace.status_text_set(f"{self.bl_label}: {job.text or 'working'} "
                                              f"({100 * job.fraction:.0f}%), Esc to cancel")
        if not job.done:
            return {'RUNNING_MODAL'}
        self._stop(context)
        core = _core()
        if job.error is not None:
            return report_failure(self, job.error, core)
        try:
            with context.temp_override(active_object=self._source, object=self._source):
                with mesh_data.object_mode(self._source):
                    return self._finish(context, job.result)
        except Exception as error:
            return report_failure(self, error, core)

    def _stop(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        if context.workspace is not None:
            context.workspace.status_text_set(None)


def _mean_edge_length(mesh):
    return float(np.linalg.norm(mesh.V[mesh.EV[:, 1]] - mesh.V[mesh.EV[:, 0]], axis=1).mean())


# --------------------------------------------------------------------- design
def guide_strokes(context, source, guide_object):
    """Polylines of guide strokes, in the source object's local coordinates: the points of
    every stroke of a grease-pencil object (v3, all layers, current frame) or, without
    one, of the scene's annotations. Returns a list of (m, 3) float arrays."""
    to_local = np.array(source.matrix_world.inverted(), dtype=np.float64)
    strokes = []
    if guide_object:
        ob = bpy.data.objects.get(guide_object)
        if ob is None or ob.type not in {'GREASEPENCIL', 'GPENCIL'}:
            raise mesh_data.BlenderMeshError(f"'{guide_object}' is not a grease-pencil object.")
        matrix = to_local @ np.array(ob.matrix_world, dtype=np.float64)
        for layer in ob.data.layers:
            frame = layer.current_frame() if hasattr(layer, "current_frame") else None
            frames = [frame] if frame is not None else list(layer.frames)
            for fr in frames:
                drawing = getattr(fr, "drawing", None)
                if drawing is None:
                    continue
                for stroke in drawing.strokes:
                    strokes.append(np.array([tuple(p.position) for p in stroke.points], dtype=np.float64))
    else:
        # the scene's annotations: Scene.grease_pencil in 4.5, Scene.annotation in 5.x
        scene = context.scene
        annotations = scene.annotation if hasattr(scene, "annotation") else getattr(scene, "grease_pencil", None)
        matrix = to_local
        if annotations is not None:
            for layer in annotations.layers:
                for fr in layer.frames:
                    for stroke in fr.strokes:
                        strokes.append(np.array([tuple(p.co) for p in stroke.points], dtype=np.float64))
    strokes = [s for s in strokes if len(s) >= 2]
    if not strokes:
        where = f"the grease-pencil object '{guide_object}'" if guide_object else "the scene's annotations"
        raise mesh_data.BlenderMeshError(f"No strokes found in {where}: draw guide strokes on the mesh first.")
    return [s @ matrix[:3, :3].T + matrix[:3, 3] for s in strokes]


class DIRECTIONAL_OT_design_field(_LongOperator, bpy.types.Operator):
    bl_idname = "directional.design_field"
    bl_label = "Design Field"
    bl_description = "Design a smooth directional field on the active mesh, aligned to the chosen edges"
    bl_options = {'REGISTER', 'UNDO'}

    __annotations__ = dict(DESIGN_PROPERTIES)  # the same settings as the sidebar's

    def constraints(self, context, core, ob, mesh):
        """Faces and unit extrinsic directions of every chosen alignment source (edges and
        strokes); empty arrays when nothing is chosen."""
        chosen = np.zeros(mesh.n_edges, dtype=bool)
        if self.align_boundary:
            chosen |= mesh.is_boundary_edge
        if self.align_by_angle:
            chosen |= core.sharp_edges(mesh, self.sharp_angle)
        for flag, name in ((self.align_sharp, "sharp_edge"), (self.align_seams, "use_seam"),
                           (self.align_selected, "select")):
            if flag:
                marked = mesh_data.edge_flags(ob.data, name)
                if name == "select" and not marked.any():
                    raise mesh_data.BlenderMeshError(
                        "No edges are selected: select the edges to align to, or turn off 'Selected Edges'.")
                chosen |= mesh_data.blender_edges_to_core(ob.data, mesh, marked)
        strokes = (None, None)
        if self.align_strokes:
            strokes = core.stroke_constraints(mesh, guide_strokes(context, ob, self.guide_object))
        return core.alignment_constraints(mesh, chosen, *strokes)

    def prepare(self, context, core):
        ob = context.active_object
        V, F, poly = mesh_data.read_mesh(ob)
        mesh = mesh_data.core_mesh(core, V, F, poly)
        settings = SimpleNamespace(**{name: getattr(self, name) for name in DESIGN_PROPERTIES})
        method = {'MIQ': "mixed_integer"}.get(settings.method, settings.method.lower())
        prescribed = mesh_data.prescribed_indices(ob.data) if method == "index_prescription" else None
        faces, directions = np.zeros(0, dtype=np.int64), np.zeros((0, 3))
        if prescribed is None:
            faces, directions = self.constraints(context, core, ob, mesh)
        options = dict(hard=settings.constraint == 'HARD', weight=settings.alignment_weight,
                       curvature_weight=settings.curvature_weight if settings.align_curvature else 0.0,
                       symmetry=None if settings.symmetry == 'NONE' else np.eye(3)["XYZ".index(settings.symmetry)],
                       rosy_weight=settings.rosy_weight, iterations=settings.iterations)
        if prescribed is not None:
            vertices = np.flatnonzero(prescribed)
            options["singularities"] = (vertices, prescribed[vertices])

        def work(progress):
            progress(0.1, "building the tangent bundle")
            bundle = core.FaceTangentBundle(mesh)
            groups = core.polygon_groups(bundle, poly)
            progress(0.2, "designing the field")
            designed = core.design_field(bundle, method, settings.N, faces, directions, groups=groups,
                                         progress=lambda fraction, text="": progress(0.2 + 0.7 * fraction, text),
                                         **options)
            raw = designed.field.raw
            if prescribed is not None:
                return bundle, raw, designed.note
            if method in {"frame", "conjugate", "polyvector", "curl_reduced"}:
                raw = raw / np.sqrt(np.mean(np.abs(raw) ** 2))  # lengths are part of these fields
            else:
                raw = raw / np.maximum(np.abs(raw), 1e-300)
            matched = core.principal_matching(core.CartesianField.from_raw(bundle, raw))
            aligned = f"aligned on {len(faces)} faces" if len(faces) else "unconstrained"
            return bundle, raw, f", {aligned}; {len(matched.sing_indices)} singularities{designed.note}"

        def finish(context, output):
            bundle, raw, note = output
            label = dict((m[0], m[1]) for m in DESIGN_METHODS)[settings.method]
            mesh_data.store_field(ob.data, bundle.to_extrinsic(np.arange(bundle.n_spaces), raw), poly, label)
            self.report({'INFO'}, f"Designed a {settings.N}-field ({label}){note}.")
            return {'FINISHED'}

        return work, finish

class DIRECTIONAL_OT_prescribe_singularity(_MeshOperator, bpy.types.Operator):
    bl_idname = "directional.prescribe_singularity"
    bl_label = "Prescribe Singularity"
    bl_description = ("Prescribe, move or remove singularities on the selected vertices "
                      "(used by Design Field with Prescribed Singularities)")
    bl_options = {'REGISTER', 'UNDO'}

    action: EnumProperty(
        name="Action", description="What to do with the selected vertices",
        items=[('SET', "Set", "Give the selected vertices this index"),
               ('MOVE', "Move", "Move the index of the one selected singular vertex to the other selected vertex"),
               ('REMOVE', "Remove", "Remove the singularities of the selected vertices"),
               ('CLEAR', "Clear All", "Remove every prescribed singularity")],
        default='SET')
    index: IntProperty(name="Index", description="Index numerator k: the index is k/N (+1: a valence-3 corner "
                                                "of a quad mesh for N = 4, -1: valence 5)",
                       default=1, min=-12, max=12)
    N: IntProperty(name="N", description="Number of directions, for the Poincare-Hopf report", default=4, min=1, max=12)

    def run(self, context, core):
        me = context.active_object.data
        current = mesh_data.prescribed_indices(me)
        selected = mesh_data.vertex_selection(me)
        if self.action != 'CLEAR' and not selected.any():
            raise mesh_data.BlenderMeshError("No vertices are selected: select where the singularities go.")
        if self.action == 'SET':
            if self.index == 0:
                raise core.SettingsError("An index of 0 is no singularity: use Remove.")
            current[selected] = self.index
        elif self.action == 'REMOVE':
            current[selected] = 0
        elif self.action == 'MOVE':
            chosen = np.flatnonzero(selected)
            singular = chosen[current[chosen] != 0]
            if len(chosen) != 2 or len(singular) != 1:
                raise mesh_data.BlenderMeshError("Select exactly two vertices: one singularity and where it goes.")
            target = chosen[chosen != singular[0]][0]
            current[target], current[singular[0]] = current[singular[0]], 0
        else:
            current[:] = 0
        results.set_point_attribute(me, mesh_data.PRESCRIBED, 'INT', current)
        chi = mesh_data.core_mesh(core, *mesh_data.read_mesh(context.active_object)).euler_characteristic
        total = int(current.sum())
        balance = "balanced" if total == self.N * chi else f"Poincare-Hopf needs {self.N * chi}/{self.N} on a closed mesh"
        self.report({'INFO'}, f"{np.count_nonzero(current)} prescribed singularities, summing to {total}/{self.N} "
                              f"({balance}).")
        return {'FINISHED'}


# ----------------------------------------------------------------- singularities
def write_singularities(context, source, N, vertices, numerators, radius, as_point_cloud):
    """Singularity markers as a new point object, coloured by index: (the object, a note
    for the report: empty, or why the markers stayed a vertex-only mesh)."""
    core = _core()
    results.remove_previous(source, "singularities")
    V = np.empty(3 * len(source.data.vertices), dtype=np.float32)
    source.data.attributes["position"].data.foreach_get("vector", V)
    points = V.reshape(-1, 3)[vertices]
    data = results.new_mesh(source.name + ".singularities", points)
    results.set_point_attribute(data, "index", 'INT', np.asarray(numerators, np.int32))
    results.set_point_attribute(data, "radius", 'FLOAT', np.full(len(points), radius, np.float32))
    results.set_color_attribute(data, "Color", core.singularity_colors(numerators, N), 'POINT')
    ob = results.link_result(context, source, "singularities", data, source.name + ".singularities")
    ob["directional_N"] = int(N)
    if as_point_cloud and len(points):
        try:
            with context.temp_override(active_object=ob, object=ob, selected_objects=[ob],
                                       selected_editable_objects=[ob]):
                bpy.ops.object.convert(target='POINTCLOUD')
        except RuntimeError as error:  # this Blender cannot convert: the vertex-only mesh stays
            print(f"Directional: the singularity markers stay a mesh: {error}")
            return ob, " (markers kept as a vertex mesh: this Blender could not make a point cloud)"
    return ob, ""


class DIRECTIONAL_OT_show_singularities(_MeshOperator, bpy.types.Operator):
    bl_idname = "directional.show_singularities"
    bl_label = "Show Singularities"
    bl_description = ("Mark the singularities of the field as coloured points (red: -1/N, green: +1/N) "
                      "and store their indices as a vertex attribute")
    bl_options = {'REGISTER', 'UNDO'}
    needs_field = True

    radius: FloatProperty(name="Radius", description="Marker radius, in mean edge lengths",
                          default=0.6, min=0.01, max=100.0, subtype='FACTOR')
    as_point_cloud: BoolProperty(name="Point Cloud", description="Make the markers a point cloud object",
                                 default=True)

    def run(self, context, core):
        ob = context.active_object
        mesh, bundle, field, _ = self.source_field(context, core)
        matched = core.principal_matching(field)
        per_vertex = np.zeros(len(mesh.V), dtype=np.int32)
        per_vertex[matched.sing_local_cycles] = matched.sing_indices
        results.set_point_attribute(ob.data, "directional_singularity", 'INT', per_vertex)
        total = int(matched.sing_indices.sum() + matched.boundary_indices.sum())
        if not len(matched.sing_indices):  # no markers to show: no empty object either
            results.remove_previous(ob, "singularities")
            self.report({'INFO'}, "The field has no singularities: no markers made.")
            return {'FINISHED'}
        _, note = write_singularities(context, ob, field.N, matched.sing_local_cycles, matched.sing_indices,
                                      self.radius * _mean_edge_length(mesh), self.as_point_cloud)
        self.report({'INFO'}, f"{len(matched.sing_indices)} singularities; indices sum to {total}/{field.N}{note}.")
        return {'FINISHED'}


# ----------------------------------------------------------------------- glyphs
class DIRECTIONAL_OT_show_glyphs(_MeshOperator, bpy.types.Operator):
    bl_idname = "directional.show_glyphs"
    bl_label = "Show Glyphs"
    bl_description = "Draw the field as arrows or segments in a new mesh object, coloured by direction"
    bl_options = {'REGISTER', 'UNDO'}
    needs_field = True

    kind: EnumProperty(name="Shape", description="Shape of each glyph",
                       items=[('ARROW', "Arrows", "An arrow per vector"), ('LINE', "Segments", "A thin bar per vector")],
                       default='ARROW')
    length: FloatProperty(name="Length", description="Glyph length, in mean edge lengths",
                          default=0.8, min=0.01, max=100.0, subtype='FACTOR')
    sparsity: FloatProperty(name="Sparsity", description="Draw about one face in this many",
                            default=1.0, min=1.0, max=1000.0)

    def run(self, context, core):
        ob = context.active_object
        mesh, bundle, field, _ = self.source_field(context, core)
        V, F, _, vector = core.glyph_mesh(field, length=self.length * _mean_edge_length(mesh),
                                          sparsity=self.sparsity, kind=self.kind.lower())
        results.remove_previous(ob, "glyphs")
        data = results.new_mesh(ob.name + ".glyphs", V, F)
        colors = core.direction_colors(field.N)[vector]
        results.set_color_attribute(data, "Color", results.face_values_to_corners(data, colors), 'CORNER')
        results.link_result(context, ob, "glyphs", data, ob.name + ".glyphs")
        self.report({'INFO'}, f"{len(F)} glyph triangles.")
        return {'FINISHED'}


# ------------------------------------------------------------------ streamlines
class DIRECTIONAL_OT_trace_streamlines(_MeshOperator, bpy.types.Operator):
    bl_idname = "directional.trace_streamlines"
    bl_label = "Trace Streamlines"
    bl_description = "Trace the field's streamlines into a new grease-pencil object, one stroke per line"
    bl_options = {'REGISTER', 'UNDO'}
    needs_field = True

    seeds: IntProperty(name="Seeds", description="About how many seed points", default=200, min=1, max=100000)
    seeding: EnumProperty(name="Seeding", description="How seed points are spread",
                          items=[('POISSON', "Even", "Poisson-disk: seeds evenly spaced"),
                                 ('UNIFORM', "Random", "Uniformly random seeds")], default='POISSON')
    thickness: FloatProperty(name="Thickness", description="Stroke radius, in mean edge lengths",
                             default=0.05, min=0.001, max=10.0, subtype='FACTOR')
    seed: IntProperty(name="Random Seed", description="Seed of the random sampling", default=0, min=0)

    def run(self, context, core):
        ob = context.active_object
        mesh, bundle, field, _ = self.source_field(context, core)
        lines = core.trace_streamlines(field, n_seeds=self.seeds, seeding=self.seeding.lower(), seed=self.seed)
        polylines = [p for p in lines.lines() if len(p) > 1]
        keep = np.diff(lines.offsets) > 1
        colors = core.direction_colors(field.N)[lines.line_direction[keep]]
        results.remove_previous(ob, "streamlines")
        data = results.new_strokes(ob.name + ".streamlines", polylines, colors,
                                   self.thickness * _mean_edge_length(mesh))
        results.link_result(context, ob, "streamlines", data, ob.name + ".streamlines")
        self.report({'INFO'}, f"{len(polylines)} streamlines.")
        return {'FINISHED'}


# ------------------------------------------------------------- parameterization
def _write_uv(mesh, name, corner_uv, tri_loops):
    """A new UV layer from per-triangle-corner UVs (nT, 3, 2) (replacing a layer of that name)."""
    old = mesh.uv_layers.get(name)
    if old is not None:
        mesh.uv_layers.remove(old)
    layer = mesh.uv_layers.new(name=name, do_init=False)
    uv = np.zeros((len(mesh.loops), 2), dtype=np.float32)
    uv[tri_loops.ravel()] = corner_uv.reshape(-1, 2)
    layer.uv.foreach_set("vector", uv.ravel())
    return layer


class DIRECTIONAL_OT_parameterize(_LongOperator, bpy.types.Operator):
    bl_idname = "directional.parameterize"
    bl_label = "Seamless Parameterization"
    bl_description = ("Integrate the field into a seamless UV layout (a new UV layer, others untouched): "
                      "integer grid lines meet across the cuts, so tiling textures run on")
    bl_options = {'REGISTER', 'UNDO'}
    needs_field = True

    spacing: FloatProperty(name="Grid Spacing", description="Size of one UV unit, in mean edge lengths",
                           default=3.0, min=0.05, max=1000.0)
    seamless: EnumProperty(
        name="Seamless", description="How the layout continues across the cuts",
        items=[('INTEGER', "Fully Seamless", "Integer jumps: grid lines meet across cuts"),
               ('ROTATIONAL', "Rotationally Seamless", "Real jumps: directions meet, grid lines may shift")],
        default='INTEGER')
    round_singularities: BoolProperty(name="Singularities on Grid Points",
                                      description="Put every singularity on an integer grid point "
                                                  "(pure quads for N = 4)", default=False)
    boundary_isolines: BoolProperty(name="Boundary on Grid Lines",
                                    description="Put the mesh boundary on integer grid lines where the field follows "
                                                "it (fully seamless layouts; quads along the boundary for N = 4)",
                                    default=False)
    pack: BoolProperty(name="Packed Layer", description="Also add a layer with the charts packed into the unit "
                                                        "square (xatlas), for baking", default=False)
    mark_seams: BoolProperty(name="Mark Seams", description="Mark the cut edges as UV seams on the mesh",
                             default=False)
    use_lengths: BoolProperty(name="Follow Field Lengths",
                              description="Let the field's vector lengths set the local grid size (frame, "
                                          "curl-reduced, conjugate and PolyVector fields keep theirs); off: a "
                                          "uniform grid", default=True)
    isolines: BoolProperty(name="Isolines as Strokes",
                           description="Also draw the integer grid lines as a new grease-pencil object", default=False)
    injective: BoolProperty(name="No Fold-Overs",
                            description="Where the layout folds over, move its UVs (cuts, jumps and grid points "
                                        "kept) until no triangle is flipped; reported when that cannot be done",
                            default=True)

    def prepare(self, context, core):
        mesh, bundle, field, poly = self.source_field(context, core)
        if (field.N // 2 if field.N % 2 == 0 else field.N) < 2:
            raise core.SettingsError("A UV layout needs two independent functions: use N = 3 or more.")
        scale = 1.0 / (self.spacing * _mean_edge_length(mesh))
        integral, round_singularities, pack = self.seamless == 'INTEGER', self.round_singularities, self.pack
        lengths, injective, boundary_isolines = self.use_lengths, self.injective, self.boundary_isolines

        def work(progress):
            progress(0.05, "integrating the field")
            groups = core.polygon_groups(bundle, poly)

            def untangling(fraction, text):
                progress(0.5 + 0.3 * fraction, "removing fold-overs: " + text)

            found = core.robust_seamless_integration(field, scale=scale, round_singularities=round_singularities,
                                                     boundary_isolines=boundary_isolines, injective=injective,
                                                     integral=integral, groups=groups, lengths=lengths,
                                                     progress=untangling)
            result, off_grid = found.integration, found.off_grid
            packed = None
            if pack:
                import xatlas

                progress(0.8, "packing the charts")
                atlas = xatlas.Atlas()
                atlas.add_mesh(result.cut.V.astype(np.float32), result.cut.F.astype(np.uint32),
                               uvs=result.functions[:, :2].astype(np.float32))
                options = xatlas.ChartOptions()
                options.use_input_mesh_uvs = True
                atlas.generate(options, xatlas.PackOptions())
                _, indices, uv = atlas[0]
                packed = uv[indices]
            lines = None
            if draw_isolines:
                progress(0.9, "tracing the grid lines")
                lines = [core.isoline_polylines(result.cut.V, result.cut.F, result.functions[:, k])
                         for k in range(2)]
            return result, packed, lines, off_grid, found.boundary_isolines

        draw_isolines = self.isolines
        return work, lambda context, output: self.write(context, core, mesh, *output)

    def write(self, context, core, mesh, result, packed, lines, off_grid, boundary_on_isolines):
        me = context.active_object.data
        tri_loops = np.empty(3 * len(me.loop_triangles), dtype=np.int32)
        me.loop_triangles.foreach_get("loops", tri_loops)
        tri_loops = tri_loops.reshape(-1, 3)
        uv = result.functions[:, :2][result.cut.F]
        _write_uv(me, "Directional Seamless", uv, tri_loops)
        if packed is not None:
            _write_uv(me, "Directional Packed", packed, tri_loops)
        if self.mark_seams:
            seams = mesh_data.edge_flags(me, "use_seam")
            me.edges.foreach_set("use_seam", seams | mesh_data.core_edges_to_blender(me, mesh, result.cut.cut_edges))
        ob = context.active_object
        if lines is not None:
            results.remove_previous(ob, "isolines")
            colors = core.direction_colors(4)  # the two families as the field's first two directions
            strokes = lines[0] + lines[1]
            rgb = np.repeat(colors[:2], [len(lines[0]), len(lines[1])], axis=0)
            data = results.new_strokes(ob.name + ".isolines", strokes, rgb, 0.03 * _mean_edge_length(mesh))
            results.link_result(context, ob, "isolines", data, ob.name + ".isolines")
        kind = "fully" if result.integral else "rotationally"
        problems = []
        if self.injective and result.flipped:
            problems.append("some folds could not be removed")
        if self.round_singularities and off_grid:
            problems.append(f"{off_grid} singularities could not be put on grid points")
        if result.unrounded_boundary:
            problems.append(f"{result.unrounded_boundary} boundary vertices could not be put on grid lines")
        if self.boundary_isolines and result.integral and not boundary_on_isolines:
            problems.append("the boundary could not be put on grid lines")
        self.report({'WARNING'} if problems else {'INFO'},
                    f"UV layer 'Directional Seamless' ({kind} seamless, {len(result.cut_edges)} cut edges, "
                    f"{result.flipped} flipped triangles, {result.solves} solves)"
                    + (": " + "; ".join(problems) + "." if problems else "."))
        return {'FINISHED'}


# ------------------------------------------------------------------ quad remesh
class DIRECTIONAL_OT_quad_remesh(_LongOperator, bpy.types.Operator):
    bl_idname = "directional.quad_remesh"
    bl_label = "Quad Remesh"
    bl_description = ("Make a field-aligned quad mesh of the active mesh as a new object next to it "
                      "(the original stays untouched)")
    bl_options = {'REGISTER', 'UNDO'}

    # the sidebar's settings
    __annotations__ = dict(REMESH_PROPERTIES, **{name: DESIGN_PROPERTIES[name]
                                                 for name in ("symmetry", "align_strokes", "guide_object")})

    def prepare(self, context, core):
        start = time.perf_counter()
        ob = context.active_object
        V, F, poly, sharp, seams, triangle_material = mesh_data.read_mesh(
            ob, context.evaluated_depsgraph_get(), evaluated=self.use_modifiers, marked_sharp=True, marks=True)
        # quads square in the world: an object scaled unevenly is remeshed as it looks
        seen = stretch = mesh_data.stretch(ob)
        if np.abs(stretch - stretch[0, 0] * np.eye(3)).max() <= 1e-6 * stretch[0, 0]:
            stretch = np.eye(3)
        repair = None
        if self.repair_mesh:
            repair = core.repair_mesh(V @ stretch.T, F)
            mesh, vertex_origin = repair.mesh, repair.vertex_origin
            triangle_material = triangle_material[repair.face_origin]
        else:
            try:
                mesh, vertex_origin = mesh_data.core_mesh(core, V @ stretch.T, F, poly), np.arange(len(V))
            except core.MeshError as error:
                raise type(error)(f"{error} Or turn on Repair Mesh to have it done for this remesh.") from None
        features = np.zeros(mesh.n_edges, dtype=bool)
        for followed, marked in ((self.use_sharp, sharp), (self.use_seams, seams)):
            if followed and len(marked):
                features |= mesh_data.match_edges(marked, vertex_origin[mesh.EV], len(V)) >= 0
        if self.use_material_boundaries:
            inner = mesh.inner_edges
            features[inner[triangle_material[mesh.EF[inner, 0]] != triangle_material[mesh.EF[inner, 1]]]] = True
        target = self.target_faces
        if self.by_size:
            uniform = 1.0 if stretch is seen else seen[0, 0]  # the mesh is stretched but for a uniform scale
            target = mesh.face_areas.sum() * uniform ** 2 / self.quad_size ** 2
            if target > 1_000_000:
                raise core.SettingsError(f"Quads of size {self.quad_size:.4g} would be about {target:,.0f} on this "
                                         "object; the most is 1,000,000: choose a larger size.")
            target = max(int(round(target)), 8)
        guide_faces = guide_directions = None
        if self.align_strokes:
            strokes = [line @ stretch.T for line in guide_strokes(context, ob, self.guide_object)]
            guide_faces, guide_directions = core.stroke_constraints(mesh, strokes)
        symmetry = None
        if self.symmetry != 'NONE':
            normal = np.linalg.solve(stretch, np.eye(3)["XYZ".index(self.symmetry)])
            symmetry = (np.zeros(3), normal / np.linalg.norm(normal))
        options = dict(sharp_angle=self.sharp_angle if self.use_sharp else None, align_boundary=self.align_boundary,
                       curvature_weight=self.curvature_weight, feature_edges=features if features.any() else None,
                       guide_faces=guide_faces,
                       guide_directions=guide_directions, symmetry=symmetry, adaptive=self.adaptive,
                       chord_tolerance=self.tolerance / 100 or None, fit_surface=self.fit_surface,
                       injective=self.injective, relax_field=self.relax_field)
        several_materials = len(np.unique(triangle_material)) > 1

        def work(progress):
            result = core.quad_remesh(mesh, target, progress=progress, **options)
            material = None
            if several_materials and result.faces:
                # every polygon takes the material of the surface under its middle
                corners = np.concatenate(result.faces)
                sizes = np.array([len(f) for f in result.faces])
                middles = np.add.reduceat(result.V[corners], np.r_[0, np.cumsum(sizes)[:-1]]) / sizes[:, None]
                material = triangle_material[core.closest_faces_and_points(mesh, middles)[0]]
            return result, material

        return work, lambda context, result: self.write(context, result, start, stretch, repair)

    def write(self, context, output, start, stretch, repair):
        result, material = output
        ob = context.active_object
        results.remove_previous(ob, "quad_remesh")
        degrees = np.array([len(f) for f in result.faces])
        data = results.new_mesh(ob.name + ".quads", np.linalg.solve(stretch, result.V.T).T, result.faces)
        results.match_look(ob.data, data)
        if material is not None:
            data.polygons.foreach_set("material_index", material.astype(np.int32))
        out = results.link_result(context, ob, "quad_remesh", data, ob.name + ".quads", helper=False)
        results.make_active(context, out)
        if self.hide_original:
            ob.hide_set(True)
        irregular = int(_core().irregular_vertices(result.V, result.faces).sum())
        seconds = time.perf_counter() - start
        out["directional_quads"] = float(np.mean(degrees == 4)) if len(degrees) else 0.0
        repaired = f" {repair.message}" if repair is not None and repair.changes else ""
        self.report({'INFO'} if result.pure_quad else {'WARNING'},
                    f"{result.message} {result.singularities} singularities, {irregular} irregular vertices, "
                    f"{seconds:.1f} s.{repaired}")
        return {'FINISHED'}


# ------------------------------------------------------------------ editing
def keep_edited_field(ob, tool, triangle_polygon):
    """Store the field a FieldEditTool made on its object's mesh (one write of the field's
    attributes, and of the prescribed singularities where it moved them; on polygons,
    every polygon takes its first triangle's direction)."""
    with mesh_data.object_mode(ob):
        if tool.singular is not None:
            prescribed = np.zeros(len(ob.data.vertices), dtype=np.int32)
            vertices, numerators = tool.singular.singularities
            prescribed[vertices] = numerators
            results.set_point_attribute(ob.data, mesh_data.PRESCRIBED, 'INT', prescribed)
            mesh_data.store_field(ob.data, tool.extrinsic(), triangle_polygon, "Prescribed Singularities")
        else:
            mesh_data.store_field(ob.data, tool.extrinsic(), triangle_polygon, "Edited")


def _overlay_segments(tool, matrix, spaces=None):
    """(points (2 k, 3) float32 in world space, constrained (2 k,) bool) of the edited
    field's glyph lines: of ``spaces``, or of one space in so many that about 3,000 are
    drawn, and the constrained ones."""
    core, bundle = tool.core, tool.bundle
    if spaces is None:
        spaces = core.glyph_spaces(bundle, sparsity=max(1.0, bundle.n_spaces / 3000))
        spaces = np.union1d(spaces, tool.session.constraints[0])
    spaces = np.asarray(spaces, dtype=np.int64)
    raw = tool.field_raw()[spaces]
    half = 0.4 * np.sqrt(bundle.masses.mean())
    centers = tool.mesh.barycenters[spaces]
    ends = [centers + 2 * half * bundle.to_extrinsic(spaces, raw[:, k]) for k in range(raw.shape[1])]
    lines = np.stack([np.tile(centers, (raw.shape[1], 1)), np.concatenate(ends)], axis=1)  # (N k, 2, 3)
    constrained = np.tile(np.isin(spaces, tool.session.constraints[0]), raw.shape[1])
    world = lines.reshape(-1, 3) @ matrix[:3, :3].T + matrix[:3, 3]
    return world.astype(np.float32), np.repeat(constrained, 2)


def _draw_overlay(operator):
    """The edited field's glyphs over the viewport: white, the constrained faces' orange,
    the face under the mouse yellow."""
    try:
        import gpu
        from gpu_extras.batch import batch_for_shader

        if operator._drawn is None:
            operator._drawn = _overlay_segments(operator._tool, np.array(operator._object.matrix_world))
        points, constrained = operator._drawn
        tool = operator._tool
        hovered = (_overlay_segments(tool, np.array(operator._object.matrix_world), [tool.hover_face])[0]
                   if tool.hover_face >= 0 else np.zeros((0, 3), np.float32))
        shader = gpu.shader.from_builtin('UNIFORM_COLOR')
        gpu.state.depth_test_set('LESS_EQUAL')
        for lines, color in ((points[~constrained], (1.0, 1.0, 1.0, 0.8)), (points[constrained], (1.0, 0.5, 0.0, 1.0)),
                             (hovered, (1.0, 1.0, 0.0, 1.0))):
            if len(lines):
                shader.uniform_float("color", color)
                batch_for_shader(shader, 'LINES', {"pos": lines}).draw(shader)
        gpu.state.depth_test_set('NONE')
    except Exception:  # a drawing fault must not stop the tool: said once, then not drawn
        traceback.print_exc()
        operator._drawn = (np.zeros((0, 3), np.float32), np.zeros(0, bool))


class DIRECTIONAL_OT_edit_field(_MeshOperator, bpy.types.Operator):
    bl_idname = "directional.edit_field"
    bl_label = "Edit Field"
    bl_description = ("Drag on the surface to set the field's direction there, the field solved again as you "
                      "drag (Shift: add a constraint, Ctrl-click: remove the nearest, H: soft or hard); on a "
                      "field of prescribed singularities, drag a singularity to another vertex. Enter keeps the "
                      "field, Esc restores it")
    bl_options = {'REGISTER', 'UNDO'}
    needs_field = True

    def execute(self, context):
        self.report({'ERROR'}, "Edit Field is a tool of the 3D viewport: start it from the sidebar or F3 there.")
        return {'CANCELLED'}

    def invoke(self, context, event):
        if context.area is None or context.area.type != 'VIEW_3D':
            return self.execute(context)
        core = _core()
        ob = context.active_object
        try:
            V, F, poly = mesh_data.read_mesh(ob)
            _, N = mesh_data.load_field(ob.data)
            singularities = None
            prescribed = mesh_data.prescribed_indices(ob.data)
            if ob.data[mesh_data.FIELD_PROPERTY]["method"] == "Prescribed Singularities" and prescribed.any():
                vertices = np.flatnonzero(prescribed)
                singularities = (vertices, prescribed[vertices])
            self._tool = edit_tool.FieldEditTool(core, mesh_data.core_mesh(core, V, F, poly), N, singularities)
        except Exception as error:
            return report_failure(self, error, core)
        self._object, self._poly, self._drawn = ob, poly, None
        self._to_local = np.array(ob.matrix_world.inverted())
        self._handle = bpy.types.SpaceView3D.draw_handler_add(_draw_overlay, (self,), 'WINDOW', 'POST_VIEW')
        context.window_manager.modal_handler_add(self)
        context.workspace.status_text_set("Edit Field: drag on the surface; Shift add, Ctrl-click remove, "
                                          "H soft/hard, Enter keep, Esc cancel")
        return {'RUNNING_MODAL'}

    def _ray(self, context, event):
        from bpy_extras import view3d_utils

        at = (event.mouse_region_x, event.mouse_region_y)
        origin = np.array(view3d_utils.region_2d_to_origin_3d(context.region, context.region_data, at))
        direction = np.array(view3d_utils.region_2d_to_vector_3d(context.region, context.region_data, at))
        M = self._to_local
        return M[:3, :3] @ origin + M[:3, 3], M[:3, :3] @ direction

    def modal(self, context, event):
        if event.type in _NAVIGATION - {'MOUSEMOVE', 'INBETWEEN_MOUSEMOVE'}:
            return {'PASS_THROUGH'}
        tool, changed = self._tool, False
        try:
            if event.type == 'MOUSEMOVE':
                changed = tool.move(*self._ray(context, event))
            elif event.type == 'LEFTMOUSE' and event.value == 'PRESS':
                if not tool.press(*self._ray(context, event), shift=event.shift, ctrl=event.ctrl):
                    return {'RUNNING_MODAL'}
                changed = event.ctrl
            elif event.type == 'LEFTMOUSE' and event.value == 'RELEASE':
                tool.release()
            elif event.type == 'H' and event.value == 'PRESS':
                tool.toggle_hard()
                changed = True
            elif event.type in {'RET', 'NUMPAD_ENTER'} and event.value == 'PRESS':
                return self._end(context, keep=True)
            elif event.type in {'ESC', 'RIGHTMOUSE'} and event.value == 'PRESS':
                return self._end(context, keep=False)
        except Exception as error:
            self._end(context, keep=False)
            return report_failure(self, error, _core())
        if changed:
            self._drawn = None
        context.area.tag_redraw()
        return {'RUNNING_MODAL'}

    def _end(self, context, keep):
        bpy.types.SpaceView3D.draw_handler_remove(self._handle, 'WINDOW')
        context.workspace.status_text_set(None)
        if context.area is not None:
            context.area.tag_redraw()
        if not keep:
            self.report({'INFO'}, "Edit Field cancelled: the field is as it was.")
            return {'CANCELLED'}
        if self._tool.edited:
            keep_edited_field(self._object, self._tool, self._poly)
        if self._tool.singular is not None:
            self.report({'INFO'}, f"Edited the field: {len(self._tool.singular.singularities[0])} singularities.")
            return {'FINISHED'}
        spaces, _, weights = self._tool.session.constraints
        self.report({'INFO'}, f"Edited the field: {len(spaces)} constraints ({int(np.isinf(weights).sum())} hard).")
        return {'FINISHED'}


# ----------------------------------------------------------------------- scalars
SCALARS = [
    ('INDEX', "Singularity Index", "Index of every vertex (per vertex)"),
    ('CURL', "Curl", "Largest curl of the matched vectors across the face's edges (per face)"),
    ('SMOOTHNESS', "Smoothness Energy", "Dirichlet energy of the power field around each face (per face)"),
    ('EFFORT', "Effort", "Mean absolute matching effort across the face's edges (per face)"),
    ('POLYCURL', "PolyCurl", "Largest PolyCurl across the face's edges: how far from integrable (per face)"),
    ('CONJUGACY', "Conjugacy Error", "|u^T S v| / (|S| |u| |v|) of the first two directions, S the shape operator; "
                                     "0 where they are conjugate (4-fields, per face)"),
]


class DIRECTIONAL_OT_show_scalar(_MeshOperator, bpy.types.Operator):
    bl_idname = "directional.show_scalar"
    bl_label = "Show Scalar"
    bl_description = "Colour the mesh by a quantity of the field (a new, active colour attribute)"
    bl_options = {'REGISTER', 'UNDO'}
    needs_field = True

    quantity: EnumProperty(name="Quantity", description="What to show", items=SCALARS, default='CURL')

    def run(self, context, core):
        ob = context.active_object
        mesh, bundle, field, poly = self.source_field(context, core)
        matched = core.principal_matching(field)
        name = "directional_" + self.quantity.lower()
        if self.quantity == 'INDEX':
            values = np.zeros(len(mesh.V))
            values[matched.sing_local_cycles] = matched.sing_indices / field.N
            results.set_point_attribute(ob.data, name + "_value", 'FLOAT', values.astype(np.float32))
            results.set_color_attribute(ob.data, name, core.scalar_colors(values, "coolwarm"), 'POINT')
            self.report({'INFO'}, "Singularity index per vertex.")
            return {'FINISHED'}
        if self.quantity == 'CONJUGACY' and field.N != 4:
            raise core.SettingsError("Conjugacy is defined for 4-fields (two directions and their opposites).")
        if self.quantity == 'CURL':
            per_adjacency = np.abs(core.curl(matched)).max(axis=1)
        elif self.quantity == 'POLYCURL':
            per_adjacency = core.polycurl(field)
        elif self.quantity == 'EFFORT':
            per_adjacency = np.abs(matched.effort)
        else:
            power = core.raw_to_power(field.raw)
            c = bundle.connection ** field.N
            f, g = bundle.adjacency[:, 0], bundle.adjacency[:, 1]
            per_adjacency = bundle.connection_weights * np.abs(power[g] - c * power[f]) ** 2
        reduce = np.maximum if self.quantity in ('CURL', 'POLYCURL') else np.add
        per_face = np.zeros(bundle.n_spaces)
        for side in (0, 1):
            reduce.at(per_face, bundle.adjacency[:, side], per_adjacency)
        if self.quantity == 'CONJUGACY':
            per_face = core.conjugacy_error(field)
        if self.quantity == 'EFFORT':
            per_face /= np.maximum(np.bincount(bundle.adjacency.ravel(), minlength=bundle.n_spaces), 1)
        per_polygon = np.zeros(len(ob.data.polygons))
        np.maximum.at(per_polygon, poly, per_face)
        attr = ob.data.attributes.get(name + "_value")
        if attr is not None:
            ob.data.attributes.remove(attr)
        ob.data.attributes.new(name + "_value", 'FLOAT', 'FACE').data.foreach_set(
            "value", per_polygon.astype(np.float32))
        rgb = core.scalar_colors(per_polygon, "viridis")
        results.set_color_attribute(ob.data, name, results.face_values_to_corners(ob.data, rgb), 'CORNER')
        self.report({'INFO'}, f"{self.quantity.title()}: max {per_polygon.max():.3g}.")
        return {'FINISHED'}


# ---------------------------------------------------------------------- files
FILE_FORMATS = [
    ('RAWFIELD', "Raw Field (.rawfield)", "The field's vectors, one line per face"),
    ('SINGS', "Singularities (.sings)", "Singular vertices and their index numerators"),
    ('MATCHING', "Matching (.matching)", "Principal matching across every edge"),
]


class DIRECTIONAL_OT_import_field(_MeshOperator, ImportHelper, bpy.types.Operator):
    bl_idname = "directional.import_field"
    bl_label = "Import Directional Field"
    bl_description = ("Read a Directional .rawfield (stored on the active mesh), .sings (shown as points) "
                      "or .matching (stored as an edge attribute)")
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".rawfield"
    filter_glob: StringProperty(default="*.rawfield;*.sings;*.matching", options={'HIDDEN'})

    def run(self, context, core):
        ob = context.active_object
        path = self.filepath
        ext = os.path.splitext(path)[1].lower()
        V, F, poly = mesh_data.read_mesh(ob)
        mesh = mesh_data.core_mesh(core, V, F, poly)
        if ext == ".rawfield":
            N, vectors = _read_raw_field(core, path, mesh.n_faces)
            mesh_data.store_field(ob.data, vectors, poly, "imported")
            self.report({'INFO'}, f"Imported a {N}-field.")
        elif ext == ".sings":
            N, vertices, numerators = core.read_singularities(path)
            if len(vertices) and vertices.max() >= len(mesh.V):
                raise mesh_data.BlenderMeshError(
                    f"{os.path.basename(path)} names vertex {vertices.max()} but the mesh has {len(mesh.V)}.")
            _, note = write_singularities(context, ob, N, vertices, numerators, 0.6 * _mean_edge_length(mesh), True)
            self.report({'INFO'}, f"Imported {len(vertices)} singularities{note}.")
        elif ext == ".matching":
            N, EF, EV, matching, FE = core.read_matching(path)
            nV = len(mesh.V)
            if len(EV) != mesh.n_edges or np.any(mesh_data.match_edges(EV, mesh.EV, nV) < 0):
                raise mesh_data.BlenderMeshError(f"{os.path.basename(path)} does not match this mesh's edges.")
            at = mesh_data.match_edges(EV, mesh_data.edge_vertices(ob.data), nV)
            # orient every value from the lower to the higher vertex id (0 on edges without faces)
            value = np.where(at < 0, 0, np.where(EV[at, 0] < EV[at, 1], matching[at], -matching[at])).astype(np.int32)
            attr = ob.data.attributes.get("directional_matching")
            if attr is not None:
                ob.data.attributes.remove(attr)
            ob.data.attributes.new("directional_matching", 'INT', 'EDGE').data.foreach_set("value", value)
            self.report({'INFO'}, f"Imported the matching of a {N}-field.")
        else:
            raise core.SettingsError("Choose a .rawfield, .sings or .matching file.")
        return {'FINISHED'}


def _read_raw_field(core, path, n_triangles):
    """(N, (n_triangles, N, 3) vectors) of a .rawfield meant for a mesh of ``n_triangles``."""
    N, vectors = core.read_raw_field(path)
    if len(vectors) != n_triangles:
        raise mesh_data.BlenderMeshError(
            f"{os.path.basename(path)} has {len(vectors)} faces but the mesh has {n_triangles} triangles.")
    return N, vectors


class DIRECTIONAL_OT_import_off(ImportHelper, bpy.types.Operator):
    bl_idname = "directional.import_off"
    bl_label = "Import OFF"
    bl_description = ("Read a mesh in the OFF format (Directional's and many research data sets'), with the "
                      "field of a .rawfield file of the same name beside it")
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".off"
    filter_glob: StringProperty(default="*.off", options={'HIDDEN'})
    load_field: BoolProperty(name="Field Beside It", description="Also read the .rawfield file of the same name, "
                                                                  "if there is one, as the mesh's field",
                             default=True)

    def execute(self, context):
        core = _core()
        field_path = os.path.splitext(self.filepath)[0] + ".rawfield"
        field = None
        try:  # everything read and checked before anything is made
            if not self.filepath.lower().endswith(".off"):
                raise core.SettingsError("Choose an .off file.")
            read = core.read_mesh(self.filepath)
            if self.load_field and os.path.exists(field_path):
                if any(len(f) != 3 for f in read.faces):
                    raise mesh_data.BlenderMeshError(f"{os.path.basename(field_path)} is given per triangle, but "
                                                     f"the mesh has other polygons.")
                field = _read_raw_field(core, field_path, len(read.faces))
        except Exception as error:
            return report_failure(self, error, core)
        name = os.path.splitext(os.path.basename(self.filepath))[0]
        ob = bpy.data.objects.new(name, results.new_mesh(name, read.V, read.faces))
        if field is not None:
            mesh_data.store_field(ob.data, field[1], np.arange(len(read.faces)), "imported")
        context.collection.objects.link(ob)
        results.make_active(context, ob)
        self.report({'INFO'}, f"Imported {len(read.V)} vertices and {len(read.faces)} faces"
                              + (f", with a {field[0]}-field." if field else "."))
        return {'FINISHED'}


class DIRECTIONAL_OT_export_field(_MeshOperator, ExportHelper, bpy.types.Operator):
    bl_idname = "directional.export_field"
    bl_label = "Export Directional Field"
    bl_description = "Write the active mesh's field, its singularities or its matching in Directional's formats"
    bl_options = {'REGISTER'}
    needs_field = True

    filename_ext = ".rawfield"
    filter_glob: StringProperty(default="*.rawfield;*.sings;*.matching", options={'HIDDEN'})
    file_format: EnumProperty(name="Format", description="What to write", items=FILE_FORMATS, default='RAWFIELD')
    full_precision: BoolProperty(name="Full Precision",
                                 description="Write 17 significant digits instead of Directional's 6",
                                 default=False)

    def check(self, context):
        ext = "." + self.file_format.lower()
        changed = not self.filepath.endswith(ext)
        if changed:
            self.filepath = os.path.splitext(self.filepath)[0] + ext
        self.filename_ext = ext
        return changed

    def run(self, context, core):
        mesh, bundle, field, _ = self.source_field(context, core)
        path = os.path.splitext(self.filepath)[0] + "." + self.file_format.lower()
        if self.file_format == 'RAWFIELD':
            core.write_raw_field(path, field.extrinsic(), precision=17 if self.full_precision else None)
        else:
            matched = core.principal_matching(field)
            if self.file_format == 'SINGS':
                core.write_singularities(path, field.N, matched.sing_local_cycles, matched.sing_indices)
            else:
                per_edge = np.full(mesh.n_edges, -1, dtype=np.int64)
                per_edge[bundle.inner_edges] = matched.matching
                core.write_matching(path, field.N, mesh.EF, mesh.EV, per_edge, mesh.FE)
        self.report({'INFO'}, f"Wrote {path}")
        return {'FINISHED'}


def menu_import(self, context):
    self.layout.operator(DIRECTIONAL_OT_import_off.bl_idname, text="OFF Mesh (.off)")
    self.layout.operator(DIRECTIONAL_OT_import_field.bl_idname, text="Directional Field (.rawfield/.sings/.matching)")


def menu_export(self, context):
    self.layout.operator(DIRECTIONAL_OT_export_field.bl_idname, text="Directional Field (.rawfield/.sings/.matching)")


classes = (
    DIRECTIONAL_OT_design_field,
    DIRECTIONAL_OT_prescribe_singularity,
    DIRECTIONAL_OT_show_singularities,
    DIRECTIONAL_OT_show_glyphs,
    DIRECTIONAL_OT_trace_streamlines,
    DIRECTIONAL_OT_show_scalar,
    DIRECTIONAL_OT_parameterize,
    DIRECTIONAL_OT_quad_remesh,
    DIRECTIONAL_OT_edit_field,
    DIRECTIONAL_OT_import_field,
    DIRECTIONAL_OT_import_off,
    DIRECTIONAL_OT_export_field,
)
_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.TOPBAR_MT_file_import.append(menu_import)
    bpy.types.TOPBAR_MT_file_export.append(menu_export)


def unregister():
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
    _unregister_classes()
