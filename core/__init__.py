"""Directional-field processing on triangle meshes, with numpy and scipy only.

The numerical core of Directional Fields for Blender. It imports no Blender module
and refers to its own modules only relatively, so it runs bundled inside the
extension and standalone in scripts and tests. Array conventions are stated in
:mod:`.trimesh` and :mod:`.tangent_bundle`.
"""

from .alignment import dihedral_angles, edge_constraints, sharp_edges, stroke_constraints
from .combing import CutMesh, combing, cut_graph, cut_mesh_with_field_singularities, cut_mesh_with_singularities
from .conjugate import ConjugateField, closest_conjugate_pair, conjugacy_error, conjugate_field
from .curl_reduction import CurlReducer, CurlReduction, polycurl, reduce_curl
from .curvature import PrincipalCurvature, principal_curvature, shape_operator
from .errors import (
    DegenerateFaceError,
    DirectionalError,
    FieldError,
    FileFormatError,
    MeshError,
    NonManifoldError,
    NonOrientableError,
    OrientationError,
    SettingsError,
    SingularSystemError,
    UnsupportedError,
)
from .field import CartesianField
from .field_design import DesignedField, alignment_constraints, design_field, merge_constraints
from .field_editing import FieldEditSession, SingularityEditSession
from .frame_field import FrameField, frame_field
from .field_io import (
    read_dmat,
    read_matching,
    read_raw_field,
    read_singularities,
    write_matching,
    write_raw_field,
    write_singularities,
)
from .matching import curl, curl_matching, effort_to_indices, principal_matching, with_matching
from .cone_splitting import split_cones
from .decimation import Decimation, decimate
from .hodge import (
    HodgeDecomposition,
    HodgeSolver,
    curl_across_edges,
    divergence,
    harmonic_basis,
    hodge_decomposition,
)
from .index_prescription import (
    IndexPrescription,
    IndexPrescriptionSolver,
    index_prescription,
    singularity_cycle_indices,
)
from .isoline_mesh import IsolineMesh, line_families, mesh_isolines
from .isolines import isoline_polylines
from .validity import SurfaceCheck, check_surface, surface_problems
from .mesh_io import PolygonMesh, read_mesh, write_mesh
from .mesh_repair import MeshRepair, repair_mesh
from .miq import MixedIntegerField, mixed_integer_field, rosy_smoothness
from .picking import ray_hit
from .polyvector import PolyVectorSolver, polyvector_field
from .polygon_groups import PolygonGroups, polygon_groups
from .power_field import (
    PowerFieldSolver,
    connection_laplacian,
    power_field,
    rayleigh_quotient,
    smoothness_energy,
    unit_power_field,
)
from .quality import MeshQuality, irregular_vertices, mesh_quality
from .quad_density import chord_density, curvature_density, quad_density
from .remesh import QuadRemesh, RemeshTuning, quad_remesh
from .representations import (
    polyvector_to_raw,
    power_to_raw,
    raw_to_polyvector,
    raw_to_power,
    rotation_to_raw,
)
from .sampling import poisson_disk_select, sample_poisson_disk, sample_uniform
from .robust_integration import RobustIntegration, robust_seamless_integration
from .seam_lattice import SeamConditions
from .seamless import (
    SeamlessIntegration,
    SeamlessIntegrator,
    seamless_integration,
    sign_symmetry,
    triangular_symmetry,
)
from .streamlines import Streamlines, trace_streamlines
from .surface_search import closest_faces_and_points, closest_points
from .subdivision import SubdividedField, loop_matrix, subdivide_field, subdivide_integration
from .symmetry import MirrorSymmetry, mirror_symmetry, symmetric_power_field
from .tangent_bundle import FaceTangentBundle, TangentBundle
from .trimesh import TriMesh
from .vertex_bundle import VertexTangentBundle
from .vertex_placement import VertexPlacement, place_vertices, square_up
from .visual import (
    colormap_names,
    direction_colors,
    glyph_mesh,
    glyph_spaces,
    line_segments,
    scalar_colors,
    singularity_colors,
)

__version__ = "0.1.0"
