"""The "Directional" tab of the 3D viewport sidebar, in the order of the workflow."""

import bpy

from . import mesh_data
from .properties import DESIGN_SETTINGS


class _DirectionalPanel:
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Directional"

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == 'MESH'


class VIEW3D_PT_directional_field(_DirectionalPanel, bpy.types.Panel):
    bl_label = "Field"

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


class VIEW3D_PT_directional_singularities(_DirectionalPanel, bpy.types.Panel):
    bl_label = "Singularities"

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
    bl_label = "Remesh"

    def draw(self, context):
        settings = context.scene.directional
        layout = self.layout
        layout.use_property_split = True
        layout.prop(settings, "remesh_faces")
        layout.prop(settings, "remesh_curvature")
        layout.prop(settings, "remesh_adaptive")
        layout.prop(settings, "remesh_tolerance")
        layout.prop(settings, "remesh_fit_surface")
        layout.prop(settings, "remesh_relax_field")
        layout.label(text="Symmetry and guide strokes: as in the Field panel")
        op = layout.operator("directional.quad_remesh", icon='MOD_REMESH')
        op.target_faces, op.curvature_weight = settings.remesh_faces, settings.remesh_curvature
        op.adaptive, op.symmetry = settings.remesh_adaptive, settings.symmetry
        op.tolerance, op.fit_surface = settings.remesh_tolerance, settings.remesh_fit_surface
        op.relax_field = settings.remesh_relax_field
        op.align_strokes, op.guide_object = settings.align_strokes, settings.guide_object


classes = (VIEW3D_PT_directional_field, VIEW3D_PT_directional_singularities, VIEW3D_PT_directional_visualize,
           VIEW3D_PT_directional_parameterize, VIEW3D_PT_directional_remesh)
register, unregister = bpy.utils.register_classes_factory(classes)
