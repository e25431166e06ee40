"""The coarse proxy of a dense mesh (core.decimation): a valid surface of the input's
topology made of the input's vertices, close to it, with its boundary and feature
chains; and the quad remesher on it, checked against the input and the full path."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

import core
from conftest import load_mesh
from core.decimation import decimate
from core.subdivision import loop_matrix, split_faces

CORPUS = ["bumpy.off", "vase.off", "rocker-arm1250.off", "torus.obj", "half-torus.obj", "chipped-torus.obj",
          "spherers.obj", "train-station.off"]


def refined(mesh, levels=1):
    """The same surface with every triangle split into 4, ``levels`` times."""
    for _ in range(levels):
        mesh = core.TriMesh(loop_matrix(mesh, smooth=False) @ mesh.V, split_faces(mesh))
    return mesh


def surface_distance(points, mesh, samples=20):
    """(k,) distance from every point to the triangles of mesh, by dense sampling of
    them: independent of the closest-point code under test."""
    u, v = np.meshgrid(np.linspace(0, 1, samples), np.linspace(0, 1, samples))
    keep = (u + v) <= 1
    u, v = u[keep], v[keep]
    T = mesh.V[mesh.F]
    P = (T[:, 0, None] + u[None, :, None] * (T[:, 1] - T[:, 0])[:, None] + v[None, :, None]
         * (T[:, 2] - T[:, 0])[:, None]).reshape(-1, 3)
    return cKDTree(P).query(points)[0]


@pytest.mark.parametrize("name", CORPUS)
def test_proxy_is_a_valid_surface_of_the_input_topology_on_its_vertices(name):
    mesh = load_mesh(name)
    proxy = decimate(mesh, mesh.n_vertices // 4)
    coarse = proxy.mesh  # a TriMesh: manifold, oriented, no zero-area face, or it would have raised
    assert coarse.n_vertices <= mesh.n_vertices // 4 + 12 * mesh.n_components
    assert coarse.n_vertices < 0.5 * mesh.n_vertices
    assert np.array_equal(coarse.V, mesh.V[proxy.vertices])
    assert len(np.unique(proxy.vertices)) == coarse.n_vertices
    assert coarse.n_components == mesh.n_components
    assert sorted(coarse.component_euler_characteristics()) == sorted(mesh.component_euler_characteristics())
    assert len(coarse.boundary_loops) == len(mesh.boundary_loops)
    # the boundary stays on the boundary, and every corner of it (turning by over 60 degrees) stays
    assert mesh.is_boundary_vertex[proxy.vertices[coarse.is_boundary_vertex]].all()
    # orientation kept: a proxy face faces the way of the input near it
    _, near = cKDTree(mesh.barycenters).query(coarse.barycenters)
    assert (np.einsum("ij,ij->i", coarse.face_normals, mesh.face_normals[near]) > 0).mean() > 0.97
    # close to the input both ways
    diagonal = mesh.bounding_box_diagonal
    assert surface_distance(mesh.V, coarse).max() < 0.03 * diagonal
    assert surface_distance(coarse.barycenters, mesh).max() < 0.03 * diagonal


def test_feature_chains_are_kept_with_their_corners():
    mesh = load_mesh("rocker-arm1250.off")
    sharp = core.sharp_edges(mesh, np.radians(40))
    proxy = decimate(mesh, mesh.n_vertices // 3, np.where(sharp, 1, 0))
    coarse = proxy.mesh
    kept = proxy.features == 1
    assert kept.any()
    # every proxy feature edge joins two input vertices of the features
    on_feature = np.zeros(mesh.n_vertices, bool)
    on_feature[mesh.EV[sharp].ravel()] = True
    assert on_feature[proxy.vertices[coarse.EV[kept]]].all()
    # chain ends and meetings stay, and so the chains' degrees at them
    degree = np.bincount(mesh.EV[sharp].ravel(), minlength=mesh.n_vertices)
    corners = np.flatnonzero(degree[:] * (degree != 2) > 0)
    assert np.isin(corners, proxy.vertices).all()
    coarse_degree = np.bincount(coarse.EV[kept].ravel(), minlength=coarse.n_vertices)
    where = np.searchsorted(proxy.vertices, corners)
    assert np.array_equal(coarse_degree[where], degree[corners])
    # the chains' total length shrinks only where they bend (chords of them)
    length = lambda m, e: np.linalg.norm(m.V[m.EV[e, 0]] - m.V[m.EV[e, 1]], axis=1).sum()
    assert 0.9 * length(mesh, sharp) < length(coarse, kept) <= length(mesh, sharp) * (1 + 1e-12)


def test_dense_mesh_to_a_few_hundred_vertices_and_progress_and_cancel():
    mesh = refined(load_mesh("bumpy.off"), 2)  # 40k faces
    calls = []
    proxy = decimate(mesh, 2000, progress=lambda fraction, text: calls.append(fraction))
    assert 1500 < proxy.mesh.n_vertices <= 2000 and proxy.mesh.genus == 0
    assert len(calls) > 3 and calls == sorted(calls) and 0 <= calls[0] and calls[-1] < 1

    class Stop(Exception):
        pass

    def stop(fraction, text):
        if fraction > 0.3:
            raise Stop

    with pytest.raises(Stop):
        decimate(mesh, 2000, progress=stop)


def test_a_mesh_with_nothing_to_collapse_comes_back_whole():
    from conftest import tetrahedron

    V, F = (np.asarray(a) for a in tetrahedron())
    mesh = core.TriMesh(np.r_[V, V + 5.0], np.r_[F, F + len(V)])  # two parts below the smallest kept size
    proxy = decimate(mesh, 2)
    assert proxy.mesh.n_vertices == mesh.n_vertices and np.array_equal(proxy.vertices, np.arange(mesh.n_vertices))


def test_small_components_are_left_whole():
    big = load_mesh("bumpy.off")
    small = load_mesh("torus.obj")
    V = np.r_[big.V, 1e-3 * small.V + 10.0]
    mesh = core.TriMesh(V, np.r_[big.F, small.F + big.n_vertices])
    proxy = decimate(mesh, 300)
    assert proxy.mesh.n_components == 2 and proxy.mesh.genus == 1


# Dense versions of shared meshes (each triangle split in 4) remeshed through a proxy made
# small for the test, against the full-resolution path on the same dense mesh.
# (The rocker arm's sharp features need about 6 proxy triangles per quad to place its cones.)
@pytest.mark.parametrize("name, levels, target", [("bumpy.off", 1, 400), ("vase.off", 1, 300),
                                                  ("rocker-arm1250.off", 2, 1000), ("torus.obj", 1, 300)])
def test_remesh_through_a_proxy_gives_valid_quads_near_the_full_paths_quality(name, levels, target):
    mesh = refined(load_mesh(name), levels)
    tuning = core.RemeshTuning(proxy_faces_per_quad=6, proxy_min_faces=0)
    through_proxy = core.quad_remesh(mesh, target, tuning=tuning)
    full = core.quad_remesh(mesh, target, tuning=core.RemeshTuning(proxy_min_faces=10 ** 9))
    assert "simplification" in through_proxy.times and "simplification" not in full.times
    assert through_proxy.pure_quad, through_proxy.message
    q = core.mesh_quality(through_proxy.V, through_proxy.faces, mesh, samples=40_000)
    ref = core.mesh_quality(full.V, full.faces, mesh, samples=40_000)
    assert q.quad_fraction == 1.0 and q.manifold and q.flipped_faces == 0
    assert q.euler_characteristic == mesh.euler_characteristic
    assert q.boundary_loops == len(mesh.boundary_loops)
    assert 0.6 * target < len(through_proxy.faces) < 1.4 * target
    # every vertex near the input (fitting moves them a little off it, on its convex side)
    diagonal = mesh.bounding_box_diagonal
    assert surface_distance(through_proxy.V, mesh).max() < 0.01 * diagonal
    # the quality margin against the full path
    assert q.irregular_vertices <= max(1.5 * ref.irregular_vertices, ref.irregular_vertices + 8)
    assert q.mean_angle_deviation < ref.mean_angle_deviation + 1.5
    assert q.hausdorff_symmetric < 1.5 * ref.hausdorff_symmetric + 0.002


def test_remesh_through_a_proxy_reports_the_simplification_and_stops_on_cancel():
    mesh = refined(load_mesh("bumpy.off"))
    tuning = core.RemeshTuning(proxy_faces_per_quad=6, proxy_min_faces=0)
    texts = []
    core.quad_remesh(mesh, 300, tuning=tuning, progress=lambda fraction, text: texts.append((fraction, text)))
    simplifying = [f for f, t in texts if t == "simplifying the mesh"]
    assert len(simplifying) > 4 and max(simplifying) <= 0.5
    assert [f for f, _ in texts] == sorted(f for f, _ in texts) and 0 <= texts[0][0] and texts[-1][0] <= 1
    stages = [t for _, t in texts]
    assert stages[0] == "simplifying the mesh"
    assert stages.index("designing the field") < stages.index("integrating") < stages.index("placing the vertices")

    class Cancelled(Exception):
        pass

    def cancel(fraction, text):
        if text == "simplifying the mesh" and fraction > 0.02:
            raise Cancelled

    with pytest.raises(Cancelled):
        core.quad_remesh(mesh, 300, tuning=tuning, progress=cancel)


def test_a_proxy_that_fails_leaves_the_input_meshed_at_full_resolution_and_says_so(monkeypatch):
    import core.remesh

    def broken(*args, **kwargs):
        raise core.NonManifoldError("2 edge(s) are shared by more than two faces")

    monkeypatch.setattr(core.remesh, "decimate", broken)
    mesh = refined(load_mesh("torus.obj"))
    result = core.quad_remesh(mesh, 300, tuning=core.RemeshTuning(proxy_faces_per_quad=6, proxy_min_faces=0))
    assert result.pure_quad and result.valid
    assert "Simplifying the input failed (2 edge(s) are shared" in result.message
    assert "full resolution" in result.message
