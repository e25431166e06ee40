from fractions import Fraction

import numpy as np
import pytest

import core
from conftest import load_field, load_mesh
from test_polygon_groups import quad_torus


def _polygon_check(qm):
    """Triangulate the polygons and validate them as a TriMesh (manifold, oriented)."""
    pm = core.PolygonMesh(qm.V, qm.faces)
    return core.TriMesh(pm.V, pm.F)


def test_bumpy_meshes_to_pure_quads_of_the_same_topology():
    field = core.principal_matching(load_field("bumpy.rawfield"))
    mesh = field.bundle.mesh
    res = core.seamless_integration(field, scale=12 / mesh.bounding_box_diagonal, round_singularities=True)
    assert res.unrounded_singularities == 0
    qm = core.mesh_isolines(res, mesh)
    assert qm.n_open_regions == 0
    assert set(qm.face_degrees) == {4}
    tm = _polygon_check(qm)
    assert tm.euler_characteristic == mesh.euler_characteristic and not tm.boundary_loops
    # consistently oriented with the input: polygon normals agree with the surface
    n_in = mesh.face_normals[qm.vertex_face]
    for f in qm.faces[:50]:
        p = qm.V[f]
        normal = np.cross(p[1] - p[0], p[2] - p[0]) + np.cross(p[2] - p[0], p[3] - p[0])
        assert normal @ n_in[f].mean(axis=0) > 0
    # irregular vertices are exactly the singularities: valence 3 at +1/4
    valence = np.bincount(np.concatenate(qm.faces), minlength=len(qm.V))
    assert np.sum(valence != 4) == len(field.sing_indices)


@pytest.mark.parametrize("N, round_singularities", [(4, False), (4, True), (6, False)])
def test_exact_values_satisfy_every_seam_transition_exactly(N, round_singularities):
    # f(w_g) = A f(w_f) + A tau in integers at both ends of every cut edge, including
    # around cones, whose loops of transitions fix their values; with the triangular
    # symmetry of N = 6, A is no signed permutation, so snapping each copy alone would not
    from core.isoline_exact import exact_values

    mesh = load_mesh("bumpy.off")
    field = core.principal_matching(core.power_field(core.FaceTangentBundle(mesh), N).to_raw())
    reduction = core.triangular_symmetry(6) if N == 6 else None
    res = core.seamless_integration(field, scale=12 / mesh.bounding_box_diagonal, reduction=reduction,
                                    round_singularities=round_singularities)
    numerators, D = exact_values(res, mesh, resolution=24)
    np.testing.assert_allclose(numerators / D, res.functions, atol=1e-6)
    U_pinv = np.linalg.pinv(res.reduction)
    checked = 0
    for edge, m, tau in zip(res.cut_edges, res.cut_matching, np.rint(res.translations).astype(np.int64)):
        P = np.roll(np.eye(N), m, axis=1)
        A = np.rint(np.linalg.inv(U_pinv @ P @ res.reduction)).astype(np.int64)
        f, g = mesh.EF[edge]
        for p in mesh.EV[edge]:
            wf = res.cut.F[f, list(mesh.F[f]).index(p)]
            wg = res.cut.F[g, list(mesh.F[g]).index(p)]
            expected = A.astype(object) @ numerators[wf].astype(object) + D * (A @ tau)
            assert list(numerators[wg]) == list(expected)
            checked += wf != wg
    assert checked > 100


def test_singularity_free_torus_gives_a_regular_grid():
    pm = quad_torus(48, 24, 1.0, 0.35)
    mesh = core.TriMesh(pm.V, pm.F)
    tb = core.FaceTangentBundle(mesh)
    pc = core.principal_curvature(tb)
    field = core.principal_matching(
        core.power_field(tb, 4, np.arange(tb.n_spaces), pc.d_max, hard=False, weights=pc.confidence + 1e-3).to_raw())
    res = core.seamless_integration(field, scale=3.0, round_singularities=True)
    qm = core.mesh_isolines(res, mesh)
    assert set(qm.face_degrees) == {4} and qm.n_open_regions == 0
    tm = _polygon_check(qm)
    assert tm.euler_characteristic == 0 and tm.genus == 1
    valence = np.bincount(np.concatenate(qm.faces))
    assert np.all(valence == 4)


def test_line_families():
    assert core.line_families(core.sign_symmetry(4)).tolist() == [[1, 0], [0, 1]]
    assert len(core.line_families(core.triangular_symmetry(6))) == 3
    assert len(core.line_families(np.eye(7))) == 7


def test_exact_crossings_separate_nearly_coincident_isolines():
    """Two isolines of different families crossing 1e-15 apart inside one triangle: floating
    point would merge or misorder them, the exact arrangement keeps both crossings."""
    from core.isoline_exact import crossing

    eps = Fraction(1, 10 ** 15)
    g1 = [Fraction(0), Fraction(2), Fraction(0)]          # u: 0 .. 2 along the first edge
    g2 = [Fraction(0), Fraction(0), Fraction(2)]          # v
    g3 = [Fraction(0), Fraction(2) + eps, Fraction(2)]    # u + v, tilted by eps
    a = crossing(g1, Fraction(1), g2, Fraction(1))
    b = crossing(g1, Fraction(1), g3, Fraction(2))
    assert a != b and sum(a) == 1 and sum(b) == 1
    # the two crossings differ by far less than double precision resolves around 0.5
    assert abs(float(a[1]) - float(b[1])) < 1e-14
    assert a[1] != b[1] or a[2] != b[2]


@pytest.mark.parametrize("mesh_name", ["vase.off", "torus.obj"])
@pytest.mark.parametrize("N", [3, 4, 6, 7, 11])
def test_every_N_meshes_to_completion(mesh_name, N):
    """The arrangement completes for every N (polygonal meshes for N = 7, 11); validity
    of the result for N != 4 depends on the resolution and is not asserted."""
    tb = core.FaceTangentBundle(load_mesh(mesh_name))
    field = core.principal_matching(core.power_field(tb, N).to_raw())
    reduction = core.triangular_symmetry(6) if N == 6 else None
    res = core.seamless_integration(field, scale=6 / tb.mesh.bounding_box_diagonal, reduction=reduction)
    qm = core.mesh_isolines(res, tb.mesh)
    assert len(qm.faces) > 10
    assert qm.face_degrees.min() >= 3
    # vertices are points of the input triangles they are recorded in
    P = tb.mesh.V[tb.mesh.F[qm.vertex_face]]
    np.testing.assert_allclose(np.einsum("ij,ijk->ik", qm.vertex_barycentric, P), qm.V, atol=1e-12)


def _polygons_by_position(qm):
    """Every polygon as the cyclic sequence of its vertex positions, from its smallest."""
    out = []
    for f in qm.faces:
        p = [tuple(np.round(qm.V[i], 9)) for i in f]
        j = p.index(min(p))
        out.append(tuple(p[j:] + p[:j]))
    return sorted(out)


@pytest.mark.parametrize("N", [4, 7])
def test_chord_triangles_mesh_as_the_general_arrangement_does(monkeypatch, N):
    """Triangles crossed by one or two isolines are cut directly (from the order of the
    isolines' ends around them); sending every triangle through the general exact
    arrangement instead gives the same polygons."""
    import core.isoline_mesh as isoline_mesh

    mesh = load_mesh("bumpy.off")
    field = core.principal_matching(core.power_field(core.FaceTangentBundle(mesh), N).to_raw())
    res = core.seamless_integration(field, scale=14 / mesh.bounding_box_diagonal, round_singularities=N == 4)
    handled = []
    chord_cells = isoline_mesh._chord_cells

    def counting(mesh, triangles, *args):
        rest = chord_cells(mesh, triangles, *args)
        handled.append((len(triangles), len(rest)))
        return rest

    monkeypatch.setattr(isoline_mesh, "_chord_cells", counting)
    fast = core.mesh_isolines(res, mesh)
    given, left = handled[0]
    # most crossed triangles take the direct cut; the cross field follows the edges of
    # bumpy's grid-like triangles, and isolines that run close along one go the general way
    assert given > mesh.n_faces / 4 and left < given / 2
    monkeypatch.setattr(isoline_mesh, "_chord_cells", lambda mesh, triangles, *args: triangles)
    general = core.mesh_isolines(res, mesh)
    assert fast.n_open_regions == general.n_open_regions
    assert len(fast.faces) == len(general.faces) > 100
    assert _polygons_by_position(fast) == _polygons_by_position(general)
