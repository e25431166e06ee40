"""core.repair_mesh: scans and exports with the usual defects become meshes TriMesh
accepts, with every change said, and remesh to valid quads."""

import numpy as np
import pytest

import core
from conftest import load_mesh, tetrahedron


def _directed_edges_unique(F):
    """Independent check of an oriented 2-manifold's edges: every directed edge once, every
    undirected edge at most twice."""
    start, end = F.ravel(), F[:, [1, 2, 0]].ravel()
    directed = np.unique(np.stack([start, end], axis=1), axis=0)
    undirected, counts = np.unique(np.sort(np.stack([start, end], axis=1), axis=1), axis=0, return_counts=True)
    return len(directed) == len(start) and counts.max() <= 2


def scan_like():
    """bumpy (closed), the torus turned inside out, and a half-size bumpy touching bumpy at
    one vertex, with the defects of a scan: holes, faces flipped at random, fins on edges
    (non-manifold), duplicate faces, zero-area and repeated-vertex faces, floating specks,
    loose vertices and one vertex at NaN.

    Returns V, F and the number of parts a repair should keep."""
    rng = np.random.default_rng(3)
    bumpy, torus = load_mesh("bumpy.off"), load_mesh("torus.obj")
    V = [bumpy.V, torus.V + [6.0, 0, 0]]
    F = [bumpy.F.copy(), torus.F[:, ::-1] + len(bumpy.V)]
    n = len(bumpy.V) + len(torus.V)
    touch = int(np.argmax(bumpy.V[:, 0]))  # the small bumpy hangs from bumpy's rightmost vertex
    small = bumpy.V * 0.5
    far = int(np.argmin(small[:, 0]))
    small = small - small[far] + bumpy.V[touch]
    small_F = bumpy.F + n
    small_F = np.where(small_F == far + n, touch, small_F)
    V.append(small)
    F.append(small_F)
    n += len(small)
    F0 = np.concatenate(F)
    indptr, around = bumpy.vertex_faces()
    holes = np.concatenate([around[indptr[v]:indptr[v + 1]] for v in (10, 200, 900)])  # three holes in bumpy
    keep = np.ones(len(F0), dtype=bool)
    keep[holes] = False
    F0 = F0[keep]
    flip = rng.random(len(F0)) < 0.1
    F0[flip] = F0[flip][:, ::-1]
    extra = []
    fins = rng.choice(len(bumpy.F) - 200, 6, replace=False)
    for i, f in enumerate(fins):  # a fin: a third face on one of bumpy's edges
        a, b = bumpy.F[f, 0], bumpy.F[f, 1]
        V.append(((bumpy.V[a] + bumpy.V[b]) / 2 + bumpy.face_normals[f] * 0.05)[None])
        extra.append([a, b, n])
        n += 1
    extra += list(F0[:5]) + [F0[7][::-1]]  # duplicates, one turned
    extra += [[0, 0, 1], [2, 3, 3]]  # a repeated vertex
    V.append(np.array([[9.0, 9, 9], [9.5, 9, 9], [10.0, 9, 9]]))  # collinear: zero area
    extra.append([n, n + 1, n + 2])
    n += 3
    specks = rng.normal(size=(20, 3)) * 3
    for p in specks:  # floating specks of one tiny triangle
        V.append(p + 1e-3 * rng.normal(size=(3, 3)))
        extra.append([n, n + 1, n + 2])
        n += 3
    V.append(rng.normal(size=(40, 3)))  # loose vertices
    n += 40
    V.append(np.array([[np.nan, 0, 0], [1, 2, 3], [1, 2, 4]]))
    extra.append([n, n + 1, n + 2])
    n += 3
    return np.concatenate(V), np.concatenate([F0, np.array(extra)]).astype(np.int64), 3


def test_a_scan_like_mesh_is_repaired_into_a_valid_mesh_saying_what_changed():
    V, F, parts = scan_like()
    V_in, F_in = V.copy(), F.copy()
    with pytest.raises(core.MeshError):
        core.TriMesh(V, F)
    repair = core.repair_mesh(V, F)
    mesh = repair.mesh
    assert np.array_equal(V, V_in, equal_nan=True) and np.array_equal(F, F_in)  # the input is not changed
    assert _directed_edges_unique(mesh.F)
    assert mesh.n_components == parts
    # every vertex is a copy of an input vertex; every face an input face, flipped or not
    assert np.array_equal(mesh.V, V[repair.vertex_origin])
    as_input = repair.vertex_origin[mesh.F]
    same = np.sort(as_input, axis=1) == np.sort(F[repair.face_origin], axis=1)
    assert same.all()
    # closed parts face outward: their enclosed volume is positive
    for c in range(mesh.n_components):
        faces = mesh.F[mesh.face_component == c]
        P = mesh.V[faces]
        volume = np.einsum("ij,ij->", P[:, 0], np.cross(P[:, 1], P[:, 2])) / 6
        if mesh.component_boundary_counts()[c] == 0:
            assert volume > 0
    words = " ".join(repair.changes)
    for said in ("NaN", "use a vertex twice", "zero area", "repeat another face",
                 "more than two", "flipped", "split 1 vertex", "small part", "no face uses"):
        assert said in words, said
    # the torus, given inside out, is turned back: no flip count less than its faces
    assert repair.flipped.sum() >= len(load_mesh("torus.obj").F)


def test_a_repaired_scan_remeshes_to_valid_quads_part_by_part():
    V, F, parts = scan_like()
    mesh = core.repair_mesh(V, F).mesh
    assert mesh.n_components == parts and len(mesh.boundary_loops) >= 3
    result = core.quad_remesh(mesh, 900)
    assert result.valid, result.message
    fan = [[f[0], f[i], f[i + 1]] for f in result.faces for i in range(1, len(f) - 1)]
    quads = core.TriMesh(result.V, np.array(fan))
    assert quads.n_components == parts
    assert sorted(quads.component_euler_characteristics()) == sorted(mesh.component_euler_characteristics())


@pytest.mark.parametrize("name", ["bumpy.off", "torus.obj", "chipped-torus.obj", "half-torus.obj"])
def test_a_valid_mesh_is_left_as_it_is(name):
    mesh = load_mesh(name)
    repair = core.repair_mesh(mesh.V, mesh.F, smallest_part=0)
    assert repair.changes == [] and repair.message == "The mesh needed no repair."
    assert np.array_equal(repair.mesh.F, mesh.F) and np.array_equal(repair.mesh.V, mesh.V)


def test_a_moebius_strip_is_cut_where_it_cannot_be_oriented():
    k = 12
    angle = np.linspace(0, 2 * np.pi, k, endpoint=False)
    ring = np.stack([np.cos(angle), np.sin(angle), np.zeros(k)], axis=1)
    twist = np.stack([np.cos(angle / 2) * np.cos(angle), np.cos(angle / 2) * np.sin(angle), np.sin(angle / 2)], 1)
    V = np.concatenate([ring + 0.2 * twist, ring - 0.2 * twist])
    F = []
    for i in range(k):
        j = (i + 1) % k
        top_j, bottom_j = (j, k + j) if j else (k, 0)  # after a full turn the strip's sides swap
        F += [[i, k + i, bottom_j], [i, bottom_j, top_j]]
    with pytest.raises(core.NonOrientableError):
        core.TriMesh(V, F)
    repair = core.repair_mesh(V, F, smallest_part=0)
    assert _directed_edges_unique(repair.mesh.F)
    assert "cannot be oriented" in repair.message
    assert repair.mesh.n_faces >= 2 * k - 2


def test_nothing_left_and_shapes_are_refused_clearly():
    V, _ = tetrahedron()
    with pytest.raises(core.MeshError, match="Nothing is left"):
        core.repair_mesh(V, [[0, 0, 1], [1, 2, 2]])
    with pytest.raises(core.MeshError, match="shapes"):
        core.repair_mesh(V[:, :2], [[0, 1, 2]])
