"""Quality figures of polygon meshes (core.quality), checked on meshes whose answers are
known by construction."""

import numpy as np

import core
from core.quality import polygons_are_manifold


def grid(n=4):
    """(V, quads, TriMesh) an n x n grid of unit squares in the plane z = 0."""
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    V = np.c_[x.ravel(), y.ravel(), np.zeros((n + 1) ** 2)]
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    quads = np.c_[a, a + n + 1, a + n + 2, a + 1]
    return V, list(quads), core.TriMesh(V, np.r_[quads[:, :3], quads[:, [0, 2, 3]]])


def test_a_grid_is_regular_at_its_straight_boundary_and_its_corners():
    V, quads, _ = grid()
    assert not core.irregular_vertices(V, quads).any()
    # an L (one corner square removed): its reflex corner has three squares, as it should
    assert not core.irregular_vertices(V, quads[1:]).any()


def test_boundary_and_inner_vertices_with_the_wrong_count_are_irregular():
    # three quads fanned around a vertex of a straight boundary (180 degrees): two belong there
    angles = np.radians([0, 60, 120, 180])
    spokes = np.c_[np.cos(angles), np.sin(angles), np.zeros(4)]
    between = 1.5 * np.c_[np.cos(angles[1:] - np.pi / 6), np.sin(angles[1:] - np.pi / 6), np.zeros(3)]
    V = np.r_[[[0.0, 0, 0]], spokes, between]
    fan = [np.array([0, 1 + k, 5 + k, 2 + k]) for k in range(3)]
    assert core.irregular_vertices(V, fan)[0]
    # a cube: every corner has three quads where four belong
    Vc = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    assert core.irregular_vertices(Vc, [np.array(f) for f in faces]).sum() == 8


def test_manifold_is_judged_on_the_polygons_themselves():
    V, quads, _ = grid()
    assert polygons_are_manifold(quads)
    turned = quads[:5] + [quads[5][::-1]] + quads[6:]
    assert not polygons_are_manifold(turned)
    assert not polygons_are_manifold(quads + [quads[3]])  # an edge in three polygons
    assert not polygons_are_manifold([np.array([0, 1, 6, 1, 5])])  # a corner twice
    # two squares touching at one corner: two fans at that vertex
    assert not polygons_are_manifold([quads[0], quads[5]])
    assert polygons_are_manifold([quads[0], quads[1]])


def test_jacobian_flips_and_flat_distance():
    V, quads, reference = grid()
    q = core.mesh_quality(V, quads, reference, samples=2000)
    assert q.jacobian_flips == 0 and q.hausdorff_flat < 1e-12 and q.manifold
    dented = V.copy()
    dented[6] = [1.8, 1.8, 0]  # corner (1, 1) pushed into the square across: that one is no longer convex
    q = core.mesh_quality(dented, quads, reference, samples=2000)
    assert q.jacobian_flips >= 1
    lifted = V.copy()
    lifted[12, 2] = 1.0  # a bump in the middle: flat triangles and bilinear patches both leave the plane
    q = core.mesh_quality(lifted, quads, reference, samples=2000)
    assert np.isclose(q.hausdorff_flat * reference.bounding_box_diagonal, 1.0)
