import math
import os
from types import SimpleNamespace

import bpy
import numpy as np
import pytest

from conftest import DATA, MODULE, USER_DIR, arrays, geometry_snapshot, mesh_object, run

OPERATORS = ["design_field", "prescribe_singularity", "show_singularities", "show_glyphs", "trace_streamlines", "show_scalar", "parameterize", "quad_remesh", "edit_field",
             "import_field", "import_off", "export_field"]


def _suzanne(levels=0):
    """Blender's Suzanne, subdivided ``levels`` times (the modifier applied)."""
    bpy.ops.mesh.primitive_monkey_add()
    ob = bpy.context.active_object
    if levels:
        mod = ob.modifiers.new("sub", 'SUBSURF')
        mod.levels = levels
        with bpy.context.temp_override(active_object=ob, object=ob):
            bpy.ops.object.modifier_apply(modifier=mod.name)
    return ob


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
    return [o for o in bpy.data.objects if o.get("directional_source") == source
            and o.get("directional_kind") == kind]


def test_bundled_wheels_are_what_runs(core):
    import scipy

    assert os.path.realpath(scipy.__file__).startswith(os.path.realpath(USER_DIR))
    assert core.__name__ == MODULE + ".core"


def test_a_package_with_wheels_for_another_python_says_so_at_register(extension, tmp_path):
    """The wheels a package bundles are checked against the running Python before anything
    registers (simulated: a wheel folder of the other Python's scipy)."""
    check = extension.directional_addon.wheel_mismatch
    assert check() is None  # the installed package is this Python's
    (tmp_path / "scipy-1.17.1-cp313-cp313-manylinux_2_28_x86_64.whl").write_bytes(b"")
    assert check(str(tmp_path), (3, 13)) is None
    message = check(str(tmp_path), (3, 11))
    assert "Python 3.13" in message and "runs Python 3.11" in message and "-py311-" in message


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


class _RecordingLayout:
    """Stands in for the UILayout a panel draws into: every property it shows must exist
    on its data, and every operator button keeps the settings it was given."""

    def __init__(self):
        self.shown, self.buttons = [], []

    def prop(self, data, name, **_):
        assert hasattr(data, name), name
        self.shown.append(name)

    def prop_search(self, data, name, *_, **__):
        self.prop(data, name)

    def operator(self, idname, **_):
        button = SimpleNamespace(idname=idname)
        self.buttons.append(button)
        return button

    def operator_menu_enum(self, idname, *_, **__):
        return self.operator(idname)

    def __getattr__(self, name):  # row, column, label, separator...: a layout again, or nothing
        return lambda *_, **__: self


def test_quad_remesh_comes_first_and_is_in_the_object_menu(extension):
    """The Quad Remesh panel is the first of the Directional tab and passes every one of its
    settings (and the shared symmetry and guides) to the operator; the Object menu (and
    so F3) has the operator; the field panels follow."""
    panels = extension.directional_addon.panels
    tab = [cls for cls in panels.classes if not getattr(cls, "bl_parent_id", "")]
    assert tab[0] is panels.VIEW3D_PT_directional_remesh
    assert [cls.bl_order for cls in tab] == sorted(cls.bl_order for cls in tab) and len({c.bl_order for c in tab}) == 5
    layout = _RecordingLayout()
    panels.VIEW3D_PT_directional_remesh.draw(SimpleNamespace(layout=layout), bpy.context)
    (button,) = layout.buttons
    assert button.idname == "directional.quad_remesh"
    operator_settings = {p.identifier for p in bpy.ops.directional.quad_remesh.get_rna_type().properties} - {"rna_type"}
    assert set(vars(button)) - {"idname"} == operator_settings
    assert {"remesh_target_faces", "symmetry", "remesh_use_sharp", "remesh_hide_original"} <= set(layout.shown)
    header = SimpleNamespace(popovers=[], popover=lambda **kwargs: header.popovers.append(kwargs))
    panels.VIEW3D_PT_directional_remesh.draw_header_preset(SimpleNamespace(layout=header), bpy.context)
    assert [p["panel"] for p in header.popovers] == ["DIRECTIONAL_PT_remesh_presets"]  # the preset button
    advanced = _RecordingLayout()
    panels.VIEW3D_PT_directional_remesh_advanced.draw(SimpleNamespace(layout=advanced), bpy.context)
    assert advanced.shown and not advanced.buttons
    menu = _RecordingLayout()
    for draw in bpy.types.VIEW3D_MT_object.draw._draw_funcs:
        if draw.__module__.startswith(MODULE):
            draw(SimpleNamespace(layout=menu), bpy.context)
    assert [b.idname for b in menu.buttons] == ["directional.quad_remesh"]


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
    markers = _results(ob, "singularities")  # none for a field without singularities (the open cylinder's)
    assert [len(m.data.attributes["index"].data) for m in markers] == (
        [np.count_nonzero(per_vertex)] if per_vertex.any() else [])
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

    for quantity in ("INDEX", "CURL", "SMOOTHNESS", "EFFORT", "POLYCURL", "CONJUGACY"):
        assert run(bpy.ops.directional.show_scalar, ob, quantity=quantity) == {'FINISHED'}
        assert me.color_attributes.active_color.name == "directional_" + quantity.lower()

    # running again replaces its own result
    assert run(bpy.ops.directional.show_glyphs, ob, sparsity=4) == {'FINISHED'}
    assert len(_results(ob, "glyphs")) == 1
    assert geometry_snapshot(ob) == before

    # the helpers are in the source's own collection inside the source's, nothing beside it
    helpers = [c for c in bpy.data.collections if c.get("directional_source") == ob]
    assert len(helpers) == 1 and helpers[0].name == ob.name + " Directional"
    assert helpers[0].name in ob.users_collection[0].children
    assert {o.name for o in helpers[0].objects} == {o.name for o in _results(ob, "glyphs") + _results(ob, "streamlines")
                                                   + _results(ob, "singularities")}
    assert [o.name for o in ob.users_collection[0].objects] == [ob.name]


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


def test_off_import_makes_the_mesh_with_the_field_beside_it(core, tmp_path):
    """File > Import > OFF: bumpy.off becomes an active mesh object with the file's vertices
    and faces, and bumpy.rawfield beside it its stored field; a broken file is refused
    with its name and line, and nothing is made."""
    import shutil

    for name in ("bumpy.off", "bumpy.rawfield"):
        shutil.copy(os.path.join(DATA, name), tmp_path / name)
    assert bpy.ops.directional.import_off(filepath=str(tmp_path / "bumpy.off")) == {'FINISHED'}
    ob = bpy.context.view_layer.objects.active
    read = core.read_mesh(os.path.join(DATA, "bumpy.off"))
    V, T, _ = arrays(ob)
    np.testing.assert_allclose(V, read.V, atol=1e-5)
    np.testing.assert_array_equal(T, read.F)
    assert ob.select_get() and ob.data["directional_field"]["N"] == 4
    _, vectors = core.read_raw_field(os.path.join(DATA, "bumpy.rawfield"))
    stored = np.empty(3 * len(T), np.float32)
    ob.data.attributes["directional_field_0"].data.foreach_get("vector", stored)
    np.testing.assert_allclose(stored.reshape(-1, 3), vectors[:, 0], atol=1e-6)
    (tmp_path / "broken.off").write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
    counts = len(bpy.data.objects), len(bpy.data.meshes)
    with pytest.raises(RuntimeError, match="broken.off"):
        bpy.ops.directional.import_off(filepath=str(tmp_path / "broken.off"))
    assert (len(bpy.data.objects), len(bpy.data.meshes)) == counts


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


BAD_MESHES = ["non-manifold", "empty", "degenerate", "moebius", "bow tie"]


@pytest.mark.parametrize("case, operator", [(case, op) for case in BAD_MESHES for op in ("design_field", "quad_remesh")]
                         + [("empty selection", "design_field")])
def test_bad_input_reports_an_error_and_creates_nothing(case, operator):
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
    elif case == "moebius":
        k = 16
        t = np.linspace(0, 2 * np.pi, k, endpoint=False)
        ring = np.c_[np.cos(t), np.sin(t), np.zeros(k)]
        twist = np.c_[np.cos(t / 2) * np.cos(t), np.cos(t / 2) * np.sin(t), np.sin(t / 2)]
        quads = [[i, k + i, k + (i + 1) % k, (i + 1) % k] if i < k - 1 else [i, k + i, 0, k] for i in range(k)]
        ob = mesh_object("moebius", np.r_[ring + 0.3 * twist, ring - 0.3 * twist], quads)
        kwargs, words = {}, "not orientable|opposite orientations"
    elif case == "bow tie":
        ob = mesh_object("bowtie", [[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], [[0, 1, 2], [0, 3, 4]])
        kwargs, words = {}, "non-manifold"
    else:
        bpy.ops.mesh.primitive_monkey_add()
        ob = bpy.context.active_object
        ob.data.edges.foreach_set("select", np.zeros(len(ob.data.edges), bool))
        kwargs, words = {"align_selected": True}, "No edges are selected"
    if operator == "quad_remesh":
        kwargs = {"target_faces": 100}
    n = _count_objects()
    before = geometry_snapshot(ob)
    with pytest.raises(RuntimeError, match=words) as error:
        run(getattr(bpy.ops.directional, operator), ob, **kwargs)
    assert "Traceback" not in str(error.value) and len(str(error.value).splitlines()) == 1
    assert _count_objects() == n
    assert "directional_field" not in ob.data
    assert not [a for a in ob.data.attributes if a.name.startswith("directional")]
    assert geometry_snapshot(ob) == before


def _awkward(case):
    """Valid but awkward meshes of the core's bad-input corpus, as Blender objects."""
    rng = np.random.default_rng(0)
    if case == "loose vertices":
        bpy.ops.mesh.primitive_uv_sphere_add()
        ob = bpy.context.active_object
        ob.data.vertices.add(12)
        ob.data.vertices.foreach_set("co", np.r_[np.array([v.co[:] for v in ob.data.vertices[:-12]]),
                                                 rng.normal(size=(12, 3))].ravel())
        return ob
    if case == "two triangles":
        return mesh_object("square", [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    if case == "a soup of triangles":
        V = (rng.uniform(-5, 5, (10, 1, 3)) + rng.normal(size=(10, 3, 3))).reshape(-1, 3)
        return mesh_object("soup", V, np.arange(30).reshape(-1, 3))
    bpy.ops.mesh.primitive_uv_sphere_add()  # a sphere beside one 1000 times smaller
    big = bpy.context.active_object
    V, T, _ = arrays(big)
    bpy.data.objects.remove(big)
    return mesh_object("pair", np.r_[V, 1e-3 * V + 5.0], np.r_[T, T + len(V)])


@pytest.mark.parametrize("case", ["loose vertices", "two triangles", "a soup of triangles", "a sphere and a speck"])
def test_awkward_meshes_remesh_to_valid_surfaces_of_every_part(case, core):
    ob = _awkward(case)
    before = geometry_snapshot(ob)
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=200) == {'FINISHED'}
    assert geometry_snapshot(ob) == before
    (quads,) = _results(ob, "quad_remesh")
    V, T, _ = arrays(quads)
    out, source = core.TriMesh(V, T), core.TriMesh(*arrays(ob)[:2])
    assert out.n_components == source.n_components
    assert sorted(out.component_euler_characteristics()) == sorted(source.component_euler_characteristics())


def test_a_fault_of_the_add_on_is_reported_in_one_line_without_a_traceback(core, monkeypatch, capsys):
    def broken(*_, **__):
        raise ValueError("an internal fault\nwith a second line")

    monkeypatch.setattr(core, "quad_remesh", broken)
    bpy.ops.mesh.primitive_uv_sphere_add()
    ob = bpy.context.active_object
    n, before = _count_objects(), geometry_snapshot(ob)
    with pytest.raises(RuntimeError) as error:
        run(bpy.ops.directional.quad_remesh, ob, target_faces=100)
    report = str(error.value)
    assert "Quad Remesh failed unexpectedly (ValueError: an internal fault)" in report and "system console" in report
    assert "Traceback" not in report and len(report.strip().splitlines()) == 1
    assert "Traceback" in capsys.readouterr().err  # the details, for a bug report
    assert _count_objects() == n and geometry_snapshot(ob) == before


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


def _sphere_with_prescribed_cones():
    """A UV sphere whose field has four singularities of index +2/4 prescribed (8/4 = N chi)
    at the ends of its x and y axes: (object, the vertices, the selection array)."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16)
    ob = bpy.context.active_object
    V, _, _ = arrays(ob)
    picks = [int(np.argmax(V[:, 0])), int(np.argmin(V[:, 0])), int(np.argmax(V[:, 1])), int(np.argmin(V[:, 1]))]
    select = np.zeros(len(V), bool)
    select[picks] = True
    ob.data.vertices.foreach_set("select", select)
    assert run(bpy.ops.directional.prescribe_singularity, ob, action='SET', index=2) == {'FINISHED'}
    assert run(bpy.ops.directional.design_field, ob, method='INDEX_PRESCRIPTION', N=4) == {'FINISHED'}
    return ob, picks, select


def test_prescribed_singularities_are_what_the_field_gets(core):
    ob, picks, select = _sphere_with_prescribed_cones()
    V, T, P = arrays(ob)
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


def _edge_loops(me):
    """The loops' vertices (n_loops,), and {(va, vb) sorted: [(loop, next loop) of every
    polygon side on that edge]}."""
    corner_vert = np.empty(len(me.loops), np.int32)
    me.attributes[".corner_vert"].data.foreach_get("value", corner_vert)
    starts = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_start", starts)
    totals = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_total", totals)
    sides = {}
    for s, t in zip(starts, totals):
        for i in range(t):
            a, b = s + i, s + (i + 1) % t
            sides.setdefault(tuple(sorted((corner_vert[a], corner_vert[b]))), []).append((a, b))
    return corner_vert, sides


@pytest.mark.parametrize("mesh_name", ["torus", "suzanne"])
def test_seamless_uv_layer(mesh_name, core):
    ob = _make(mesh_name, core)
    before = geometry_snapshot(ob)
    layers_before = [l.name for l in ob.data.uv_layers]
    assert run(bpy.ops.directional.design_field, ob, N=4) == {'FINISHED'}
    assert run(bpy.ops.directional.parameterize, ob, spacing=2.0, pack=True, isolines=True,
               mark_seams=True) == {'FINISHED'}
    me = ob.data
    ev = np.empty(2 * len(me.edges), np.int32)
    me.edges.foreach_get("vertices", ev)
    seam = np.empty(len(me.edges), bool)
    me.edges.foreach_get("use_seam", seam)
    marked = {tuple(sorted(e)) for e in ev.reshape(-1, 2)[seam].tolist()}
    # the grid lines as strokes: many, each with two or more points
    (isolines,) = _results(ob, "isolines")
    strokes = isolines.data.layers[0].frames[0].drawing.strokes
    assert len(strokes) > 10 and all(len(s.points) >= 2 for s in strokes)
    assert [l.name for l in me.uv_layers][:len(layers_before)] == layers_before
    uv = np.empty(2 * len(me.loops), np.float32)
    me.uv_layers["Directional Seamless"].uv.foreach_get("vector", uv)
    uv = uv.reshape(-1, 2).astype(float)
    packed = np.empty(2 * len(me.loops), np.float32)
    me.uv_layers["Directional Packed"].uv.foreach_get("vector", packed)
    assert packed.min() >= 0 and packed.max() <= 1
    # across every edge, the UVs of the two sides differ by a grid symmetry:
    # a rotation by a multiple of 90 degrees plus an integer translation
    corner_vert, edge_loops = _edge_loops(me)
    sides = {key: [{corner_vert[a]: uv[a], corner_vert[b]: uv[b]} for a, b in loops]
             for key, loops in edge_loops.items()}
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
        assert (va, vb) in marked  # the UVs jump only across the cut, which is marked as seams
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


def _scan_like_sphere():
    """A UV sphere as a scan might come: a fin on one edge (non-manifold), 40 faces turned
    inside out, a duplicate face, a floating speck and loose vertices."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16)
    sphere = bpy.context.active_object
    V, T, _ = arrays(sphere)
    bpy.data.objects.remove(sphere)
    T = T.copy()
    T[::13][:40] = T[::13][:40, ::-1]
    n = len(V)
    extra_V = [(V[T[100, 0]] + V[T[100, 1]]) / 2 + [0.0, 0.0, 0.3], [5, 5, 5], [5.01, 5, 5], [5, 5.01, 5]]
    extra_V += [[-3.0, -3.0, i] for i in range(5)]
    faces = list(T) + [T[7][[1, 2, 0]]] + [[T[100, 0], T[100, 1], n], [n + 1, n + 2, n + 3]]
    return mesh_object("scan", np.concatenate([V, extra_V]), faces)


def test_quad_remesh_repairs_a_scan_when_asked_and_says_so_when_not(core):
    ob = _scan_like_sphere()
    before, n = geometry_snapshot(ob), _count_objects()
    with pytest.raises(RuntimeError, match="more than two faces.*turn on Repair Mesh"):
        run(bpy.ops.directional.quad_remesh, ob, target_faces=400)
    assert _count_objects() == n and geometry_snapshot(ob) == before
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=400, repair_mesh=True) == {'FINISHED'}
    assert geometry_snapshot(ob) == before
    (quads,) = _results(ob, "quad_remesh")
    V, T, _ = arrays(quads)
    out = core.TriMesh(V, T)  # a manifold, consistently oriented: the speck and the fin are gone
    assert out.n_components == 1 and out.euler_characteristic == 2 and not out.boundary_loops
    normals_out = np.einsum("ij,ij->i", out.face_normals, out.barycenters - V.mean(axis=0))
    assert np.mean(normals_out > 0) > 0.99  # facing outward, though 40 input faces were not
    assert 200 < len(quads.data.polygons) < 800


def _quad_edges(ob):
    """(e, 2, 3) float64 the end points of a result's polygon edges, in object space."""
    me = ob.data
    V = np.empty(3 * len(me.vertices), np.float32)
    me.attributes["position"].data.foreach_get("vector", V)
    ev = np.empty(2 * len(me.edges), np.int32)
    me.edges.foreach_get("vertices", ev)
    return V.reshape(-1, 3).astype(float)[ev.reshape(-1, 2)]


def test_quad_remesh_follows_edges_marked_sharp_through_the_modifiers():
    """A sphere (with a Subdivision Surface modifier, applied by default) whose equator is
    marked sharp: the quads run along the equator, as they do with the modifier off,
    and not without the marks (the equator is smooth)."""
    ob, equator = _equator_sphere()
    me = ob.data
    marks = me.attributes.new("sharp_edge", 'BOOLEAN', 'EDGE')
    ob.modifiers.new("sub", 'SUBSURF').levels = 1
    unmarked = _along_equator(ob)
    marks.data.foreach_set("value", equator)
    me.update()
    with_modifiers, without = _along_equator(ob), _along_equator(ob, use_modifiers=False)
    # measured: 0.73 to 0.93 (of 14 to 16 edges) with the modifier, 0.89 without, 0.0
    # unmarked; 3 edges of 16 (about 0.19) before the marks were read through the modifiers
    assert with_modifiers > 0.6 and without > 0.6 and unmarked < 0.1, (with_modifiers, without, unmarked)


def _equator_sphere():
    """A UV sphere and the (nE,) bool of its equator's edges."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16)
    ob = bpy.context.active_object
    V, _, _ = arrays(ob)
    ev = np.empty(2 * len(ob.data.edges), np.int32)
    ob.data.edges.foreach_get("vertices", ev)
    return ob, np.all(np.abs(V[ev.reshape(-1, 2), 2]) < 1e-6, axis=1)


def _along_equator(ob, **settings):
    """Length of a remesh's quad edges on the equator, in turns around it."""
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=600, **settings) == {'FINISHED'}
    (quads,) = _results(ob, "quad_remesh")
    edges = _quad_edges(quads)
    on = np.all(np.abs(edges[:, :, 2]) < 1e-4, axis=1)
    return np.linalg.norm(edges[on, 1] - edges[on, 0], axis=1).sum() / (2 * np.pi)


def test_quad_remesh_follows_seams_and_material_boundaries_and_keeps_the_materials():
    ob, equator = _equator_sphere()
    ob.data.edges.foreach_set("use_seam", equator)
    assert _along_equator(ob, use_seams=True) > 0.6 and _along_equator(ob) < 0.1
    # the southern half in a second material
    ob.data.edges.foreach_set("use_seam", np.zeros(len(equator), bool))
    for name in ("north", "south"):
        ob.data.materials.append(bpy.data.materials.new(name))
    centers = np.array([p.center[:] for p in ob.data.polygons])
    ob.data.polygons.foreach_set("material_index", (centers[:, 2] < 0).astype(np.int32))
    assert _along_equator(ob, use_material_boundaries=True) > 0.6
    (quads,) = _results(ob, "quad_remesh")
    material = np.zeros(len(quads.data.polygons), np.int32)
    quads.data.polygons.foreach_get("material_index", material)
    middles = np.array([p.center[:] for p in quads.data.polygons])
    assert np.all(material == (middles[:, 2] < 0)) and [m.name for m in quads.data.materials] == ["north", "south"]


def test_quad_remesh_by_size_makes_quads_of_that_size_as_the_object_is_seen(core):
    bpy.ops.mesh.primitive_cube_add(size=2.0)  # 24 square units
    ob = bpy.context.active_object
    counts = {}
    for scale in (1.0, 2.0):
        ob.scale = (scale,) * 3
        assert run(bpy.ops.directional.quad_remesh, ob, by_size=True, quad_size=0.25) == {'FINISHED'}
        (quads,) = _results(ob, "quad_remesh")
        counts[scale] = len(quads.data.polygons)
        edges = _quad_edges(quads) * scale
        lengths = np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1)
        assert abs(np.median(lengths) / 0.25 - 1) < 0.15, (scale, np.median(lengths))
    assert 0.7 * 384 < counts[1.0] < 1.3 * 384 and 3.3 < counts[2.0] / counts[1.0] < 4.7, counts
    with pytest.raises(RuntimeError, match="the most is 1,000,000"):
        run(bpy.ops.directional.quad_remesh, ob, by_size=True, quad_size=1e-4)


def test_quad_remesh_makes_square_quads_on_an_object_scaled_unevenly(core):
    """A cube scaled (1, 1, 3): its quads are square as the object is seen (in the world),
    not in its local space, and the result keeps the source's transform."""
    bpy.ops.mesh.primitive_cube_add()
    ob = bpy.context.active_object
    ob.scale = (1.0, 1.0, 3.0)
    bpy.context.view_layer.update()
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=700) == {'FINISHED'}
    (quads,) = _results(ob, "quad_remesh")
    assert np.allclose(np.array(quads.matrix_world), np.array(ob.matrix_world))
    world = _quad_edges(quads) * np.array([1.0, 1.0, 3.0])
    lengths = np.linalg.norm(world[:, 1] - world[:, 0], axis=1)
    vertical = np.abs(world[:, 1, 2] - world[:, 0, 2]) > 0.9 * lengths
    # measured before quads were made in the world: vertical edges 2.8 times the others
    assert 0.8 < np.median(lengths[vertical]) / np.median(lengths[~vertical]) < 1.25
    V, _, _ = arrays(quads)
    np.testing.assert_allclose(np.abs(V).max(axis=0), 1.0, atol=1e-3)  # on the cube, in its local space


def test_quad_remesh_result_is_selected_and_looks_like_its_source():
    """The new object is selected and active, the source deselected; it takes the source's
    materials and smooth or flat shading; renamed, the source's next result replaces it."""
    ob = _suzanne(levels=1)
    ob.data.shade_smooth()
    material = bpy.data.materials.new("Skin")
    ob.data.materials.append(material)
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=800) == {'FINISHED'}
    (quads,) = _results(ob, "quad_remesh")
    assert bpy.context.view_layer.objects.active == quads and quads.select_get() and not ob.select_get()
    assert list(quads.users_collection) == list(ob.users_collection)  # beside it, not among the helpers
    assert list(quads.data.materials) == [material]
    assert all(p.use_smooth for p in quads.data.polygons)
    ob.name = "Renamed"
    ob.data.shade_flat()
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=800) == {'FINISHED'}
    (quads,) = _results(ob, "quad_remesh")
    assert not any(p.use_smooth for p in quads.data.polygons)
    assert len([o for o in bpy.data.objects if o.get("directional_kind") == "quad_remesh"]) == 1


def test_quad_remesh_of_an_object_in_an_excluded_collection_still_makes_its_result():
    """A source in a collection the view layer excludes: its result cannot be selected
    there, and is made without it (selecting it raised Blender's 'not in View Layer')."""
    hidden = bpy.data.collections.new("Hidden")
    bpy.context.scene.collection.children.link(hidden)
    bpy.ops.mesh.primitive_uv_sphere_add()
    ob = bpy.context.active_object
    for collection in list(ob.users_collection):
        collection.objects.unlink(ob)
    hidden.objects.link(ob)
    bpy.context.view_layer.layer_collection.children["Hidden"].exclude = True
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=300) == {'FINISHED'}
    (quads,) = _results(ob, "quad_remesh")
    assert list(quads.users_collection) == [hidden]


def test_a_quad_dominant_result_is_written_polygon_for_polygon(extension, core):
    """The rocker arm at 500 faces comes out quad-dominant: its polygons of every size are
    written as the core made them, in bulk."""
    pm = core.read_mesh(os.path.join(DATA, "rocker-arm1250.off"))
    ob = mesh_object("rocker", pm.V, pm.faces)
    V, T, _ = extension.directional_addon.mesh_data.read_mesh(ob, bpy.context.evaluated_depsgraph_get(),
                                                              evaluated=True)  # as the operator reads it
    expected = core.quad_remesh(core.TriMesh(V, T), 500, chord_tolerance=None)
    assert not expected.pure_quad and {len(f) for f in expected.faces} != {4}
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=500, tolerance=0.0) == {'FINISHED'}
    (quads,) = _results(ob, "quad_remesh")
    me = quads.data
    sizes = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_total", sizes)
    corners = np.empty(len(me.loops), np.int32)
    me.attributes[".corner_vert"].data.foreach_get("value", corners)
    np.testing.assert_array_equal(sizes, [len(f) for f in expected.faces])
    np.testing.assert_array_equal(corners, np.concatenate(expected.faces))
    written = np.empty(3 * len(me.vertices), np.float32)
    me.attributes["position"].data.foreach_get("vector", written)
    np.testing.assert_allclose(written.reshape(-1, 3), expected.V, atol=1e-5 * np.ptp(V, axis=0).max())


def test_quad_remesh_of_suzanne_is_pure_quads(core):
    """Blender's Suzanne, subdivided once: its eye holes' rims lie on isolines too."""
    ob = _suzanne(levels=1)
    V, T, _ = arrays(ob)
    mesh = core.TriMesh(V, T)
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=3000) == {'FINISHED'}
    (quads,) = _results(ob, "quad_remesh")
    sizes = np.empty(len(quads.data.polygons), np.int32)
    quads.data.polygons.foreach_get("loop_total", sizes)
    assert np.all(sizes == 4) and 2000 < len(sizes) < 4000
    V, T, _ = arrays(quads)
    out = core.TriMesh(V, T)  # raises for a non-manifold or inconsistently oriented mesh
    assert out.euler_characteristic == mesh.euler_characteristic
    assert len(out.boundary_loops) == len(mesh.boundary_loops) == 4


def test_quad_remesh_even_out_cones_squares_suzannes_quads(core):
    """Even Out Cones relaxes the feature-following field: on Suzanne subdivided once the
    quads stay pure and come closer to squares (core measurement: 5.5 -> 4.7 degrees)."""
    ob = _suzanne(levels=1)
    V, T, _ = arrays(ob)
    mesh = core.TriMesh(V, T)
    angles = []
    for relax in (False, True):
        before = set(_results(ob, "quad_remesh"))
        assert run(bpy.ops.directional.quad_remesh, ob, target_faces=3000, relax_field=relax) == {'FINISHED'}
        (quads,) = set(_results(ob, "quad_remesh")) - before
        polygons = [np.array(p.vertices) for p in quads.data.polygons]
        assert all(len(p) == 4 for p in polygons)
        Vq, _, _ = arrays(quads)
        angles.append(core.mesh_quality(Vq, polygons, mesh, samples=5_000).mean_angle_deviation)
    assert angles[1] < 0.95 * angles[0], angles


def _stored_field(ob, core):
    """The stored field of ob, expanded to its triangles (core mesh, bundle, field)."""
    V, T, P = arrays(ob)
    mesh = core.TriMesh(V, T)
    bundle = core.FaceTangentBundle(mesh)
    N = int(ob.data["directional_field"]["N"])
    vectors = np.stack([[a.vector[:] for a in ob.data.attributes[f"directional_field_{k}"].data]
                        for k in range(N)], 1)
    groups = core.polygon_groups(bundle, P)
    return mesh, bundle, core.CartesianField.from_raw(bundle, groups.expand(bundle.to_intrinsic(groups.reference,
                                                                                                 vectors)))


@pytest.mark.parametrize("method", ["POLYVECTOR", "CURL_REDUCED", "CONJUGATE", "FRAME", "MIQ"])
@pytest.mark.parametrize("mesh_name", ["suzanne", "torus"])
def test_every_design_method(method, mesh_name, core):
    ob = _make(mesh_name, core)
    before = geometry_snapshot(ob)
    kwargs = dict(method=method, N=4, iterations=60 if method == "CONJUGATE" else 10, align_by_angle=True,
                  sharp_angle=math.radians(40))
    if method == "FRAME":
        kwargs["align_curvature"] = True
    assert run(bpy.ops.directional.design_field, ob, **kwargs) == {'FINISHED'}
    mesh, bundle, field = _stored_field(ob, core)
    matched = core.principal_matching(field)
    assert matched.sing_indices.sum() + matched.boundary_indices.sum() == 4 * mesh.euler_characteristic
    assert geometry_snapshot(ob) == before
    assert run(bpy.ops.directional.show_singularities, ob) == {'FINISHED'}
    if method == "CONJUGATE" and mesh_name == "torus":  # Suzanne's many sharp-edge faces stay as constrained
        assert run(bpy.ops.directional.show_scalar, ob, quantity='CONJUGACY') == {'FINISHED'}
        values = np.empty(len(ob.data.polygons), np.float32)
        ob.data.attributes["directional_conjugacy_value"].data.foreach_get("value", values)
        assert np.median(values) < 0.05, np.median(values)


def test_curl_reduced_field_is_more_integrable_than_the_power_field(core):
    ob = _bumpy(core)  # triangles: the stored field is exactly the computed one
    settings = dict(N=4, align_by_angle=True, sharp_angle=math.radians(30), constraint='HARD')
    assert run(bpy.ops.directional.design_field, ob, method='POWER', **settings) == {'FINISHED'}
    power = core.polycurl(_stored_field(ob, core)[2]).max()
    assert run(bpy.ops.directional.design_field, ob, method='CURL_REDUCED', iterations=50, **settings) == {'FINISHED'}
    reduced = core.polycurl(_stored_field(ob, core)[2]).max()
    assert reduced < power / 100
    # the second design replaced the first one's attributes, not added to them
    names = sorted(a.name for a in ob.data.attributes if a.name.startswith("directional_field"))
    assert names == [f"directional_field_{k}" for k in range(4)]
    assert ob.data["directional_field"]["method"] == "Integrable (Curl-Reduced)"


def test_mirror_symmetric_design_on_suzanne(core):
    ob = _suzanne()
    assert run(bpy.ops.directional.design_field, ob, method='POWER', N=4, symmetry='X',
               align_by_angle=True, sharp_angle=math.radians(50)) == {'FINISHED'}
    mesh, bundle, field = _stored_field(ob, core)
    V, T, P = arrays(ob)
    groups = core.polygon_groups(bundle, P)
    symmetry = core.mirror_symmetry(bundle, [0, 0, 0], [1, 0, 0], groups=groups)
    unit = core.CartesianField.from_raw(bundle, field.raw / np.abs(field.raw)).extrinsic()[groups.reference]
    reflected = symmetry.reflect_vectors(unit)
    target = unit[symmetry.mirror]
    error = np.linalg.norm(reflected[:, :, None, :] - target[:, None, :, :], axis=-1).min(axis=2)
    # Suzanne's triangulation is not symmetric and its quads are not planar: close, not exact
    assert np.median(error) < 1e-2 and np.percentile(error, 95) < 0.1
    # a plane the monkey is not symmetric about
    with pytest.raises(RuntimeError, match="not mirror-symmetric"):
        run(bpy.ops.directional.design_field, ob, method='POWER', N=4, symmetry='Y')
    with pytest.raises(RuntimeError, match="Power Field method"):
        run(bpy.ops.directional.design_field, ob, method='MIQ', N=4, symmetry='X')


def _stroke_object(name, points):
    """A grease-pencil (v3) object with one stroke through the given points."""
    collection = bpy.data.grease_pencils_v3 if hasattr(bpy.data, "grease_pencils_v3") else bpy.data.grease_pencils
    data = collection.new(name)
    layer = data.layers.new("guides")
    drawing = layer.frames.new(bpy.context.scene.frame_current).drawing
    drawing.add_strokes([len(points)])
    drawing.attributes["position"].data.foreach_set("vector", np.asarray(points, np.float32).ravel())
    ob = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def test_guide_strokes_align_the_field(core):
    ob = _torus()
    t = np.linspace(0.2, 2.0, 80)
    # the torus's outer equator (major radius 1, minor 0.25): a stroke along it
    stroke = np.stack([1.25 * np.cos(t), 1.25 * np.sin(t), np.zeros_like(t)], 1)
    guide = _stroke_object("guide", stroke)
    assert run(bpy.ops.directional.design_field, ob, method='POWER', N=4, align_strokes=True, guide_object="guide",
               align_boundary=False, align_sharp=False) == {'FINISHED'}
    mesh, bundle, field = _stored_field(ob, core)
    c = mesh.barycenters
    near = (np.abs(c[:, 2]) < 0.05) & (np.hypot(c[:, 0], c[:, 1]) > 1.2)
    angle = np.arctan2(c[:, 1], c[:, 0])
    near &= (angle > 0.3) & (angle < 1.9)
    tangent = np.stack([-np.sin(angle), np.cos(angle), np.zeros_like(angle)], 1)[near]
    vectors = field.extrinsic()[near]
    vectors /= np.linalg.norm(vectors, axis=2, keepdims=True)
    assert near.sum() > 5
    assert np.abs(np.einsum("fkj,fj->fk", vectors, tangent)).max(axis=1).min() > 0.97
    with pytest.raises(RuntimeError, match="not a grease-pencil object"):
        run(bpy.ops.directional.design_field, ob, align_strokes=True, guide_object=ob.name)
    # the same stroke as an annotation of the scene (the legacy type in 4.5, Annotation in 5.x)
    bpy.data.objects.remove(guide)
    ob.data.attributes.remove(ob.data.attributes["directional_field_0"])
    if not _annotation_stroke(stroke):
        return  # Blender 4.5's legacy annotation frames cannot make strokes from Python
    assert run(bpy.ops.directional.design_field, ob, method='POWER', N=4, align_strokes=True, guide_object="",
               align_boundary=False, align_sharp=False) == {'FINISHED'}
    vectors = _stored_field(ob, core)[2].extrinsic()[near]
    vectors /= np.linalg.norm(vectors, axis=2, keepdims=True)
    assert np.abs(np.einsum("fkj,fj->fk", vectors, tangent)).max(axis=1).min() > 0.97


def _annotation_stroke(points):
    """An annotation stroke of the scene through the points; False where this Blender's
    Python API cannot create one."""
    scene = bpy.context.scene
    if hasattr(bpy.data, "annotations"):
        data = bpy.data.annotations.new("notes")
        scene.annotation = data
    else:
        data = bpy.data.grease_pencils.new("notes")
        scene.grease_pencil = data
    frame = data.layers.new("notes").frames.new(scene.frame_current)
    if not hasattr(frame.strokes, "new"):
        return False
    stroke = frame.strokes.new()
    stroke.points.add(len(points))
    stroke.points.foreach_set("co", np.asarray(points, np.float32).ravel())
    return True


def test_design_methods_refuse_bad_settings(core):
    ob = _torus()
    with pytest.raises(RuntimeError, match="set N to 4"):
        run(bpy.ops.directional.design_field, ob, method='CONJUGATE', N=3)
    with pytest.raises(RuntimeError, match="No strokes"):
        run(bpy.ops.directional.design_field, ob, align_strokes=True, guide_object="")
    assert "directional_field" not in ob.data


def test_long_operators_run_as_cancellable_jobs(extension, core):
    jobs = extension.directional_addon.jobs
    bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24)
    ob = bpy.context.active_object
    V, T, _ = arrays(ob)
    mesh = core.TriMesh(V, T)
    # a job cancelled right away stops at its first progress point, with no result
    job = jobs.Job(lambda progress: core.quad_remesh(mesh, 300, progress=progress))
    job.cancel()
    job.start().wait(60)
    assert job.done and job.cancelled and job.result is None and job.error is None
    # one left alone finishes with what the synchronous call gives
    job = jobs.Job(lambda progress: core.quad_remesh(mesh, 300, progress=progress)).start()
    job.wait(120)
    assert job.done and job.error is None and len(job.result.faces) == len(core.quad_remesh(mesh, 300).faces)
    # invoked without a window (scripts, background), the operators run to completion
    with bpy.context.temp_override(active_object=ob, object=ob, selected_objects=[ob]):
        assert bpy.ops.directional.quad_remesh('INVOKE_DEFAULT', target_faces=300) == {'FINISHED'}
        assert bpy.ops.directional.design_field('INVOKE_DEFAULT', method='CURL_REDUCED', iterations=5) == {'FINISHED'}
        assert bpy.ops.directional.parameterize('INVOKE_DEFAULT') == {'FINISHED'}


def test_quad_remesh_with_symmetry_guides_and_adaptive_density(core):
    ob = _suzanne()
    with bpy.context.temp_override(active_object=ob, object=ob):
        bpy.ops.object.modifier_add(type='SUBSURF')
    ob.modifiers[-1].levels = 1
    before = geometry_snapshot(ob)
    t = np.linspace(-0.4, 0.4, 40)
    guide = _stroke_object("brow", np.stack([t, np.full_like(t, -0.85), np.full_like(t, 0.3)], 1))
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=800, symmetry='X', adaptive=0.5,
               align_strokes=True, guide_object=guide.name) == {'FINISHED'}
    (quads,) = _results(ob, "quad_remesh")
    V, T, _ = arrays(quads)
    core.TriMesh(V, T)  # a valid, consistently oriented surface (raises otherwise)
    assert len(quads.data.polygons) > 300
    assert geometry_snapshot(ob) == before
    # mirrored exactly: every vertex's mirror image is a vertex (to float32's precision)
    # and every polygon's a polygon
    from scipy.spatial import cKDTree  # the bundled wheel

    image = V * [-1, 1, 1]
    distance, to = cKDTree(V).query(image)
    assert distance.max() < 1e-6 * np.ptp(V, axis=0).max()
    polygons = {tuple(np.roll(p.vertices, -np.argmin(p.vertices))) for p in quads.data.polygons}
    for p in quads.data.polygons:
        mirrored = to[np.asarray(p.vertices)[::-1]]
        assert tuple(np.roll(mirrored, -np.argmin(mirrored))) in polygons
    with pytest.raises(RuntimeError, match="not mirror-symmetric"):
        run(bpy.ops.directional.quad_remesh, ob, target_faces=800, symmetry='Z')


def test_quad_remesh_surface_tolerance_makes_quads_follow_a_tight_rim(core):
    """A UV sphere flattened to a disc with a rim of radius 0.0225: at the default
    tolerance the quads stray less from the rim than with the tolerance off."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=120, ring_count=100, radius=1.0)
    ob = bpy.context.active_object
    co = np.empty(3 * len(ob.data.vertices))
    ob.data.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3) * [1.0, 1.0, 0.15]
    ob.data.vertices.foreach_set("co", co.ravel())
    ob.data.update()
    V, T, _ = arrays(ob)
    disc = core.TriMesh(V, T)
    distances = []
    for tolerance in (0.0, 0.8):
        assert run(bpy.ops.directional.quad_remesh, ob, target_faces=1500, tolerance=tolerance) == {'FINISHED'}
        (quads,) = _results(ob, "quad_remesh")
        Vq, _, _ = arrays(quads)
        polygons = [np.array(p.vertices) for p in quads.data.polygons]
        distances.append(core.mesh_quality(Vq, polygons, disc, samples=20_000).hausdorff_symmetric)
    assert distances[1] < 0.92 * distances[0]


def test_quad_remesh_keeps_the_quads_around_irregular_vertices_convex(core):
    """Squaring pulls corners towards right angles; next to a valence-3 vertex of a UV
    sphere that used to fold quads (min scaled Jacobian below zero)."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, radius=1.0)
    ob = bpy.context.active_object
    V, T, _ = arrays(ob)
    assert run(bpy.ops.directional.quad_remesh, ob, target_faces=3000) == {'FINISHED'}
    (quads,) = _results(ob, "quad_remesh")
    Vq, _, _ = arrays(quads)
    polygons = [np.array(p.vertices) for p in quads.data.polygons]
    quality = core.mesh_quality(Vq, polygons, core.TriMesh(V, T), samples=1000)
    assert quality.quad_fraction == 1.0 and quality.min_scaled_jacobian > 0.25, quality.min_scaled_jacobian


def test_quad_remesh_fits_the_surface_unless_asked_not_to(core):
    """On a UV sphere, fitted quads (the default) stray from it less than quads with their
    corners on it; unfitted, every vertex lies on the sphere's facets."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, radius=1.0)
    ob = bpy.context.active_object
    V, T, _ = arrays(ob)
    sphere = core.TriMesh(V, T)
    distances, radii = [], []
    for fit in (False, True):
        assert run(bpy.ops.directional.quad_remesh, ob, target_faces=400, fit_surface=fit) == {'FINISHED'}
        (quads,) = _results(ob, "quad_remesh")
        Vq, _, _ = arrays(quads)
        polygons = [np.array(p.vertices) for p in quads.data.polygons]
        distances.append(core.mesh_quality(Vq, polygons, sphere, samples=20_000).hausdorff_symmetric)
        radii.append(np.linalg.norm(Vq, axis=1))
    assert distances[1] < 0.8 * distances[0]
    assert radii[0].max() < 1 + 1e-6 and radii[1].max() > 1.001


def _uv_folds(me):
    """Triangles of the mesh whose 'Directional Seamless' UVs turn clockwise or collapse."""
    uv = np.empty(2 * len(me.loops), np.float32)
    me.uv_layers["Directional Seamless"].uv.foreach_get("vector", uv)
    uv = uv.reshape(-1, 2).astype(float)
    tri = np.empty(3 * len(me.loop_triangles), np.int32)
    me.loop_triangles.foreach_get("loops", tri)
    t = uv[tri.reshape(-1, 3)]
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    area = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return int(np.sum(area <= 1e-8 * np.median(np.abs(area))))


def test_parameterization_without_fold_overs(core):
    ob = _make("torus", core)
    assert run(bpy.ops.directional.design_field, ob, N=4) == {'FINISHED'}
    # measured on this torus (its quads kept whole): the plain map folds over 2, 3 and 6
    # triangles at spacings 3, 5 and 6 (none at 4); at 3 and 6 the first rounding's
    # integers leave 1 and 2 folds that no untangling removes, and the translations next
    # to them are rounded again
    for spacing in (3.0, 5.0, 6.0):
        folds = []
        for injective in (False, True):
            assert run(bpy.ops.directional.parameterize, ob, spacing=spacing, injective=injective) == {'FINISHED'}
            folds.append(_uv_folds(ob.data))
        assert folds[0] > 0 and folds[1] == 0, (spacing, folds)


def test_folds_left_after_the_batch_rounding_are_rounded_one_value_at_a_time(core):
    # torus.obj at spacing 8: the plain map folds over 7 triangles; the batch rounding's
    # integers leave one fold even when rounded again next to it, greedy rounding none
    pm = core.read_mesh(os.path.join(DATA, "torus.obj"))
    ob = mesh_object("torus.obj", pm.V, pm.faces)
    assert run(bpy.ops.directional.design_field, ob, N=4) == {'FINISHED'}
    assert run(bpy.ops.directional.parameterize, ob, spacing=8.0, injective=False) == {'FINISHED'}
    assert _uv_folds(ob.data) > 0
    assert run(bpy.ops.directional.parameterize, ob, spacing=8.0, injective=True) == {'FINISHED'}
    assert _uv_folds(ob.data) == 0


def test_boundary_on_grid_lines(core):
    ob = _suzanne()  # its eye holes' rims
    assert run(bpy.ops.directional.design_field, ob, N=4) == {'FINISHED'}
    assert run(bpy.ops.directional.parameterize, ob, spacing=2.0, boundary_isolines=True) == {'FINISHED'}
    me = ob.data
    uv = np.empty(2 * len(me.loops), np.float32)
    me.uv_layers["Directional Seamless"].uv.foreach_get("vector", uv)
    uv = uv.reshape(-1, 2).astype(float)
    _, edge_loops = _edge_loops(me)
    rims = [loops[0] for loops in edge_loops.values() if len(loops) == 1]
    assert len(rims) > 20
    # float32 UVs: along every rim edge u or v is one integer at both ends
    for a, b in rims:
        same = np.abs(uv[a] - uv[b]) < 1e-4
        on_line = np.abs(uv[a] - np.rint(uv[a])) < 1e-4
        assert np.any(same & on_line), (uv[a], uv[b])


def test_singularities_that_cannot_all_be_on_grid_points_still_give_a_layout(core):
    # at spacing 1 most of Suzanne's 126 singularities lie closer together than a grid
    # spacing: they cannot all take distinct grid points
    ob = _make("suzanne", core)
    assert run(bpy.ops.directional.design_field, ob, N=4) == {'FINISHED'}
    assert run(bpy.ops.directional.parameterize, ob, spacing=1.0, round_singularities=True) == {'FINISHED'}
    uv = np.empty(2 * len(ob.data.loops), np.float32)
    ob.data.uv_layers["Directional Seamless"].uv.foreach_get("vector", uv)
    assert np.all(np.isfinite(uv)) and np.ptp(uv) > 1.0


def test_show_singularities_of_a_field_without_any_makes_no_empty_object(core):
    # a flat grid: the smoothest field is constant, its indices all on the boundary
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=8, y_subdivisions=8)
    ob = bpy.context.active_object
    assert run(bpy.ops.directional.design_field, ob, N=4) == {'FINISHED'}
    V, T, P = arrays(ob)
    bundle = core.FaceTangentBundle(core.TriMesh(V, T))
    assert not len(core.principal_matching(core.power_field(bundle, 4, groups=core.polygon_groups(bundle, P)))
                   .sing_indices)
    assert run(bpy.ops.directional.show_singularities, ob) == {'FINISHED'}
    assert _results(ob, "singularities") == []
    per_vertex = np.empty(len(ob.data.vertices), np.int32)
    ob.data.attributes["directional_singularity"].data.foreach_get("value", per_vertex)
    assert not per_vertex.any()


def test_an_error_about_faces_names_blenders_polygons_not_triangles():
    # three quads; the third has its four corners on one line (its triangles 4 and 5 are flat)
    V = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0], [2, 2, 0], [2, 3, 0]]
    ob = mesh_object("strip", V, [[0, 1, 2, 3], [1, 4, 5, 2], [4, 6, 7, 5]])
    with pytest.raises(RuntimeError, match=r"Faces 2 have zero area"):
        run(bpy.ops.directional.design_field, ob)


def _edit_tool(extension, core):
    """A UV sphere with a designed field, and a FieldEditTool on it."""
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16)
    ob = bpy.context.active_object
    assert run(bpy.ops.directional.design_field, ob) == {'FINISHED'}
    V, F, poly = arrays(ob)
    return ob, poly, extension.directional_addon.edit_tool.FieldEditTool(core, core.TriMesh(V, F), 4)


def _drag(tool, face, tangent, shift=False):
    """Click face's middle from outside and drag by a small step along ``tangent``."""
    mesh = tool.mesh
    normal, middle = mesh.face_normals[face], mesh.barycenters[face]
    eye = middle + 3 * normal
    assert tool.press(eye, middle - eye, shift=shift)
    target = middle + 0.02 * tangent
    assert tool.move(eye, target - eye)
    tool.release()


def _direction_at(tool, face):
    """The field's direction at a face as an extrinsic unit vector (one of its N)."""
    return tool.bundle.to_extrinsic(np.array([face]), tool.field_raw()[face:face + 1, 0])[0]


def test_the_edit_tool_sets_directions_by_dragging_and_adds_removes_and_softens(extension, core):
    ob, poly, tool = _edit_tool(extension, core)
    stored = [a for a in ob.data.attributes if a.name.startswith("directional_field")]
    before = [np.array([v.vector[:] for v in a.data]) for a in stored]
    mesh = tool.mesh
    f, g = 100, 700
    tangent = mesh.V[mesh.F[f, 1]] - mesh.V[mesh.F[f, 0]]
    tangent /= np.linalg.norm(tangent)
    _drag(tool, f, tangent)
    # the field at f runs along the drag, up to its symmetry (a quarter turn for N = 4)
    d = _direction_at(tool, f)
    angle = np.arctan2(np.dot(np.cross(tangent, d), mesh.face_normals[f]), np.dot(tangent, d))
    assert abs(np.angle(np.exp(4j * angle))) < 1e-6
    assert tool.session.constraints[0].tolist() == [f]
    _drag(tool, g, np.cross(mesh.face_normals[g], [0, 0, 1.0]) / np.linalg.norm(np.cross(mesh.face_normals[g], [0, 0, 1])),
          shift=True)
    assert tool.session.constraints[0].tolist() == sorted([f, g])  # Shift adds
    tool.toggle_hard()  # the last one, g, soft now
    weights = dict(zip(tool.session.constraints[0].tolist(), tool.session.constraints[2].tolist()))
    assert np.isinf(weights[f]) and np.isfinite(weights[g])
    eye = mesh.barycenters[g] + 3 * mesh.face_normals[g]
    assert tool.press(eye, mesh.barycenters[g] - eye, ctrl=True)  # Ctrl-click: the nearest goes
    assert tool.session.constraints[0].tolist() == [f]
    _drag(tool, g, tangent - np.dot(tangent, mesh.face_normals[g]) * mesh.face_normals[g])  # no Shift: replaces
    assert tool.session.constraints[0].tolist() == [g]
    assert tool.session.factorizations <= 3
    # the overlay's lines: N per drawn face from its middle, the constrained face's marked
    points, constrained = extension.directional_addon.operators._overlay_segments(tool, np.eye(4))
    assert points.dtype == np.float32 and points.shape[1] == 3 and len(points) == len(constrained)
    assert constrained.sum() == 2 * 4 and np.allclose(points[constrained][0::2], mesh.barycenters[g], atol=1e-6)
    assert tool.hover(mesh.barycenters[f] + 3 * mesh.face_normals[f], -mesh.face_normals[f]) == f
    hovered, _ = extension.directional_addon.operators._overlay_segments(tool, np.eye(4), [tool.hover_face])
    assert len(hovered) == 2 * 4 and np.allclose(hovered[0::2], mesh.barycenters[f], atol=1e-6)
    # nothing written until kept: the mesh and its attributes as they were (what Esc leaves)
    assert [np.array([v.vector[:] for v in a.data]) for a in stored][0].tobytes() == before[0].tobytes()
    extension.directional_addon.operators.keep_edited_field(ob, tool, poly)
    per_polygon, N = extension.directional_addon.mesh_data.load_field(ob.data)
    first = np.unique(poly, return_index=True)[1]
    assert N == 4 and np.allclose(per_polygon[poly[first]], tool.extrinsic()[first], atol=1e-6)
    assert ob.data["directional_field"]["method"] == "Edited"


def test_the_edit_tool_refuses_what_it_cannot_edit(core):
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    with pytest.raises(RuntimeError, match="poll"):  # no field designed yet
        run(bpy.ops.directional.edit_field, cube)
    assert run(bpy.ops.directional.design_field, cube) == {'FINISHED'}
    with pytest.raises(RuntimeError, match="tool of the 3D viewport"):  # from a script: no viewport to drag in
        run(bpy.ops.directional.edit_field, cube)


def test_the_edit_tool_drags_prescribed_singularities_from_vertex_to_vertex(extension, core):
    ob, picks, _ = _sphere_with_prescribed_cones()
    V, F, poly = arrays(ob)
    mesh = core.TriMesh(V, F)
    tool = extension.directional_addon.edit_tool.FieldEditTool(core, mesh, 4, (np.array(sorted(picks)),
                                                                                np.full(4, 2)))
    start = picks[0]
    # a neighbour of the picked singularity, on the sphere's surface
    neighbour = int(next(v for v in mesh.EV[np.any(mesh.EV == start, axis=1)].ravel() if v != start))
    eye = V[start] * 3
    assert tool.press(eye, V[start] - eye)
    target = V[neighbour] + 0.01 * (V[neighbour] - V[start])  # just past it, on its faces
    tool.move(eye, target - eye)
    tool.release()
    vertices, numerators = tool.singular.singularities
    assert neighbour in vertices and start not in vertices and set(numerators) == {2} and tool.edited
    found = core.principal_matching(core.CartesianField.from_raw(tool.bundle, tool.field_raw()))
    assert sorted(found.sing_local_cycles.tolist()) == sorted(vertices.tolist())
    extension.directional_addon.operators.keep_edited_field(ob, tool, poly)
    prescribed = np.empty(len(V), np.int32)
    ob.data.attributes["directional_prescribed"].data.foreach_get("value", prescribed)
    assert prescribed[neighbour] == 2 and prescribed[start] == 0
    assert tool.singular.factorizations <= 2


def test_quad_remesh_presets_are_installed_applied_and_saved(extension):
    """The built-in presets land in the user's preset folder, apply through Blender's own
    preset operator, and the user's settings save as a preset of their own that restores
    them; a preset holds the style of the quads, not their count."""
    presets = extension.directional_addon.presets
    folder = presets.preset_folder()
    assert folder and os.path.realpath(folder).startswith(os.path.realpath(USER_DIR))
    files = sorted(os.listdir(folder))
    assert files == ["hard_surface.py", "organic.py", "scan.py"]
    settings = bpy.context.scene.directional
    settings.remesh_target_faces = 1234
    menu = "DIRECTIONAL_PT_remesh_presets"
    assert bpy.ops.script.execute_preset(filepath=os.path.join(folder, "hard_surface.py"),
                                         menu_idname=menu) == {'FINISHED'}
    assert settings.remesh_use_sharp and not settings.remesh_relax_field
    assert math.isclose(settings.remesh_sharp_angle, math.radians(30), abs_tol=1e-6)
    assert bpy.ops.script.execute_preset(filepath=os.path.join(folder, "scan.py"), menu_idname=menu) == {'FINISHED'}
    assert settings.remesh_repair_mesh and not settings.remesh_use_sharp and settings.remesh_relax_field
    # every preset sets every setting it holds: the angle Hard Surface changed is back to its default
    default = bpy.types.Scene.bl_rna.properties["directional"].fixed_type.properties["remesh_sharp_angle"].default
    assert math.isclose(settings.remesh_sharp_angle, default, abs_tol=1e-6)
    assert settings.remesh_target_faces == 1234
    # the user's own
    settings.remesh_adaptive, settings.remesh_tolerance, settings.symmetry = 0.7, 2.5, 'Y'
    assert bpy.ops.directional.remesh_preset_add(name="My Sculpts") == {'FINISHED'}
    (added,) = set(os.listdir(folder)) - set(files)
    assert added.lower() == "my_sculpts.py"
    mine = os.path.join(folder, added)
    bpy.ops.script.execute_preset(filepath=os.path.join(folder, "organic.py"), menu_idname=menu)
    assert settings.remesh_adaptive == pytest.approx(0.2) and settings.symmetry == 'NONE'
    bpy.ops.script.execute_preset(filepath=mine, menu_idname=menu)
    assert settings.remesh_adaptive == pytest.approx(0.7) and settings.remesh_tolerance == pytest.approx(2.5)
    assert settings.symmetry == 'Y'
    # written again at the next start, the built-in ones leave the user's changes alone
    with open(os.path.join(folder, "organic.py"), "a") as file:
        file.write("settings.remesh_adaptive = 0.5\n")
    presets.install_built_in_presets()
    bpy.ops.script.execute_preset(filepath=os.path.join(folder, "organic.py"), menu_idname=menu)
    assert settings.remesh_adaptive == pytest.approx(0.5)
    os.remove(mine)
