import numpy as np
import pytest

import core
from core.mirroring import half_at_plane, mirror_welded

from conftest import MESH_FILES, load_mesh


def _plane_through(mesh, seed):
    """A plane through the middle of the mesh with a random normal."""
    rng = np.random.default_rng(seed)
    normal = rng.normal(size=3)
    return mesh.V[mesh.is_referenced].mean(axis=0), normal / np.linalg.norm(normal)


@pytest.mark.parametrize("name", MESH_FILES)
def test_the_two_halves_of_a_mesh_make_it_up(name):
    """Cut by a plane in any direction, each side is a valid mesh lying on its side, cut
    along the plane, and the two sides' areas and feature lengths add up to the input's."""
    mesh = load_mesh(name)
    point, normal = _plane_through(mesh, seed=len(name))
    sharp = core.sharp_edges(mesh, np.radians(30))
    area, feature_length = 0.0, 0.0
    for side in (normal, -normal):
        half = half_at_plane(mesh, point, side)
        cut = half.mesh
        distance = (cut.V - point) @ side
        assert distance.min() > -1e-9 * mesh.bounding_box_diagonal
        assert np.all(np.abs(distance[half.on_plane]) < 1e-12 * mesh.bounding_box_diagonal)
        # the new boundary runs in the plane; the input's boundary stays where it was
        new_boundary = cut.is_boundary_edge & half.on_plane[cut.EV].all(axis=1)
        assert new_boundary.any()
        area += cut.face_areas.sum()
        edges = half.edges_of(mesh, sharp)
        feature_length += np.linalg.norm(cut.V[cut.EV[edges, 0]] - cut.V[cut.EV[edges, 1]], axis=1).sum()
        # every triangle lies in (or, moved onto the plane, next to) the face it is a piece of
        normals = mesh.face_normals[half.face_origin]
        assert np.all(np.einsum("ij,ij->i", cut.face_normals, normals) > np.cos(np.radians(10)))
    # vertices moved onto the plane change the area a little, never much
    assert area == pytest.approx(mesh.face_areas.sum(), rel=2e-2)
    sharp_length = np.linalg.norm(mesh.V[mesh.EV[sharp, 0]] - mesh.V[mesh.EV[sharp, 1]], axis=1).sum()
    assert feature_length == pytest.approx(sharp_length, rel=2e-2, abs=1e-9)


def test_a_plane_that_misses_the_mesh_is_refused():
    mesh = load_mesh("torus.obj")
    with pytest.raises(core.MeshError, match="positive side"):
        half_at_plane(mesh, mesh.V.max(axis=0) + 1, [1, 1, 1])


def test_a_half_mirrored_and_welded_is_the_whole_surface():
    """The bumpy mesh, symmetric about x = 0: its half mirrored back is a closed surface
    of the input's Euler characteristic, and symmetric to the bit."""
    mesh = load_mesh("bumpy.off")
    half = half_at_plane(mesh, [0, 0, 0], [1, 0, 0])
    V, faces = mirror_welded(half.mesh.V, list(half.mesh.F), [0, 0, 0], [1, 0, 0], half.on_plane)
    whole = core.TriMesh(V, np.array(faces))
    assert whole.euler_characteristic == mesh.euler_characteristic and not len(whole.boundary_loops)
    assert whole.face_areas.sum() == pytest.approx(mesh.face_areas.sum(), rel=1e-2)
    _assert_mirror_symmetric(V, faces, [1, 0, 0])


def _assert_mirror_symmetric(V, faces, normal):
    """Every vertex's mirror image is a vertex and every polygon's a polygon (reversed)."""
    normal = np.asarray(normal, dtype=np.float64)
    image = V - 2 * (V @ normal)[:, None] * normal
    key = {tuple(np.round(v, 9)): i for i, v in enumerate(V)}
    to = np.array([key.get(tuple(np.round(v, 9)), -1) for v in image])
    assert np.all(to >= 0)
    polygons = {tuple(np.roll(f, -np.argmin(f))) for f in faces}
    for f in faces:
        g = to[np.asarray(f)[::-1]]
        assert tuple(np.roll(g, -np.argmin(g))) in polygons


@pytest.mark.parametrize("name, normal, target", [("bumpy.off", [1, 0, 0], 1000), ("spherers.obj", [0, 1, 0], 600)])
def test_a_symmetric_remesh_is_exactly_symmetric_and_as_good(name, normal, target):
    """Remeshed with a symmetry plane, the result is pure quads, a valid surface of the
    input's shape, mirror-symmetric to the bit, with no irregular vertex on the plane,
    and its quads about as good as without symmetry (measured on bumpy at 1,000: 40
    against 32 irregular vertices, 5.6 against 4.8 degrees)."""
    mesh = load_mesh(name)
    assert core.mirror_symmetry(core.FaceTangentBundle(mesh), [0, 0, 0], normal).mirror is not None
    free = core.quad_remesh(mesh, target)
    mirrored = core.quad_remesh(mesh, target, symmetry=([0, 0, 0], normal))
    assert mirrored.pure_quad and mirrored.valid, mirrored.message
    _assert_mirror_symmetric(mirrored.V, mirrored.faces, normal)
    quality = core.mesh_quality(mirrored.V, mirrored.faces, mesh, samples=20_000)
    reference = core.mesh_quality(free.V, free.faces, mesh, samples=20_000)
    assert quality.manifold and quality.euler_characteristic == mesh.euler_characteristic
    assert quality.irregular_vertices <= 1.5 * reference.irregular_vertices + 8
    assert quality.mean_angle_deviation <= reference.mean_angle_deviation + 1.5
    assert quality.hausdorff_symmetric <= 1.5 * reference.hausdorff_symmetric
    valence = np.bincount(np.concatenate(mirrored.faces), minlength=len(mirrored.V))
    assert np.all(valence[np.abs(mirrored.V @ normal) < 1e-12] == 4)
    assert abs(len(mirrored.faces) - target) < 0.25 * target


def test_symmetry_combines_with_curvature_alignment():
    """Refused while symmetry made only the field symmetric; the mirrored half takes it."""
    mesh = load_mesh("bumpy.off")
    result = core.quad_remesh(mesh, 800, curvature_weight=1.0, symmetry=([0, 0, 0], [1, 0, 0]))
    assert result.valid, result.message
    _assert_mirror_symmetric(result.V, result.faces, [1, 0, 0])
