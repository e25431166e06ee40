import numpy as np
import pytest

import core
from conftest import data, load_field, load_mesh, two_components


def _random_ccw(n, N, rng):
    """Random sets of N vectors per space, in counter-clockwise order, distinct angles."""
    gaps = rng.uniform(0.2, 1.0, size=(n, N))
    angles = np.cumsum(gaps, axis=1) / gaps.sum(axis=1, keepdims=True) * 2 * np.pi
    angles += rng.uniform(0, 2 * np.pi, size=(n, 1))
    return rng.uniform(0.5, 2.0, size=(n, N)) * np.exp(1j * angles)


@pytest.mark.parametrize("N", [1, 2, 3, 4, 6, 7])
def test_representation_round_trips(N):
    rng = np.random.default_rng(N)
    u = rng.normal(size=200) + 1j * rng.normal(size=200)
    rosy = u[:, None] * np.exp(2j * np.pi * np.arange(N) / N)
    power = core.raw_to_power(rosy)
    np.testing.assert_allclose(power, u ** N, rtol=1e-12)
    back = core.power_to_raw(power, N)
    # same set of vectors (up to re-indexing): compare polynomials
    np.testing.assert_allclose(core.raw_to_polyvector(back), core.raw_to_polyvector(rosy), atol=1e-9)
    # a PolyVector of an N-RoSy has only the free coefficient: -u^N
    pv = core.raw_to_polyvector(rosy)
    np.testing.assert_allclose(pv[:, 0], -(u ** N) if N > 0 else 0, rtol=1e-9)
    np.testing.assert_allclose(pv[:, 1:], 0, atol=1e-9 * np.abs(u).max() ** N)
    # general sets survive raw -> PolyVector -> raw, in counter-clockwise order
    raw = _random_ccw(200, N, rng)
    roots = core.polyvector_to_raw(core.raw_to_polyvector(raw))
    ang = np.mod(np.angle(roots), 2 * np.pi)
    assert np.all(np.diff(ang, axis=1) > 0)
    order = np.argsort(np.mod(np.angle(raw), 2 * np.pi), axis=1)
    np.testing.assert_allclose(roots, np.take_along_axis(raw, order, axis=1), atol=1e-8)


@pytest.mark.parametrize("N", [1, 2, 4, 5])
def test_rotation_multiplies_power_by_N_theta(N):
    rng = np.random.default_rng(0)
    raw = rng.normal(size=(50, 1)) * np.exp(2j * np.pi * np.arange(N) / N)
    theta = 0.37
    np.testing.assert_allclose(
        core.raw_to_power(raw * np.exp(1j * theta)), core.raw_to_power(raw) * np.exp(1j * N * theta)
    )


def test_principal_matching_reproduces_bumpy_sings():
    field = core.principal_matching(load_field("bumpy.rawfield"))
    N, elements, indices = core.read_singularities(data("bumpy.sings"))
    assert field.N == N
    assert np.array_equal(field.sing_local_cycles, elements)
    assert np.array_equal(field.sing_indices, indices)


def test_poincare_hopf_for_shared_fields(field_name):
    field = core.principal_matching(load_field(field_name))
    mesh = field.bundle.mesh
    total = field.sing_indices.sum() + field.boundary_indices.sum()
    assert total == field.N * mesh.euler_characteristic
    if not mesh.boundary_loops:
        assert field.sing_indices.sum() == field.N * mesh.euler_characteristic
    # effort is principal and the matching integer
    assert np.all(np.abs(field.effort) <= np.pi + 1e-9)


def test_cycle_sums_are_integral_and_match_indices(field_name):
    """H delta = 2 pi index / N - K, with delta the rotation angles of the field."""
    field = core.principal_matching(load_field(field_name))
    tb, N = field.bundle, field.N
    rotation = field.effort / N
    lhs = tb.cycles @ rotation
    rhs = 2 * np.pi * field.cycle_indices / N - tb.cycle_curvature
    np.testing.assert_allclose(lhs, rhs, atol=1e-6)


def test_vertex_bundle_field_obeys_poincare_hopf():
    for name in ("bumpy.off", "torus.obj", "decimated-knight.off", "vase.off"):
        mesh = load_mesh(name)
        tb = core.VertexTangentBundle(mesh)
        # a constant 3D direction projected on every tangent plane, as a 4-RoSy
        z = tb.to_intrinsic(np.arange(tb.n_spaces), np.tile([0.3, 0.5, 0.8], (tb.n_spaces, 1)))
        field = core.principal_matching(core.CartesianField(tb, 4, "power", z ** 4))
        total = field.sing_indices.sum() + field.boundary_indices.sum()
        assert total == 4 * mesh.euler_characteristic, name


def test_rotation_to_raw_integrates_prescribed_rotations():
    from core._trees import spanning_forest

    tb = core.FaceTangentBundle(load_mesh("torus.obj"))
    N = 4
    rng = np.random.default_rng(3)
    rotation = rng.uniform(-0.3, 0.3, len(tb.adjacency))
    raw = core.rotation_to_raw(tb, rotation, N)
    assert np.allclose(np.abs(raw), 1)
    field = core.principal_matching(core.CartesianField.from_raw(tb, raw))
    # across the integration tree the field rotates by exactly the prescribed angles
    _, parent_edge = spanning_forest(tb.n_spaces, tb.adjacency)
    tree = parent_edge[parent_edge >= 0]
    np.testing.assert_allclose(field.effort[tree], N * rotation[tree], atol=1e-9)
    assert field.sing_indices.sum() == 0


def test_curl_matching_of_a_gradient_field_has_no_curl():
    tb = core.FaceTangentBundle(load_mesh("bumpy.off"))
    G = tb.gradient_matrix()
    u = G @ tb.mesh.V[:, 0]
    v = G @ (tb.mesh.V[:, 1] + 0.3 * np.sin(3 * tb.mesh.V[:, 2]))
    gu, gv = u[0::2] + 1j * u[1::2], v[0::2] + 1j * v[1::2]
    vectors = np.stack([gu, gv, -gu, -gv], axis=1)
    order = np.argsort(np.mod(np.angle(vectors), 2 * np.pi), axis=1)
    field = core.curl_matching(core.CartesianField.from_raw(tb, np.take_along_axis(vectors, order, axis=1)))
    # where (grad u, grad v) keeps its handedness across an edge a cyclic shift matches them
    handed = np.sign((np.conj(gu) * gv).imag)
    same = handed[tb.adjacency[:, 0]] == handed[tb.adjacency[:, 1]]
    assert same.mean() > 0.9
    assert np.abs(core.curl(field)[same]).max() < 1e-10


def test_combing_zeroes_matching_off_seams(field_name):
    field = core.principal_matching(load_field(field_name))
    combed, seams = core.combing(field)
    assert np.all(combed.matching[~seams] == 0) and np.all(combed.matching[seams] != 0)
    # the same vectors, re-indexed: same PolyVector, same singularities
    np.testing.assert_allclose(
        core.raw_to_polyvector(combed.raw), core.raw_to_polyvector(field.raw), atol=1e-9
    )
    again = core.principal_matching(combed)
    assert np.array_equal(again.sing_local_cycles, field.sing_local_cycles)
    assert np.array_equal(again.matching % field.N, combed.matching)
    # seams are paths between singularities (and boundaries): they end nowhere else
    mesh = field.bundle.mesh
    seam_edges = mesh.EV[field.bundle.inner_edges[seams]]
    degree = np.bincount(seam_edges.ravel(), minlength=len(mesh.V))
    ends = np.flatnonzero(degree == 1)
    allowed = set(field.sing_local_cycles) | set(np.flatnonzero(mesh.is_boundary_vertex))
    assert set(ends) <= allowed


def test_cut_mesh_is_a_disc_through_singularities(field_name):
    field = core.principal_matching(load_field(field_name))
    cut = core.cut_mesh_with_field_singularities(field)
    cm = core.TriMesh(cut.V, cut.F)
    assert cm.n_components == 1 and cm.euler_characteristic == 1 and len(cm.boundary_loops) == 1
    # every singularity lies on the cut
    assert np.all(np.isin(field.sing_local_cycles, cut.to_original[cm.is_boundary_vertex]))
    # seams lie on the cut
    _, seams = core.combing(field)
    assert np.all(cut.cut_edges[field.bundle.inner_edges[seams]])
    np.testing.assert_array_equal(cut.V, field.bundle.mesh.V[cut.to_original])


def test_the_cut_between_two_singularities_is_their_shortest_path_whatever_the_numbering():
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra

    mesh = load_mesh("spherers.obj")
    a, b = 5, 400
    cut = core.cut_mesh_with_singularities(mesh, [a, b])
    lengths = np.linalg.norm(mesh.V[mesh.EV[:, 1]] - mesh.V[mesh.EV[:, 0]], axis=1)
    weights = sp.csr_matrix((lengths, (mesh.EV[:, 0], mesh.EV[:, 1])), shape=(len(mesh.V),) * 2)
    shortest = dijkstra(weights, directed=False, indices=a)[b]
    assert abs(lengths[cut.cut_edges].sum() - shortest) < 1e-6 * shortest
    # the same cut for the faces and vertices numbered otherwise, corners rotated
    rng = np.random.default_rng(1)
    relabel = rng.permutation(len(mesh.V))
    new_of_old = np.argsort(relabel)
    F = new_of_old[mesh.F[rng.permutation(mesh.n_faces)]]
    F = np.take_along_axis(F, (np.arange(3) + rng.integers(0, 3, len(F))[:, None]) % 3, axis=1)
    other = core.TriMesh(mesh.V[relabel], F)
    again = core.cut_mesh_with_singularities(other, new_of_old[[a, b]])
    key = lambda m, edges: {tuple(sorted(e)) for e in m.EV[edges].tolist()}
    assert {tuple(sorted(relabel[list(e)])) for e in key(other, again.cut_edges)} == key(mesh, cut.cut_edges)


def test_a_cut_that_keeps_the_quads_whole_does_not_depend_on_the_numbering():
    # a grid of unit squares, each two triangles whose diagonal the cut avoids (as for
    # polygon groups): many paths between the singularities and to the boundary are
    # equally short, and the same one must be taken however the mesh is numbered
    n = 10
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    V = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    corner = np.arange(n + 1) * (n + 1)
    a = (corner[:n, None] + np.arange(n)).ravel()
    F = np.r_[np.c_[a, a + n + 1, a + n + 2], np.c_[a, a + n + 2, a + 1]]
    singular = np.array([3 * (n + 1) + 3, 6 * (n + 1) + 7])

    def cut_edges(V, F, singular):
        mesh = core.TriMesh(V, F)
        diagonal = np.linalg.norm(mesh.V[mesh.EV[:, 1]] - mesh.V[mesh.EV[:, 0]], axis=1) > 1.2
        cut = core.cut_mesh_with_singularities(mesh, singular, keep_edges=diagonal)
        assert not np.any(cut.cut_edges & diagonal)
        return {tuple(sorted(map(tuple, mesh.V[e].tolist()))) for e in mesh.EV[cut.cut_edges]}

    given = cut_edges(V, F, singular)
    rng = np.random.default_rng(1)
    for _ in range(5):
        relabel = rng.permutation(len(V))
        new_of_old = np.argsort(relabel)
        G = new_of_old[F[rng.permutation(len(F))]]
        G = np.take_along_axis(G, (np.arange(3) + rng.integers(0, 3, len(G))[:, None]) % 3, axis=1)
        assert cut_edges(V[relabel], G, new_of_old[singular]) == given


def test_cut_without_singularities_still_gives_a_disc():
    mesh = load_mesh("spherers.obj")
    cut = core.cut_mesh_with_singularities(mesh, [])
    assert core.TriMesh(cut.V, cut.F).euler_characteristic == 1


def test_everything_on_two_components():
    mesh, vectors = two_components()
    tb = core.FaceTangentBundle(mesh)
    field = core.principal_matching(core.CartesianField.from_extrinsic(tb, vectors))
    assert field.sing_indices.sum() == 4 * mesh.euler_characteristic
    a = core.principal_matching(load_field("bumpy.rawfield"))
    nA = len(load_mesh("bumpy.off").V)
    assert np.array_equal(field.sing_local_cycles[field.sing_local_cycles < nA], a.sing_local_cycles)
    combed, seams = core.combing(field)
    assert np.all(combed.matching[~seams] == 0)
    cut = core.cut_mesh_with_field_singularities(field)
    cm = core.TriMesh(cut.V, cut.F)
    assert cm.n_components == 2 and list(cm.component_euler_characteristics()) == [1, 1]
    lines = core.trace_streamlines(field, n_seeds=100)
    assert set(np.unique(mesh.face_component[lines.point_face])) == {0, 1}
    V, F, space, _ = core.glyph_mesh(field, sparsity=5)
    assert set(np.unique(mesh.face_component[space])) == {0, 1}


def test_field_shape_errors():
    tb = core.FaceTangentBundle(load_mesh("bumpy.off"))
    with pytest.raises(core.FieldError, match="tangent spaces"):
        core.CartesianField.from_raw(tb, np.ones((3, 4)))
    with pytest.raises(core.FieldError, match="principal_matching"):
        core.CartesianField.from_raw(tb, np.ones((tb.n_spaces, 4))).boundary_indices
