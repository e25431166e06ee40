import numpy as np
import pytest

import core
from conftest import load_mesh, tetrahedron, two_components

EXPECTED = {  # chi, genus, boundary loops
    "bumpy.off": (2, 0, 0), "chipped-torus.obj": (-1, 1, 1), "decimated-knight.off": (2, 0, 0),
    "half-torus.obj": (0, 0, 2), "loop.obj": (0, 0, 2), "plane.obj": (1, 0, 1),
    "rocker-arm1250.off": (0, 1, 0), "spherers.obj": (2, 0, 0), "torus.obj": (0, 1, 0),
    "train-station.off": (0, 0, 2), "vase.off": (1, 0, 1),
}


def test_topology_of_shared_meshes(mesh_name):
    m = load_mesh(mesh_name)
    assert (m.euler_characteristic, m.genus, len(m.boundary_loops)) == EXPECTED[mesh_name]
    # EF[:,0] is the face where the edge runs EV0 -> EV1, EF[:,1] the one where it runs back
    he_from, he_to = m.F.ravel(), m.F[:, [1, 2, 0]].ravel()
    h0 = m.EH[:, 0]
    assert np.array_equal(he_from[h0], m.EV[:, 0]) and np.array_equal(he_to[h0], m.EV[:, 1])
    assert np.array_equal(h0 // 3, m.EF[:, 0])
    inner = m.EH[:, 1] >= 0
    assert np.array_equal(he_from[m.EH[inner, 1]], m.EV[inner, 1])
    assert np.array_equal(m.EF[~inner, 1], -np.ones((~inner).sum()))
    # FE[f,k] is the edge of half-edge F[f,k] -> F[f,k+1]
    ev = m.EV[m.FE.ravel()]
    assert np.array_equal(np.sort(ev, axis=1), np.sort(np.stack([he_from, he_to], 1), axis=1))
    # boundary loops follow boundary edges
    for loop in m.boundary_loops:
        pairs = set(map(tuple, m.EV[m.is_boundary_edge]))
        assert all((a, b) in pairs for a, b in zip(loop, np.roll(loop, -1)))


def test_one_rings_are_counter_clockwise(mesh_name):
    m = load_mesh(mesh_name)
    indptr, corners = m.vertex_one_rings()
    succ = m.corner_ccw_successor()
    for v in np.flatnonzero(m.is_referenced)[::37]:
        ring = corners[indptr[v]:indptr[v + 1]]
        assert np.all(m.F.ravel()[ring] == v)
        assert np.array_equal(succ[ring[:-1]], ring[1:])
        if m.is_boundary_vertex[v]:
            assert m.twin[ring[0]] == -1 and succ[ring[-1]] == -1


def test_tiny_meshes():
    m = core.TriMesh(*tetrahedron())
    assert (m.n_edges, m.euler_characteristic, m.genus, m.boundary_loops) == (6, 2, 0, [])
    tri = core.TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    assert tri.euler_characteristic == 1 and len(tri.boundary_loops) == 1
    assert list(tri.boundary_loops[0]) == [0, 1, 2]
    np.testing.assert_allclose(tri.corner_angles, [[np.pi / 2, np.pi / 4, np.pi / 4]])


def test_unreferenced_vertices_are_ignored():
    V, F = tetrahedron()
    V = np.vstack([V, [[5, 5, 5], [np.nan, 0, 0]]])  # loose vertices, one even NaN
    m = core.TriMesh(V, F)
    assert m.n_vertices == 4 and m.euler_characteristic == 2
    assert list(m.vertex_component[4:]) == [-1, -1]


def test_two_components():
    m, _ = two_components()
    assert m.n_components == 2
    assert list(m.component_euler_characteristics()) == [2, 0]
    assert list(m.component_genera()) == [0, 1]
    assert m.euler_characteristic == 2


def _moebius(n=12):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    V = []
    for a in t:
        for s in (-0.3, 0.3):
            V.append([(1 + s * np.cos(a / 2)) * np.cos(a), (1 + s * np.cos(a / 2)) * np.sin(a), s * np.sin(a / 2)])
    F = []
    for i in range(n):
        a0, a1 = 2 * i, 2 * i + 1
        if i < n - 1:
            b0, b1 = 2 * i + 2, 2 * i + 3
        else:
            b0, b1 = 1, 0  # the half twist
        F += [[a0, b0, a1], [a1, b0, b1]]
    return np.array(V), np.array(F)


BAD_MESHES = {
    "empty": (np.zeros((0, 3)), np.zeros((0, 3), int), core.MeshError, "empty"),
    "out of range": ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 3]], core.MeshError, "outside"),
    "nan": ([[0, 0, 0], [1, np.nan, 0], [0, 1, 0]], [[0, 1, 2]], core.MeshError, "NaN"),
    "quads": ([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]], core.MeshError, "triangles"),
    "repeated vertex": ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 1]], core.DegenerateFaceError, "same vertex"),
    "zero area": ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], core.DegenerateFaceError, "zero area"),
    "non-manifold edge": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]],
        [[0, 1, 2], [1, 0, 3], [0, 1, 4]], core.NonManifoldError, "more than two faces"),
    "non-manifold vertex": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]],
        [[0, 1, 2], [0, 3, 4]], core.NonManifoldError, "fans"),
    "flipped face": (
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]],
        [[0, 1, 2], [1, 2, 3]], core.OrientationError, "opposite orientations"),
    "moebius": (*_moebius(), core.NonOrientableError, "not orientable"),
}


@pytest.mark.parametrize("case", sorted(BAD_MESHES))
def test_bad_meshes_raise_clear_errors(case):
    V, F, error, words = BAD_MESHES[case]
    with pytest.raises(error, match=words):
        core.TriMesh(V, F)
    assert issubclass(error, core.DirectionalError)


def test_the_callers_arrays_are_neither_changed_nor_frozen():
    # a TriMesh and a field keep copies: the caller's arrays stay writable, and changing
    # them afterwards changes neither
    V, F = tetrahedron()
    V = np.ascontiguousarray(V, dtype=np.float64)
    mesh = core.TriMesh(V, F)
    assert V.flags.writeable
    V[0] = [5.0, 5.0, 5.0]
    assert np.array_equal(mesh.V[0], [0.0, 0.0, 0.0])
    bundle = core.FaceTangentBundle(mesh)
    raw = np.ones((mesh.n_faces, 4), dtype=np.complex128)
    field = core.CartesianField.from_raw(bundle, raw)
    raw[:] = 2.0
    assert np.all(field.raw == 1.0) and raw.flags.writeable
