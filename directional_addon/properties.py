"""Scene settings shown in the sidebar panel and passed to the operators."""

import math

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

SHARP_ANGLE = math.radians(40)  # one default wherever edges sharper than an angle are followed

# Field-design settings: shown in the panel and taken by directional.design_field.
DESIGN_METHODS = [
    ('POWER', "Power Field",
     "Smoothest N-RoSy (Knoeppel et al. 2013); globally optimal when nothing constrains it"),
    ('POLYVECTOR', "PolyVector",
     "Independent directions per face (Diamanti et al. 2014): several constraints per face, "
     "directions need not be evenly spread"),
    ('CURL_REDUCED', "Integrable (Curl-Reduced)",
     "A power field made as curl-free as possible (Diamanti et al. 2015), for parameterization"),
    ('CONJUGATE', "Conjugate",
     "Two directions conjugate under the surface's curvature (Liu et al. 2011), for planar-quad panels; N = 4"),
    ('FRAME', "Frame Field",
     "Anisotropic, non-orthogonal cross field (Panozzo et al. 2014), stretched along principal curvature; N = 4"),
    ('MIQ', "Mixed-Integer",
     "Angles and integer period jumps rounded greedily (Bommes et al. 2009); smoothest in angle"),
    ('INDEX_PRESCRIPTION', "Prescribed Singularities",
     "Smoothest N-RoSy with exactly the singularities prescribed on vertices "
     "(trivial connections, Crane et al. 2010); see Prescribe Singularity"),
]

DESIGN_PROPERTIES = dict(
    method=EnumProperty(name="Method", description="How the field is computed", items=DESIGN_METHODS,
                        default='POWER'),
    N=IntProperty(name="N", description="Number of directions per face (4: a cross field)",
                   default=4, min=1, max=12),
    align_boundary=BoolProperty(name="Boundaries", description="Align to the mesh boundary", default=True),
    align_sharp=BoolProperty(name="Marked Sharp", description="Align to edges marked sharp", default=True),
    align_seams=BoolProperty(name="Marked Seams", description="Align to edges marked as UV seams", default=False),
    align_selected=BoolProperty(name="Selected Edges", description="Align to the selected edges", default=False),
    align_by_angle=BoolProperty(name="Sharp by Angle",
                                 description="Align to edges whose faces meet at more than the sharp angle",
                                 default=False),
    sharp_angle=FloatProperty(name="Sharp Angle", description="Dihedral angle above which an edge is sharp",
                               subtype='ANGLE', default=SHARP_ANGLE, min=0.0, max=math.pi),
    constraint=EnumProperty(
        name="Constraints", description="How strictly the field follows the chosen edges",
        items=[('HARD', "Exact", "The field follows the edges exactly"),
               ('SOFT', "Soft", "The field trades alignment for smoothness")],
        default='HARD'),
    alignment_weight=FloatProperty(name="Alignment Weight", description="Weight of soft alignment against smoothness",
                                    default=1.0, min=1e-4, max=1e4, soft_max=100.0),
    align_curvature=BoolProperty(name="Principal Curvature",
                                  description="Follow the principal curvature directions (soft)", default=False),
    curvature_weight=FloatProperty(name="Curvature Weight", description="Weight of curvature alignment",
                                    default=0.1, min=1e-4, max=1e4, soft_max=10.0),
    align_strokes=BoolProperty(name="Guide Strokes",
                               description="Align to strokes drawn on the mesh (a grease-pencil object, "
                                           "or the scene's annotations)", default=False),
    guide_object=StringProperty(name="Guide Object",
                                description="Grease-pencil object whose strokes guide the field; empty: the "
                                            "scene's annotations", default=""),
    symmetry=EnumProperty(
        name="Symmetry", description="Mirror symmetry about a plane through the object's origin (the mesh must "
                                     "be symmetric): Quad Remesh remeshes one half and mirrors it; Design Field "
                                     "makes the field symmetric (Power Field method)",
        items=[('NONE', "None", "No symmetry"), ('X', "X", "Mirror across the local YZ plane"),
               ('Y', "Y", "Mirror across the local XZ plane"), ('Z', "Z", "Mirror across the local XY plane")],
        default='NONE'),
    rosy_weight=FloatProperty(name="RoSy Weight",
                              description="PolyVector: how strongly the directions are pulled toward an "
                                          "evenly spread N-RoSy", default=0.0, min=0.0, max=1e4, soft_max=100.0),
    iterations=IntProperty(name="Iterations",
                           description="Iterations of the curl-reduction or conjugate-field optimization",
                           default=50, min=1, max=1000),
)

# Quad-remesh settings: in the panel as remesh_<name>, taken by directional.quad_remesh as <name>.
REMESH_PROPERTIES = dict(
    target_faces=IntProperty(name="Quad Count", description="About how many quads to make",
                             default=2000, min=8, max=1_000_000),
    by_size=BoolProperty(name="By Size", description="Set the size of the quads instead of their count",
                         default=False),
    quad_size=FloatProperty(name="Quad Size", description="About how long the quads' edges are, as the object "
                                                          "is seen (its scale applied)",
                            default=0.1, min=1e-6, soft_min=1e-3, subtype='DISTANCE', unit='LENGTH'),
    use_seams=BoolProperty(name="Follow Seams", description="Run edge loops along the edges marked as UV seams",
                           default=False),
    use_material_boundaries=BoolProperty(name="Follow Material Boundaries",
                                         description="Run edge loops along the borders between materials (every "
                                                     "quad takes the material of the surface under it either way)",
                                         default=False),
    use_sharp=BoolProperty(name="Follow Sharp Edges",
                           description="Run edge loops along sharp edges: those marked sharp, and those sharper "
                                       "than the angle below", default=True),
    sharp_angle=FloatProperty(name="Sharp Angle",
                              description="Follow edges sharper than this, along their smoothed course, where that "
                                          "costs no extra singularities (edges marked sharp are followed exactly)",
                              subtype='ANGLE', default=SHARP_ANGLE, min=0.0, max=math.pi),
    align_boundary=BoolProperty(name="Follow Boundaries",
                                description="Run edge loops along open borders, with quads reaching them",
                                default=True),
    use_modifiers=BoolProperty(name="Apply Modifiers", description="Remesh the mesh as its modifiers make it",
                               default=True),
    hide_original=BoolProperty(name="Hide Original", description="Hide the original object afterwards",
                               default=False),
    repair_mesh=BoolProperty(name="Repair Mesh",
                             description="Remesh scans and broken exports: first remove faces that make edges "
                                         "non-manifold, degenerate and duplicate faces, tiny floating parts and loose "
                                         "vertices, make the normals consistent and pull apart surfaces that touch "
                                         "at a point (holes stay open; the original is not changed)",
                             default=False),
    curvature_weight=FloatProperty(name="Follow Curvature",
                                   description="How much the quads turn to follow the surface's principal curvature "
                                               "directions (0: not at all)", default=0.0, min=0.0, max=100.0),
    injective=BoolProperty(name="No Overlaps",
                           description="Remove fold-overs from the parameterization before meshing (they make "
                                       "overlapping quads)", default=True),
    adaptive=FloatProperty(name="Adaptive Density",
                           description="How much smaller the quads get where the surface bends (0: uniform)",
                           default=0.0, min=0.0, max=1.0, subtype='FACTOR'),
    tolerance=FloatProperty(name="Surface Tolerance",
                            description="Make quads smaller (down to two thirds) where they would stray further "
                                        "than this from a curved surface, in % of the object's size (0: off)",
                            default=0.8, min=0.0, max=10.0, subtype='PERCENTAGE'),
    fit_surface=BoolProperty(name="Fit Surface",
                             description="Place vertices slightly off the surface, on its outer side where it is "
                                         "convex (and off a curved boundary, outside it), so that the quads' middles, "
                                         "and the surface's own vertices beneath them, stray no further than their "
                                         "corners (off: every vertex on the surface)",
                             default=True),
    relax_field=BoolProperty(name="Even Out Cones",
                             description="Relax the feature-following field towards unit length before meshing: "
                                         "its singularities spread out and the quads come closer to squares on "
                                         "organic shapes, at the cost of a slower integration",
                             default=False),
)


class DirectionalSettings(bpy.types.PropertyGroup):
    prescribed_index: IntProperty(name="Index", description="Index numerator of prescribed singularities (k/N)",
                                  default=1, min=-12, max=12)
    __annotations__.update(DESIGN_PROPERTIES)
    uv_spacing: FloatProperty(name="Grid Spacing", description="Size of one UV unit, in mean edge lengths",
                              default=3.0, min=0.05, max=1000.0)
    uv_round_singularities: BoolProperty(name="Singularities on Grid Points",
                                         description="Put every singularity on an integer grid point", default=False)
    uv_boundary_isolines: BoolProperty(name="Boundary on Grid Lines",
                                       description="Put the mesh boundary on integer grid lines", default=False)
    uv_pack: BoolProperty(name="Packed Layer", description="Also add a layer packed into the unit square (xatlas)",
                          default=False)
    __annotations__.update({"remesh_" + name: prop for name, prop in REMESH_PROPERTIES.items()})
    glyph_sparsity: FloatProperty(name="Sparsity", description="Draw glyphs on about one face in this many",
                                  default=1.0, min=1.0, max=1000.0)
    streamline_seeds: IntProperty(name="Seeds", description="About how many streamline seeds",
                                  default=200, min=1, max=100000)


DESIGN_SETTINGS = tuple(DESIGN_PROPERTIES)
REMESH_SETTINGS = tuple(REMESH_PROPERTIES)


def register():
    bpy.utils.register_class(DirectionalSettings)
    bpy.types.Scene.directional = PointerProperty(type=DirectionalSettings)


def unregister():
    del bpy.types.Scene.directional
    bpy.utils.unregister_class(DirectionalSettings)
