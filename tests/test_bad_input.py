"""Bad and awkward input: every case ends in one of the core's own errors, with a message
that names the problem, never a numpy or scipy exception."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

import core
from conftest import tetrahedron

SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])


def _tetrahedron_mesh():
    return core.TriMesh(*tetrahedron())


CASES = {
    "string coordinates": (lambda: core.TriMesh([["a", "b", "c"]] * 3, [[0, 1, 2]]), core.MeshError, "numbers"),
    "faces without vertices": (lambda: core.TriMesh(np.zeros((0, 3)), [[0, 1, 2]]), core.MeshError,
                               "no vertex positions"),
    "coordinates too large": (lambda: core.TriMesh(np.array([[0, 0, 0], [1e160, 0, 0], [0, 1e160, 0]]), [[0, 1, 2]]),
                              core.MeshError, "scale the mesh down"),
    "a target that is not a number": (lambda: core.quad_remesh(_tetrahedron_mesh(), float("nan")),
                                      core.SettingsError, "at least 4 faces"),
    "a target that is text": (lambda: core.quad_remesh(_tetrahedron_mesh(), "many"), core.SettingsError,
                              "must be a number"),
    "an unknown rounding": (lambda: core.SeamlessIntegrator(core.principal_matching(core.power_field(
        core.FaceTangentBundle(_tetrahedron_mesh()), 4).to_raw())).integrate("fastest"), core.SettingsError,
        "'batch' or 'greedy'"),
    "a raw field with NaN": (lambda: core.CartesianField.from_raw(core.FaceTangentBundle(_tetrahedron_mesh()),
                                                                  [[1, 1j], [np.nan, 1], [1, 1], [1, 1]]),
                             core.FieldError, r"1 tangent spaces have NaN or infinite vectors, e.g. \[1\]"),
    "an unknown design method": (lambda: core.design_field(core.FaceTangentBundle(_tetrahedron_mesh()), "magic"),
                                 core.SettingsError, "Unknown design method"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_gets_a_clear_error_of_the_core(case):
    make, error, words = CASES[case]
    with pytest.raises(error, match=words):
        make()


@pytest.mark.parametrize("F", [[[0, 1, 2]], [[0, 1, 2], [0, 2, 3]]], ids=["a triangle", "a square"])
def test_one_or_two_triangles_remesh_to_a_valid_disc(F):
    for target in (4, 10, 100):
        result = core.quad_remesh(core.TriMesh(SQUARE, F), target)
        out = core.TriMesh(result.V, core.PolygonMesh(result.V, result.faces).F)
        assert result.valid and out.n_components == 1 and out.euler_characteristic == 1
        assert len(out.boundary_loops) == 1 and target / 2 < len(result.faces) < 2 * target + 10


def _written(tmp_path, name, content):
    path = tmp_path / name
    (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
    return path


FILE_CASES = {
    "an empty OBJ": ("e.obj", "", core.read_mesh, "no vertices or faces"),
    "an OBJ of comments only": ("c.obj", "# nothing\n# here\n", core.read_mesh, "no vertices or faces"),
    "an OBJ of vertices only": ("v.obj", "v 0 0 0\nv 1 0 0\n", core.read_mesh, r"no faces .* 2 vertices"),
    "a binary file named OBJ": ("b.obj", bytes(range(256)) * 4, core.read_mesh, "not a text file"),
    "a rawfield header with a decimal count": ("d.rawfield", "4.0 2\n" + "1 0 0 " * 4 + "\n", core.read_raw_field,
                                               "line 1: expected a header 'N nSpaces' of whole numbers"),
    "a rawfield header glued to text": ("t.rawfield", "abc0 0\n", core.read_raw_field, "of whole numbers"),
    "a rawfield with more rows than announced": ("m.rawfield", "1 1\n1 0 0\n0 1 0\n", core.read_raw_field,
                                                 "line 3: more lines than the header"),
    "a rawfield with NaN": ("n.rawfield", "1 2\n1 0 0\nnan 0 0\n", core.read_raw_field,
                            "line 3: vector line 1 is not finite"),
    "a rawfield row with text in it": ("x.rawfield", "1 1\n1 0 0abc\n", core.read_raw_field,
                                       "line 2: expected 3 numbers in vector line 0"),
    "a sings file with more rows than announced": ("s.sings", "4 1\n3 1\n5 -1\n", core.read_singularities,
                                                   "line 3: more lines than the header"),
}


@pytest.mark.parametrize("case", sorted(FILE_CASES))
def test_bad_files_get_a_clear_error_naming_the_file(case, tmp_path):
    name, content, reader, words = FILE_CASES[case]
    path = _written(tmp_path, name, content)
    with pytest.raises(core.FileFormatError, match=words) as error:
        reader(path)
    assert str(path) in str(error.value)


def test_a_field_given_clockwise_is_read_counter_clockwise_and_a_mixed_one_refused():
    from conftest import data, load_mesh

    bundle = core.FaceTangentBundle(load_mesh("bumpy.off"))
    N, vectors = core.read_raw_field(data("bumpy.rawfield"))
    counter = core.CartesianField.from_extrinsic(bundle, vectors)
    clockwise = vectors[:, [0, 3, 2, 1]]
    again = core.CartesianField.from_extrinsic(bundle, clockwise)
    np.testing.assert_allclose(again.raw, counter.raw, atol=1e-12)
    # the same singularities as the file as given
    assert np.array_equal(core.principal_matching(again).sing_local_cycles,
                          core.principal_matching(counter).sing_local_cycles)
    mixed = vectors.copy()
    mixed[:10] = clockwise[:10]
    with pytest.raises(core.FieldError, match="clockwise in 10 tangent spaces"):
        core.CartesianField.from_extrinsic(bundle, mixed)
    broken = vectors.copy()
    broken[7, 2, 1] = np.nan
    with pytest.raises(core.FieldError, match=r"NaN or infinite vectors, e.g. \[7\]"):
        core.CartesianField.from_extrinsic(bundle, broken)


def test_a_remesh_that_loses_a_part_says_it_is_not_valid():
    # a torus beside one 100 times smaller: at 300 quads the small one is far below a
    # quad and disappears (or folds); the result must say so rather than pass as valid
    from conftest import load_mesh

    torus = load_mesh("torus.obj")
    V = np.r_[torus.V, 0.01 * torus.V + 3 * torus.bounding_box_diagonal]
    mesh = core.TriMesh(V, np.r_[torus.F, torus.F + torus.n_vertices])
    result = core.quad_remesh(mesh, 300)
    quality = core.mesh_quality(result.V, result.faces, mesh, samples=10_000)
    corners = np.concatenate(result.faces)
    owner = np.repeat(np.arange(len(result.faces)), [len(f) for f in result.faces])
    incidence = sp.coo_matrix((np.ones(len(corners)), (owner, corners)), shape=(len(result.faces), len(result.V)))
    parts = connected_components(incidence @ incidence.T, directed=False)[0]
    truly_valid = quality.manifold and quality.euler_characteristic == mesh.euler_characteristic and parts == 2
    assert result.valid == truly_valid
    if not result.valid:
        assert "not a valid surface" in result.message and not result.pure_quad


def test_meshing_refuses_what_bounds_no_polygons():
    from conftest import load_mesh

    mesh = load_mesh("torus.obj")
    bundle = core.FaceTangentBundle(mesh)
    scale = 1 / np.sqrt(mesh.face_areas.sum() / 300)
    single = core.seamless_integration(core.principal_matching(core.power_field(bundle, 1).to_raw()), scale=scale)
    with pytest.raises(core.FieldError, match=r"at least two families of isolines; this integration has 1 \(an N = 1"):
        core.mesh_isolines(single, mesh)
    fractional = core.seamless_integration(core.principal_matching(core.power_field(bundle, 4).to_raw()), scale=scale,
                                           integral=False)
    with pytest.raises(core.FieldError, match="rounded to integers"):
        core.mesh_isolines(fractional, mesh)


def test_meshing_refuses_cones_too_high_for_polygons_and_says_to_split_them():
    # four +2/4 cones on bumpy (its indices sum to 2 = 8/4), rounded onto grid points
    from conftest import load_mesh

    mesh = load_mesh("bumpy.off")
    bundle = core.FaceTangentBundle(mesh)
    cones = np.array([10, 300, 700, 1100])
    field = core.principal_matching(core.index_prescription(bundle, 4, cones, np.full(4, 2)).field)
    assert sorted(field.sing_indices) == [2, 2, 2, 2]
    scale = 0.3 / np.sqrt(mesh.face_areas.mean())
    uv = core.seamless_integration(field, scale=scale, round_singularities=True)
    with pytest.raises(core.FieldError, match=r"4 cones have an index of \+2/4 or more \(at vertices 10, 300, 700, "
                                              r"1100\).*core.split_cones"):
        core.mesh_isolines(uv, mesh)
    kept = core.mesh_isolines(uv, mesh, keep_high_cones=True)
    assert np.any(kept.face_degrees != 4)  # what refusing spares the user: not quads there
    split = core.split_cones(field)
    assert split.sing_indices.max() == 1
    quads = core.mesh_isolines(core.seamless_integration(split, scale=scale, round_singularities=True), mesh)
    assert quads.valid


def test_mesh_errors_name_their_faces_and_can_name_them_otherwise():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [3, 0, 0.0]])
    with pytest.raises(core.DegenerateFaceError) as error:
        core.TriMesh(V, [[0, 1, 2], [1, 3, 4], [0, 3, 4]])
    assert error.value.faces == [1, 2] and str(error.value).startswith("Faces 1, 2 have zero area")
    renamed = error.value.with_faces([7])
    assert type(renamed) is core.DegenerateFaceError and str(renamed).startswith("Faces 7 have zero area")


def _polygon_file(tmp_path, corners, polygons):
    lines = ["OFF", f"{len(corners)} {len(polygons)} 0"] + [" ".join(map(str, c)) for c in corners]
    lines += [" ".join(map(str, [len(p)] + list(p))) for p in polygons]
    return _written(tmp_path, "p.off", "\n".join(lines) + "\n")


def _facing(pm):
    """Independent check: every triangle faces its polygon's way (Newell normal) and none
    is flat."""
    normals = np.zeros((len(pm.faces), 3))
    for k, f in enumerate(pm.faces):
        P = pm.V[f]
        normals[k] = np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0)
    T = pm.V[pm.F]
    cross = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    return np.all(np.einsum("ij,ij->i", cross, normals[pm.triangle_to_face]) > 1e-9)


def test_concave_polygons_and_corners_in_a_line_are_split_into_triangles_that_face_their_way(tmp_path):
    # an L (concave at (1, 1): a fan from its first corner, (2, 1), flips) beside a
    # rectangle whose bottom edge has a corner in the middle (a fan from the first corner,
    # (3, 0), makes a flat triangle)
    corners = [[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0],
               [3, 0, 0], [4, 0, 0], [5, 0, 0], [5, 1, 0], [3, 1, 0]]
    pm = core.read_mesh(_polygon_file(tmp_path, corners, [[2, 3, 4, 5, 0, 1], [6, 7, 8, 9, 10]]))
    assert _facing(pm)
    assert np.bincount(pm.triangle_to_face).tolist() == [4, 3]
    mesh = core.TriMesh(pm.V, pm.F)  # no zero-area triangle is left
    assert np.isclose(mesh.face_areas.sum(), 3.0 + 2.0)


def test_a_polygon_that_cannot_be_split_is_named_with_its_line(tmp_path):
    corners = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 1], [0, 1, 1]]
    # polygon 1 has all its corners on one line; polygon 2 is a bow tie
    path = _polygon_file(tmp_path, corners, [[0, 1, 5, 4], [0, 1, 2, 3], [0, 5, 1, 4]])
    with pytest.raises(core.FileFormatError, match=r"line 12: polygon 1 \(4 corners\) cannot be split"):
        core.read_mesh(path)
    path = _polygon_file(tmp_path, corners, [[0, 1, 5, 4], [0, 5, 1, 4]])
    with pytest.raises(core.FileFormatError, match=r"line 12: polygon 1 .* crosses itself"):
        core.read_mesh(path)


def test_every_part_is_remeshed_however_small():
    # a torus, one 100 times smaller (far below a quad at 300), and a lone triangle
    from conftest import load_mesh

    torus = load_mesh("torus.obj")
    far = 3 * torus.bounding_box_diagonal
    V = np.r_[torus.V, 0.01 * torus.V + far, [[-far, 0, 0], [-far + 0.3, 0, 0], [-far, 0.3, 0]]]
    F = np.r_[torus.F, torus.F + torus.n_vertices, np.array([[0, 1, 2]]) + 2 * torus.n_vertices]
    mesh = core.TriMesh(V, F)
    result = core.quad_remesh(mesh, 300)
    assert result.valid, result.message
    # checked independently: three manifold parts, two tori and a disc, each where its input is
    out = core.TriMesh(result.V, core.PolygonMesh(result.V, result.faces).F)
    assert out.n_components == 3
    assert sorted(out.component_euler_characteristics()) == [0, 0, 1]
    centers = [out.V[out.vertex_component == c].mean(axis=0) for c in range(3)]
    inputs = [mesh.V[mesh.vertex_component == c].mean(axis=0) for c in range(3)]
    assert max(min(np.linalg.norm(c - i) for c in centers) for i in inputs) < 0.05 * torus.bounding_box_diagonal
    assert "Part 1 of the input (1152 triangles) was remeshed on its own" in result.message


@pytest.mark.parametrize("symmetry", [None, ([0, 0, 0], [1, 0, 0])])
@pytest.mark.parametrize("guides, says", [
    (dict(guide_faces=[10 ** 6], guide_directions=[[1, 0, 0]]), "not faces of this mesh"),
    (dict(guide_faces=[0, 1], guide_directions=[[1, 0, 0]]), "one finite 3D direction per guide face"),
    (dict(guide_faces=[0.5], guide_directions=[[1, 0, 0]]), "list of face indices"),
    (dict(feature_edges=np.zeros(5, bool)), "each of the mesh's"),
])
def test_guides_that_do_not_fit_the_mesh_are_refused_by_name(symmetry, guides, says):
    from conftest import load_mesh

    with pytest.raises(core.SettingsError, match=says):
        core.quad_remesh(load_mesh("bumpy.off"), 300, symmetry=symmetry, **guides)
