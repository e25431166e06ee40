"""Writers of Blender data: result objects, point markers, grease-pencil strokes and colour
attributes. Every result object remembers its source and kind, so running an operator
again replaces its own previous result instead of piling up copies."""

import bpy
import numpy as np

SOURCE_KEY = "directional_source"
KIND_KEY = "directional_kind"


def remove_previous(source, kind):
    """Delete the result objects of this kind made earlier from ``source`` (whatever either
    is called now), and the source's helper collection once it is empty."""
    for ob in [o for o in bpy.data.objects if o.get(SOURCE_KEY) == source and o.get(KIND_KEY) == kind]:
        data = ob.data
        bpy.data.objects.remove(ob, do_unlink=True)
        if data is not None and data.users == 0:
            collection = _data_collection(data)
            if collection is not None:
                collection.remove(data)
    for helpers in [c for c in bpy.data.collections if c.get(SOURCE_KEY) == source]:
        if not helpers.all_objects:
            bpy.data.collections.remove(helpers)


def helper_collection(context, source):
    """The collection of ``source``'s helper objects (singularity markers, glyphs,
    streamlines, grid lines), "<source> Directional" inside the source's collection;
    made when first needed."""
    for collection in bpy.data.collections:
        if collection.get(SOURCE_KEY) == source:
            return collection
    collection = bpy.data.collections.new(source.name + " Directional")
    collection[SOURCE_KEY] = source
    parent = source.users_collection[0] if source.users_collection else context.scene.collection
    parent.children.link(collection)
    return collection


def _data_collection(data):
    if isinstance(data, bpy.types.Mesh):
        return bpy.data.meshes
    if hasattr(bpy.types, "PointCloud") and isinstance(data, bpy.types.PointCloud):
        return bpy.data.pointclouds
    gp = grease_pencil_collection()
    return gp if gp is not None and type(data).__name__ in ("GreasePencil", "GreasePencilv3") else None


def link_result(context, source, kind, data, name, helper=True):
    """A new object holding ``data`` with ``source``'s transform: a helper goes into the
    source's :func:`helper_collection`, a result of its own (a new mesh) beside the
    source, in its collections."""
    ob = bpy.data.objects.new(name, data)
    ob.matrix_world = source.matrix_world.copy()
    ob[SOURCE_KEY] = source  # the object itself, which a rename does not change
    ob[KIND_KEY] = kind
    collections = ((helper_collection(context, source),) if helper else
                   source.users_collection or (context.scene.collection,))
    for c in collections:
        c.objects.link(ob)
    return ob


def make_active(context, ob):
    """Select ``ob`` alone and make it the active object, as Blender does with an object
    an operator adds (where the view layer shows it: not in an excluded collection)."""
    try:
        ob.select_set(True)
    except RuntimeError:  # "not in View Layer": nothing to select it in
        return
    for other in context.selected_objects:
        if other != ob:
            other.select_set(False)
    context.view_layer.objects.active = ob


def match_look(source, mesh):
    """Give a new mesh the source mesh's materials and its shading: smooth where most of
    the source's faces are smooth, flat otherwise."""
    for material in source.materials:
        mesh.materials.append(material)
    flat = source.attributes.get("sharp_face")
    n = len(source.polygons)
    values = np.zeros(n, dtype=bool)
    if flat is not None and flat.domain == 'FACE' and n:
        flat.data.foreach_get("value", values)
    if n and values.mean() > 0.5:
        mesh.shade_flat()
    else:
        mesh.shade_smooth()


def new_mesh(name, V, F=None):
    """A mesh from (n, 3) positions and optional polygons: an (m, k) array (all of one
    size) or a list of (k_i,) index arrays (of any sizes)."""
    mesh = bpy.data.meshes.new(name)
    V = np.ascontiguousarray(V, dtype=np.float32)
    if len(V):
        mesh.vertices.add(len(V))
        mesh.attributes["position"].data.foreach_set("vector", V.ravel())
    if F is not None and len(F):
        if isinstance(F, np.ndarray):
            sizes, corners = np.full(len(F), F.shape[1], dtype=np.int32), F.ravel()
        else:
            sizes = np.array([len(f) for f in F], dtype=np.int32)
            corners = np.concatenate([np.asarray(f) for f in F])
        corners = np.ascontiguousarray(corners, dtype=np.int32)
        mesh.loops.add(len(corners))
        mesh.polygons.add(len(sizes))
        mesh.attributes[".corner_vert"].data.foreach_set("value", corners)
        mesh.polygons.foreach_set("loop_start", (np.cumsum(sizes) - sizes).astype(np.int32))
    mesh.update(calc_edges=True)
    mesh.validate(clean_customdata=False)
    return mesh


def set_point_attribute(mesh, name, kind, values):
    """A POINT attribute from an array with one value (or vector) per vertex."""
    attr = mesh.attributes.get(name)
    if attr is not None:
        mesh.attributes.remove(attr)
    attr = mesh.attributes.new(name, kind, 'POINT')
    field = "value" if kind in ('INT', 'FLOAT') else "vector"
    attr.data.foreach_set(field, np.ascontiguousarray(values).ravel())
    return attr


def set_color_attribute(mesh, name, rgb, domain, make_active=True):
    """A FLOAT_COLOR attribute from (n, 3) RGB on 'POINT' or 'CORNER', shown in the viewport."""
    old = mesh.color_attributes.get(name)
    if old is not None:
        mesh.color_attributes.remove(old)
    attr = mesh.color_attributes.new(name, 'FLOAT_COLOR', domain)
    rgba = np.concatenate([np.asarray(rgb, dtype=np.float32), np.ones((len(rgb), 1), np.float32)], axis=1)
    attr.data.foreach_set("color", rgba.ravel())
    if make_active:
        mesh.color_attributes.active_color = attr
    return attr


def face_values_to_corners(mesh, per_polygon):
    """Repeat per-polygon values (n_poly, ...) to every corner."""
    n_loops = len(mesh.loops)
    totals = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", totals)
    return np.repeat(np.asarray(per_polygon), totals, axis=0)[:n_loops]


# ------------------------------------------------------------------ grease pencil
def grease_pencil_collection():
    """bpy.data's collection of (v3) grease-pencil data: grease_pencils_v3 in 4.5,
    grease_pencils in 5.x."""
    if hasattr(bpy.data, "grease_pencils_v3"):
        return bpy.data.grease_pencils_v3
    if hasattr(bpy.data, "annotations"):
        return bpy.data.grease_pencils
    return None


def new_strokes(name, lines, colors, radius):
    """Grease-pencil (v3) data with one stroke per polyline.

    lines : list of (k, 3) float arrays; colors : (n_lines, 3) RGB; radius : float.
    """
    collection = grease_pencil_collection()
    if collection is None:
        raise RuntimeError("This Blender has no grease-pencil v3 data type.")
    gp = collection.new(name)
    layer = gp.layers.new("Streamlines")
    drawing = layer.frames.new(bpy.context.scene.frame_current).drawing
    sizes = [len(line) for line in lines]
    if not sizes:
        return gp
    drawing.add_strokes(sizes)
    points = np.concatenate(lines).astype(np.float32)
    n = len(points)
    attrs = drawing.attributes
    attrs["position"].data.foreach_set("vector", points.ravel())
    _ensure(attrs, "radius", 'FLOAT', 'POINT').data.foreach_set("value", np.full(n, radius, np.float32))
    _ensure(attrs, "opacity", 'FLOAT', 'POINT').data.foreach_set("value", np.ones(n, np.float32))
    rgba = np.concatenate([np.repeat(np.asarray(colors, np.float32), sizes, axis=0), np.ones((n, 1), np.float32)], 1)
    _ensure(attrs, "vertex_color", 'FLOAT_COLOR', 'POINT').data.foreach_set("color", rgba.ravel())
    material = bpy.data.materials.get("Directional Streamlines")
    if material is None:
        material = bpy.data.materials.new("Directional Streamlines")
        if hasattr(bpy.data.materials, "create_gpencil_data"):
            bpy.data.materials.create_gpencil_data(material)
    gp.materials.append(material)
    return gp


def _ensure(attrs, name, kind, domain):
    attr = attrs.get(name)
    return attr if attr is not None else attrs.new(name, kind, domain)
