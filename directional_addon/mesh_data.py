"""Moving meshes and fields between Blender and the core's arrays.

Meshes are read through the attribute API in bulk (``foreach_get`` into buffers of the
attribute's own dtype). Polygons are triangulated by Blender's loop triangles; every
triangle keeps the index of its polygon so results can be written per polygon.

A designed field is stored on the mesh itself so that it survives saving the .blend
and later operators reuse it: N face-domain FLOAT_VECTOR attributes
``directional_field_0 .. N-1`` (extrinsic vectors, in object space, of the polygon's
first triangle), and the ID property ``mesh["directional_field"] = {"N": ..., "method": ...}``.
Fields are designed with the triangles of a polygon tied by parallel transport, so one
vector set per polygon stores them exactly.
"""

from contextlib import contextmanager

import bpy
import numpy as np

FIELD_PREFIX = "directional_field_"
FIELD_PROPERTY = "directional_field"
PRESCRIBED = "directional_prescribed"  # INT vertex attribute: prescribed index numerators


class BlenderMeshError(Exception):
    """The object cannot be read as a mesh (shown to the user as an error report)."""


def read_mesh(obj, depsgraph=None, evaluated=False, marked_sharp=False, marks=False):
    """Arrays of a mesh object, in object space.

    Returns
    -------
    V : (nV, 3) float64
    F : (nT, 3) int64, loop triangles.
    triangle_polygon : (nT,) int64, polygon of every triangle.
    sharp : (s, 2) int64, with ``marked_sharp`` only
        The end points of the edges marked sharp (of the mesh as evaluated, with
        ``evaluated``: the modifiers carry the marks onto the edges they make).
    seams : (m, 2) int64, with ``marks`` only
        The end points of the edges marked as UV seams, likewise.
    triangle_material : (nT,) int64, with ``marks`` only
        The material slot of every triangle's polygon.
    """
    if obj is None or obj.type != 'MESH':
        raise BlenderMeshError("The active object is not a mesh.")
    if obj.mode == 'EDIT':
        obj.update_from_editmode()
    if evaluated:
        if depsgraph is None:
            raise BlenderMeshError("Evaluating modifiers needs a depsgraph.")
        owner = obj.evaluated_get(depsgraph)
        mesh = owner.to_mesh()
    else:
        owner, mesh = None, obj.data
    try:
        n_v = len(mesh.vertices)
        positions = np.empty(3 * n_v, dtype=np.float32)
        if n_v:
            mesh.attributes["position"].data.foreach_get("vector", positions)
        mesh.calc_loop_triangles()
        n_t = len(mesh.loop_triangles)
        tris = np.empty(3 * n_t, dtype=np.int32)
        poly = np.empty(n_t, dtype=np.int32)
        mesh.loop_triangles.foreach_get("vertices", tris)
        mesh.loop_triangles.foreach_get("polygon_index", poly)
        sharp = edge_vertices(mesh)[edge_flags(mesh, "sharp_edge")] if marked_sharp else None
        if marks:
            seams = edge_vertices(mesh)[edge_flags(mesh, "use_seam")]
            material = np.zeros(len(mesh.polygons), dtype=np.int32)
            mesh.polygons.foreach_get("material_index", material)
            triangle_material = material.astype(np.int64)[poly]
    finally:
        if owner is not None:
            owner.to_mesh_clear()
    arrays = (positions.reshape(-1, 3).astype(np.float64), tris.reshape(-1, 3).astype(np.int64), poly.astype(np.int64))
    arrays += (sharp,) if marked_sharp else ()
    return arrays + (seams, triangle_material) if marks else arrays


def stretch(obj):
    """(3, 3) float64 the object's stretch: the symmetric factor S of its transform's linear
    part R S (R a rotation), so that the mesh's shape in the world is that of S @ v.
    A multiple of the identity when the object is scaled the same along every axis."""
    linear = np.array(obj.matrix_world.to_3x3(), dtype=np.float64)
    _, sigma, vt = np.linalg.svd(linear)
    return vt.T @ np.diag(sigma) @ vt


def core_mesh(core, V, F, triangle_polygon):
    """core.TriMesh of a mesh's triangles (see :func:`read_mesh`); an error naming faces
    names Blender's polygons instead of the triangles."""
    try:
        return core.TriMesh(V, F)
    except core.MeshError as error:
        if error.faces is None:
            raise
        raise error.with_faces(np.unique(triangle_polygon[error.faces])) from None


@contextmanager
def object_mode(ob):
    """Leave edit mode while data is written (edit mode would discard it on exit)."""
    editing = ob is not None and ob.mode == 'EDIT'
    if editing:
        ob.update_from_editmode()
        with bpy.context.temp_override(active_object=ob, object=ob):
            bpy.ops.object.mode_set(mode='OBJECT')
    try:
        yield
    finally:
        if editing:
            with bpy.context.temp_override(active_object=ob, object=ob):
                bpy.ops.object.mode_set(mode='EDIT')


def vertex_selection(mesh):
    """(nV,) bool selected vertices."""
    out = np.zeros(len(mesh.vertices), dtype=bool)
    mesh.vertices.foreach_get("select", out)
    return out


def prescribed_indices(mesh):
    """(nV,) int32 prescribed index numerators (zeros without the attribute)."""
    out = np.zeros(len(mesh.vertices), dtype=np.int32)
    attr = mesh.attributes.get(PRESCRIBED)
    if attr is not None and attr.domain == 'POINT' and attr.data_type == 'INT':
        attr.data.foreach_get("value", out)
    return out


def edge_flags(mesh, name):
    """(nEdges,) bool of a Blender edge flag: 'select', 'use_seam' or the 'sharp_edge' attribute."""
    n = len(mesh.edges)
    if name == "sharp_edge":
        attr = mesh.attributes.get("sharp_edge")
        out = np.zeros(n, dtype=bool)
        if attr is not None and attr.domain == 'EDGE':
            attr.data.foreach_get("value", out)
        return out
    out = np.zeros(n, dtype=bool)
    mesh.edges.foreach_get(name, out)
    return out


def edge_vertices(mesh):
    """(nE, 2) int64 the end points of every Blender edge."""
    ev = np.empty(2 * len(mesh.edges), dtype=np.int32)
    mesh.edges.foreach_get("vertices", ev)
    return ev.reshape(-1, 2).astype(np.int64)


def match_edges(EV_from, EV_to, n_vertices):
    """(len(EV_to),) int64 the row of ``EV_from`` ((m, 2) int64) with the same end points
    as every row of ``EV_to``, -1 where there is none (edges matched by end points, in
    either direction)."""
    def keys(EV):
        EV = np.asarray(EV, dtype=np.int64).reshape(-1, 2)
        return EV.min(axis=1) * n_vertices + EV.max(axis=1)

    source, target = keys(EV_from), keys(EV_to)
    if not len(source):
        return np.full(len(target), -1, dtype=np.int64)
    order = np.argsort(source, kind="stable")
    at = order[np.minimum(np.searchsorted(source[order], target), len(source) - 1)]
    return np.where(source[at] == target, at, -1)


def blender_edges_to_core(mesh, trimesh, flags):
    """Map a per-Blender-edge bool array onto the core mesh's edges (by end points)."""
    blender = match_edges(edge_vertices(mesh), trimesh.EV, len(trimesh.V))
    return (blender >= 0) & np.asarray(flags, dtype=bool)[np.maximum(blender, 0)]


def core_edges_to_blender(mesh, trimesh, flags):
    """Map a per-core-edge bool array ((nE,) of the TriMesh) onto the Blender mesh's edges."""
    core = match_edges(trimesh.EV, edge_vertices(mesh), len(trimesh.V))
    return (core >= 0) & np.asarray(flags, dtype=bool)[np.maximum(core, 0)]


def store_field(mesh, vectors, triangle_polygon, method):
    """Write a field (nT, N, 3) float onto the mesh as face attributes (replacing any older one)."""
    clear_field(mesh)
    n_poly = len(mesh.polygons)
    N = vectors.shape[1]
    _, first = np.unique(triangle_polygon, return_index=True)
    per_polygon = np.zeros((n_poly, N, 3), dtype=np.float32)
    per_polygon[triangle_polygon[first]] = vectors[first]
    for k in range(N):
        attr = mesh.attributes.new(FIELD_PREFIX + str(k), 'FLOAT_VECTOR', 'FACE')
        attr.data.foreach_set("vector", np.ascontiguousarray(per_polygon[:, k]).ravel())
    mesh[FIELD_PROPERTY] = {"N": int(N), "method": str(method)}


def clear_field(mesh):
    # names first: removing an attribute invalidates Python references to the others
    for name in [a.name for a in mesh.attributes if a.name.startswith(FIELD_PREFIX)]:
        mesh.attributes.remove(mesh.attributes[name])
    if FIELD_PROPERTY in mesh:
        del mesh[FIELD_PROPERTY]


def has_field(mesh):
    return FIELD_PROPERTY in mesh and all(
        FIELD_PREFIX + str(k) in mesh.attributes for k in range(int(mesh[FIELD_PROPERTY]["N"]))
    )


def load_field(mesh):
    """The stored field: (n_polygons, N, 3) float64 extrinsic vectors per polygon, and N.

    The vectors are those of each polygon's first triangle; the other triangles of the
    polygon carry them by parallel transport (``core.polygon_groups``)."""
    if not has_field(mesh):
        raise BlenderMeshError("The mesh has no directional field yet: design one first (Directional > Field).")
    N = int(mesh[FIELD_PROPERTY]["N"])
    n_poly = len(mesh.polygons)
    buf = np.empty(3 * n_poly, dtype=np.float32)
    per_polygon = np.empty((n_poly, N, 3))
    for k in range(N):
        mesh.attributes[FIELD_PREFIX + str(k)].data.foreach_get("vector", buf)
        per_polygon[:, k] = buf.reshape(-1, 3)
    return per_polygon, N
