import os
import sys

import bpy
import numpy as np
import pytest

from conftest import DATA, MODULE, USER_DIR, arrays, geometry_snapshot, mesh_object, run

OPERATORS = ["design_field", "prescribe_singularity", "show_singularities", "show_glyphs", "trace_streamlines", "show_scalar", "parameterize", "quad_remesh",
             "import_field", "export_field"]


def _suzanne():
    bpy.ops.mesh.primitive_monkey_add()
    return bpy.context.active_object


def _torus():
    bpy.ops.mesh.primitive_torus_add(major_segments=32, minor_segments=12)
    return bpy.context.active_object


def _open_cylinder():
    bpy.ops.mesh.primitive_cylinder_add(vertices=24, end_fill_type='NOTHING')
    ob = bpy.context.active_object
    with bpy.context.temp_override(active_object=ob, object=ob):
        bpy.ops.object.mode_set(mode='EDIT')
        bpy.ops.mesh.select_all(action='SELECT')
        bpy.ops.mesh.subdivide(number_cuts=3)
        bpy.ops.object.mode_set(mode='OBJECT')
    return ob


def _bumpy(core):
    pm = core.read_mesh(os.path.join(DATA, "bumpy.off"))
    return mesh_object("bumpy", pm.V, pm.faces)


MESHES = {"suzanne": _suzanne, "torus": _torus, "open cylinder": _open_cylinder, "bumpy": None}


def _make(name, core):
    return _bumpy(core) if name == "bumpy" else MESHES[name]()


def _results(source, kind):
    return [o for o in bpy.data.objects if o.get("directional_source") == source.name
            and o.get("directional_kind") == kind]


def test_bundled_wheels_are_what_runs(core):
    import scipy

    assert os.path.realpath(scipy.__file__).startswith(os.path.realpath(USER_DIR))
    assert core.__name__ == MODULE + ".core"


def test_operators_are_registered_and_documented():
    for name in OPERATORS:
        op = getattr(bpy.ops.directional, name)
        rna = op.get_rna_type()
        assert rna.identifier == "DIRECTIONAL_OT_" + name
        assert rna.description
        for prop in rna.properties:
            if prop.identifier in ("rna_type", "filepath", "filter_glob", "check_existing", "filename_ext"):
                continue
            assert prop.name and prop.description, f"{name}.{prop.identifier} lacks a name or description"


@pytest.mark.parametrize("mesh_name", sorted(MESHES))
def test_pipeline_on_real_meshes(mesh_name, core):
    ob = _make(mesh_name, core)
    before = geometry_snapshot(ob)
    assert run(bpy.ops.directional.design_field, ob, N=4) == {'FINISHED'}
    me = ob.data
    assert me["directional_field"]["N"] == 4
    assert all(f"directional_field_{k}" in me.attributes for k in range(4))

    # singularities: markers, a vertex attribute, and the Poincare-Hopf sum
    assert run(bpy.ops.directional.show_singularities, ob) == {'FINISHED'}
    per_vertex = np.empty(len(me.vertices), np.int32)
    me.attributes["directional_singularity"].data.foreach_get("value", per_vertex)
    (markers,) = _results(ob, "singularities")
    assert len(markers.data.attributes["index"].data) == np.count_nonzero(per_vertex)
    V, T, P = arrays(ob)
    mesh = core.TriMesh(V, T)
    bundle = core.FaceTangentBundle(mesh)
    vectors = np.stack([[a.vector[:] for a in me.attributes[f"directional_field_{k}"].data] for k in range(4)], 1)
    groups = core.polygon_groups(bundle, P)
    field = core.CartesianField.from_raw(bundle, groups.expand(bundle.to_intrinsic(groups.reference, vectors)))
    matched = core.principal_matching(field)
    assert matched.sing_indices.sum() + matched.boundary_indices.sum() == 4 * mesh.euler_characteristic
    assert per_vertex.sum() == matched.sing_indices.sum()

    # glyphs: three triangles per vector of every face, coloured per corner
    assert run(bpy.ops.directional.show_glyphs, ob) == {'FINISHED'}
    (glyphs,) = _results(ob, "glyphs")
    assert len(glyphs.data.polygons) == 3 * 4 * len(T)
    assert glyphs.data.color_attributes.active_color.domain == 'CORNER'

    # streamlines: one grease-pencil stroke per line
    assert run(bpy.ops.directional.trace_streamlines, ob, seeds=50) == {'FINISHED'}
    (lines,) = _results(ob, "streamlines")
    drawing = lines.data.layers[0].frames[0].drawing
    assert len(drawing.strokes) > 0
    assert all(len(s.points) >= 2 for s in drawing.strokes)

    for quantity in ("INDEX", "CURL", "SMOOTHNESS", "EFFORT"):
        assert run(bpy.ops.directional.show_scalar, ob, quantity=quantity) == {'FINISHED'}
        assert me.color_attributes.active_color.name == "directional_" + quantity.lower()

    # running again replaces its own result
    assert run(bpy.ops.directional.show_glyphs, ob, sparsity=4) == {'FINISHED'}
    assert len(_results(ob, "glyphs")) == 1
    assert geometry_snapshot(ob) == before


def test_quad_field_survives_storage(core):
    """A field designed on quads is stored once per polygon without loss."""
    ob = _torus()
    assert run(bpy.ops.directional.design_field, ob, N=4) == {'FINISHED'}
    V, T, P = arrays(ob)
    mesh = core.TriMesh(V, T)
    bundle = core.FaceTangentBundle(mesh)
    designed = core.power_field(bundle, 4, groups=core.polygon_groups(bundle, P))
    expected = core.principal_matching(designed)
    assert run(bpy.ops.directional.show_singularities, ob) == {'FINISHED'}
    per_vertex = np.empty(len(ob.data.vertices), np.int32)
    ob.data.attributes["directional_singularity"].data.foreach_get("value", per_vertex)
    assert np.array_equal(np.flatnonzero(per_vertex), expected.sing_local_cycles)


def test_directional_files_round_trip(core, tmp_path):
    ob = _bumpy(core)
    assert run(bpy.ops.directional.import_field, ob, filepath=os.path.join(DATA, "bumpy.rawfield")) == {'FINISHED'}
    for fmt in ("RAWFIELD", "SINGS", "MATCHING"):
        path = str(tmp_path / f"out.{fmt.lower()}")
        assert run(bpy.ops.directional.export_field, ob, filepath=path, file_format=fmt) == {'FINISHED'}
    N, vec = core.read_raw_field(str(tmp_path / "out.rawfield"))
    _, ref = core.read_raw_field(os.path.join(DATA, "bumpy.rawfield"))
    np.testing.assert_allclose(vec, ref, atol=2e-6)  # stored as float32
    assert core.read_singularities(str(tmp_path / "out.sings"))[1].tolist() == \
        core.read_singularities(os.path.join(DATA, "bumpy.sings"))[1].tolist()
    N, EF, EV, matching, FE = core.read_matching(str(tmp_path / "out.matching"))
    assert N == 4 and len(EV) == 3 * len(ob.data.polygons) // 2
    assert run(bpy.ops.directional.import_field, ob, filepath=str(tmp_path / "out.matching")) == {'FINISHED'}
    assert "directional_matching" in ob.data.attributes
    assert run(bpy.ops.directional.import_field, ob, filepath=os.path.join(DATA, "bumpy.sings")) == {'FINISHED'}
    (markers,) = _results(ob, "singularities")
    assert len(markers.data.attributes["index"].data) == 8


def _count_objects():
    return len(bpy.data.objects)


@pytest.mark.parametrize("case", ["non-manifold", "empty", "empty selection", "degenerate"])
def test_bad_input_reports_an_error_and_creates_nothing(case):
    if case == "non-manifold":
        ob = mesh_object("fin", [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]],
                         [[0, 1, 2], [1, 0, 3], [0, 1, 4]])
        kwargs, words = {}, "more than two faces"
    elif case == "empty":
        ob = mesh_object("empty", np.zeros((0, 3)), [])
        kwargs, words = {}, "empty"
    elif case == "degenerate":
        ob = mesh_object("flat", [[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]])
        kwargs, words = {}, "zero area"
    else:
        bpy.ops.mesh.primitive_monkey_add()
        ob = bpy.context.active_object
        ob.data.edges.foreach_set("select", np.zeros(len(ob.data.edges), bool))
        kwargs, words = {"align_selected": True}, "No edges are selected"
    n = _count_objects()
    before = geometry_snapshot(ob)
    with pytest.raises(RuntimeError, match=words):
        run(bpy.ops.directional.design_field, ob, **kwargs)
    assert _count_objects() == n
    assert "directional_field" not in ob.data
    assert not [a for a in ob.data.attributes if a.name.startswith("directional")]
    assert geometry_snapshot(ob) == before


def test_operators_refuse_what_they_cannot_work_on():
    empty = bpy.data.objects.new("empty", None)
    bpy.context.scene.collection.objects.link(empty)
    for name in ("design_field", "show_singularities", "show_glyphs"):
        with pytest.raises(RuntimeError, match="poll"):
            run(getattr(bpy.ops.directional, name), empty)
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    with pytest.raises(RuntimeError, match="poll"):  # no field designed yet
        run(bpy.ops.directional.show_glyphs, cube)


def test_prescribed_singularities_are_what_the_field_gets(core):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16)
    ob = bpy.context.active_object
    V, T, P = arrays(ob)
    # four vertices at the ends of the x and y axes, index +2/4 each: 8/4 = N chi
    picks = [int(np.argmax(V[:, 0])), int(np.argmin(V[:, 0])), int(np.argmax(V[:, 1])), int(np.argmin(V[:, 1]))]
    select = np.zeros(len(V), bool)
    select[picks] = True
    ob.data.vertices.foreach_set("select", select)
    assert run(bpy.ops.directional.prescribe_singularity, ob, action='SET', index=2) == {'FINISHED'}
    assert run(bpy.ops.directional.design_field, ob, method='INDEX_PRESCRIPTION', N=4) == {'FINISHED'}
    assert run(bpy.ops.directional.show_singularities, ob) == {'FINISHED'}
    got = np.empty(len(V), np.int32)
    ob.data.attributes["directional_singularity"].data.foreach_get("value", got)
    assert sorted(np.flatnonzero(got)) == sorted(picks) and set(got[picks]) == {2}
    # moving one singularity, then removing one breaks Poincare-Hopf: a clear error
    select[:] = False
    select[[picks[0], picks[0] + 3]] = True
    ob.data.vertices.foreach_set("select", select)
    assert run(bpy.ops.directional.prescribe_singularity, ob, action='MOVE') == {'FINISHED'}
    prescribed = np.empty(len(V), np.int32)
    ob.data.attributes["directional_prescribed"].data.foreach_get("value", prescribed)
    assert prescribed[picks[0]] == 0 and prescribed[picks[0] + 3] == 2
    select[:] = False
    select[picks[1]] = True
    ob.data.vertices.foreach_set("select", select)
    assert run(bpy.ops.directional.prescribe_singularity, ob, action='REMOVE') == {'FINISHED'}
    with pytest.raises(RuntimeError, match="Poincare-Hopf"):
        run(bpy.ops.directional.design_field, ob, method='INDEX_PRESCRIPTION', N=4)
    ob.data.vertices.foreach_set("select", np.zeros(len(V), bool))
    with pytest.raises(RuntimeError, match="No vertices are selected"):
        run(bpy.ops.directional.prescribe_singularity, ob, action='SET', index=1)


@pytest.mark.parametrize("mesh_name", ["torus", "suzanne"])
def test_seamless_uv_layer(mesh_name, core):
    ob = _make(mesh_name, core)
    before = geometry_snapshot(ob)
    layers_before = [l.name for l in ob.data.uv_layers]
    assert run(bpy.ops.directional.design_field, ob, N=4) == {'FINISHED'}
    assert run(bpy.ops.directional.parameterize, ob, spacing=2.0, pack=True) == {'FINISHED'}
    me = ob.data
    assert [l.name for l in me.uv_layers][:len(layers_before)] == layers_before
    uv = np.empty(2 * len(me.loops), np.float32)
    me.uv_layers["Directional Seamless"].uv.foreach_get("vector", uv)
    uv = uv.reshape(-1, 2).astype(float)
    packed = np.empty(2 * len(me.loops), np.float32)
    me.uv_layers["Directional Packed"].uv.foreach_get("vector", packed)
    assert packed.min() >= 0 and packed.max() <= 1
    # across every edge, the UVs of the two sides differ by a grid symmetry:
    # a rotation by a multiple of 90 degrees plus an integer translation
    corner_vert = np.empty(len(me.loops), np.int32)
    me.attributes[".corner_vert"].data.foreach_get("value", corner_vert)
    starts = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_start", starts)
    totals = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_total", totals)
    sides = {}
    for p, (s, t) in enumerate(zip(starts, totals)):
        loops = list(range(s, s + t))
        for i in range(t):
            a, b = loops[i], loops[(i + 1) % t]
            key = tuple(sorted((corner_vert[a], corner_vert[b])))
            ends = {corner_vert[a]: uv[a], corner_vert[b]: uv[b]}
            sides.setdefault(key, []).append(ends)
    rotations = [np.array([[1, 0], [0, 1]]), np.array([[0, -1], [1, 0]]), np.array([[-1, 0], [0, -1]]),
                 np.array([[0, 1], [-1, 0]])]
    jumps = 0
    for (va, vb), pair in sides.items():
        if len(pair) != 2:
            continue
        x, y = pair
        d_x, d_y = x[vb] - x[va], y[vb] - y[va]
        if np.allclose(x[va], y[va], atol=1e-4) and np.allclose(x[vb], y[vb], atol=1e-4):
            continue
        jumps += 1
        R = min(rotations, key=lambda R: np.abs(R @ d_x - d_y).max())
        assert np.abs(R @ d_x - d_y).max() < 1e-3  # float32 UVs
        t = y[va] - R @ x[va]
        assert np.abs(t - np.rint(t)).max() < 1e-3
    assert jumps > 0
    assert geometry_snapshot(ob) == before


def test_curvature_alignment_on_a_torus(core):
    ob = _torus()
    assert run(bpy.ops.directional.design_field, ob, N=4, align_curvature=True, curvature_weight=1.0,
               align_boundary=False, align_sharp=False) == {'FINISHED'}
    assert run(bpy.ops.directional.show_singularities, ob) == {'FINISHED'}
    per_vertex = np.empty(len(ob.data.vertices), np.int32)
    ob.data.attributes["directional_singularity"].data.foreach_get("value", per_vertex)
    assert not per_vertex.any()  # the principal directions of a torus comb without singularities


def test_quad_remesh_makes_a_new_quad_object(core):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24)
    ob = bpy.context.active_object
    before = geometry_snapshot(ob)
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=500) == {'FINISHED'}
    (quads,) = _results(ob, "quad_remesh")
    me = quads.data
    sizes = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_total", sizes)
    assert np.mean(sizes == 4) > 0.95 and 250 < len(sizes) < 1000
    V, T, _ = arrays(quads)
    out = core.TriMesh(V, T)
    assert out.euler_characteristic == 2 and not out.boundary_loops
    assert geometry_snapshot(ob) == before
    # again: replaces its own result
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=300) == {'FINISHED'}
    assert len(_results(ob, "quad_remesh")) == 1
