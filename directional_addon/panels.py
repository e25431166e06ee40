"""The "Directional" tab of the 3D viewport sidebar: Quad Remesh first (it needs no field
designed beforehand), then the field's workflow in its order; and Quad Remesh in the
Object menu."""

import bpy

from . import mesh_data, presets
from .properties import DESIGN_SETTINGS, REMESH_SETTINGS


class _DirectionalPanel:
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Directional"

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == 'MESH'


class VIEW3D_PT_directional_field(_DirectionalPanel, bpy.types.Panel):
    bl_label = "Field"
    bl_order = 1

    def draw(self, context):
        settings = context.scene.directional
        layout = self.layout
        layout.use_property_split = True
        layout.prop(settings, "method")
        layout.prop(settings, "N")
        col = layout.column(heading="Align to")
        for name in ("align_boundary", "align_sharp", "align_seams", "align_selected", "align_by_angle",
                     "align_curvature", "align_strokes"):
            col.prop(settings, name)
        row = layout.row()
        row.active = settings.align_by_angle
        row.prop(settings, "sharp_angle")
        row = layout.row()
        row.active = settings.align_strokes
        row.prop_search(settings, "guide_object", bpy.data, "objects")
        row = layout.row()
        row.active = settings.method == 'POWER'
        row.prop(settings, "symmetry", expand=True)
        if settings.method == 'POLYVECTOR':
            layout.prop(settings, "rosy_weight")
        if settings.method in {'CURL_REDUCED', 'CONJUGATE'}:
            layout.prop(settings, "iterations")
        layout.prop(settings, "constraint")
        row = layout.row()
        row.active = settings.constraint == 'SOFT' or settings.align_curvature
        row.prop(settings, "alignment_weight")
        row = layout.row()
        row.active = settings.align_curvature
        row.prop(settings, "curvature_weight")
        op = layout.operator("directional.design_field", icon='FORCE_MAGNETIC')
        for name in DESIGN_SETTINGS:
            setattr(op, name, getattr(settings, name))
        mesh = context.active_object.data
        if mesh_data.has_field(mesh):
            layout.label(text=f"Stored: {mesh[mesh_data.FIELD_PROPERTY]['N']}-field "
                              f"({mesh[mesh_data.FIELD_PROPERTY]['method']})", icon='CHECKMARK')
            layout.operator("directional.edit_field", icon='CURVE_PATH')


class VIEW3D_PT_directional_singularities(_DirectionalPanel, bpy.types.Panel):
    bl_label = "Singularities"
    bl_order = 2

    def draw(self, context):
        settings = context.scene.directional
        layout = self.layout
        layout.operator("directional.show_singularities", icon='PARTICLE_POINT')
        col = layout.column(align=True)
        col.prop(settings, "prescribed_index")
        row = col.row(align=True)
        for action, text in (('SET', "Set"), ('MOVE', "Move"), ('REMOVE', "Remove"), ('CLEAR', "Clear")):
            op = row.operator("directional.prescribe_singularity", text=text)
            op.action, op.index, op.N = action, settings.prescribed_index, settings.N
        op = layout.operator("directional.design_field", text="Design with Prescribed Singularities")
        op.method, op.N = 'INDEX_PRESCRIPTION', settings.N


class VIEW3D_PT_directional_visualize(_DirectionalPanel, bpy.types.Panel):
    bl_label = "Visualize"
    bl_order = 3

    def draw(self, context):
        settings = context.scene.directional
        layout = self.layout
        layout.use_property_split = True
        layout.prop(settings, "glyph_sparsity")
        layout.operator("directional.show_glyphs", icon='EMPTY_SINGLE_ARROW').sparsity = settings.glyph_sparsity
        layout.prop(settings, "streamline_seeds")
        layout.operator("directional.trace_streamlines", icon='STROKE').seeds = settings.streamline_seeds
        layout.operator_menu_enum("directional.show_scalar", "quantity", icon='COLOR')
        row = layout.row(align=True)
        row.operator("directional.import_field", icon='IMPORT')
        row.operator("directional.export_field", icon='EXPORT')


class VIEW3D_PT_directional_parameterize(_DirectionalPanel, bpy.types.Panel):
    bl_label = "Parameterize"
    bl_order = 4

    def draw(self, context):
        settings = context.scene.directional
        layout = self.layout
        layout.use_property_split = True
        layout.prop(settings, "uv_spacing")
        layout.prop(settings, "uv_round_singularities")
        layout.prop(settings, "uv_boundary_isolines")
        layout.prop(settings, "uv_pack")
        op = layout.operator("directional.parameterize", icon='UV')
        op.spacing, op.round_singularities, op.pack = (settings.uv_spacing, settings.uv_round_singularities,
                                                       settings.uv_pack)
        op.boundary_isolines = settings.uv_boundary_isolines


class VIEW3D_PT_directional_remesh(_DirectionalPanel, bpy.types.Panel):
    bl_label = "Quad Remesh"
    bl_order = 0

    def draw_header_preset(self, context):
        presets.DIRECTIONAL_PT_remesh_presets.draw_panel_header(self.layout)

    def draw(self, context):
        settings = context.scene.directional
        layout = self.layout
        layout.use_property_split = True
        row = layout.row(heading="Quads")
        row.prop(settings, "remesh_by_size", text="By Size")
        layout.prop(settings, "remesh_quad_size" if settings.remesh_by_size else "remesh_target_faces")
        row = layout.row(heading="Symmetry")
        row.prop(settings, "symmetry", expand=True)
        col = layout.column(heading="Follow")
        col.prop(settings, "remesh_use_sharp", text="Sharp Edges")
        row = col.row()
        row.active = settings.remesh_use_sharp
        row.prop(settings, "remesh_sharp_angle")
        col.prop(settings, "remesh_align_boundary", text="Boundaries")
        col.prop(settings, "remesh_use_seams", text="Seams")
        col.prop(settings, "remesh_use_material_boundaries", text="Material Boundaries")
        col.prop(settings, "align_strokes", text="Guide Strokes")
        layout.prop(settings, "remesh_adaptive")
        col = layout.column(heading="Object")
        col.prop(settings, "remesh_use_modifiers")
        col.prop(settings, "remesh_repair_mesh")
        col.prop(settings, "remesh_hide_original")
        op = layout.operator("directional.quad_remesh", icon='MOD_REMESH')
        for name in REMESH_SETTINGS:
            setattr(op, name, getattr(settings, "remesh_" + name))
        op.symmetry, op.align_strokes, op.guide_object = settings.symmetry, settings.align_strokes, settings.guide_object


class VIEW3D_PT_directional_remesh_advanced(_DirectionalPanel, bpy.types.Panel):
    bl_label = "Advanced"
    bl_parent_id = "VIEW3D_PT_directional_remesh"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        settings = context.scene.directional
        layout = self.layout
        layout.use_property_split = True
        for name in ("curvature_weight", "tolerance", "fit_surface", "relax_field", "injective"):
            layout.prop(settings, "remesh_" + name)
        row = layout.row()
        row.active = settings.align_strokes
        row.prop_search(settings, "guide_object", bpy.data, "objects")


def object_menu_entry(self, context):
    """Quad Remesh in the 3D viewport's Object menu (and so in the F3 search)."""
    self.layout.separator()
    self.layout.operator("directional.quad_remesh", icon='MOD_REMESH')


classes = (VIEW3D_PT_directional_remesh, VIEW3D_PT_directional_remesh_advanced, VIEW3D_PT_directional_field,
           VIEW3D_PT_directional_singularities, VIEW3D_PT_directional_visualize, VIEW3D_PT_directional_parameterize)
_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.VIEW3D_MT_object.append(object_menu_entry)


def unregister():
    bpy.types.VIEW3D_MT_object.remove(object_menu_entry)
    _unregister_classes()
