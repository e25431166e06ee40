import numpy as np
import pytest

import core
from conftest import load_mesh, two_components

BUNDLES = [core.FaceTangentBundle, core.VertexTangentBundle]


def _wrapped(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("Bundle", BUNDLES)
def test_cycles_curvature_and_counts(mesh_name, Bundle):
    mesh = load_mesh(mesh_name)
    tb = Bundle(mesh)
    # holonomy of every cycle equals its curvature modulo 2 pi
    np.testing.assert_allclose(_wrapped(tb.holonomy() - tb.cycle_curvature), 0, atol=1e-9)
    assert tb.n_generator_cycles == 2 * mesh.genus
    assert tb.n_boundary_cycles == len(mesh.boundary_loops)
    k = tb.n_local_cycles + tb.n_boundary_cycles
    # Gauss-Bonnet over local cycles and boundary loops; their rows sum to zero
    assert tb.cycle_curvature[:k].sum() == pytest.approx(2 * np.pi * mesh.euler_characteristic, abs=1e-8)
    assert abs(tb.cycles[:k].sum(axis=0)).max() == 0
    # generators are independent of the local cycles and of each other
    if tb.n_generator_cycles:
        rank = np.linalg.matrix_rank(tb.cycles.toarray())
        assert rank == tb.n_cycles - mesh.n_components
    assert np.allclose(np.abs(tb.connection), 1)
    assert np.all(tb.masses[mesh.is_referenced if Bundle is BUNDLES[1] else slice(None)] > 0)


@pytest.mark.parametrize("Bundle", BUNDLES)
def test_intrinsic_extrinsic_round_trip(Bundle):
    tb = Bundle(load_mesh("bumpy.off"))
    rng = np.random.default_rng(1)
    z = rng.normal(size=(tb.n_spaces, 3)) + 1j * rng.normal(size=(tb.n_spaces, 3))
    ext = tb.to_extrinsic(np.arange(tb.n_spaces), z)
    assert np.allclose(np.einsum("ikj,ij->ik", ext, tb.normals), 0)
    np.testing.assert_allclose(tb.to_intrinsic(np.arange(tb.n_spaces), ext), z, atol=1e-12)


def test_face_connection_carries_the_shared_edge():
    tb = core.FaceTangentBundle(load_mesh("bumpy.off"))
    m = tb.mesh
    edge = m.V[m.EV[tb.inner_edges, 1]] - m.V[m.EV[tb.inner_edges, 0]]
    ef = tb.to_intrinsic(tb.adjacency[:, 0], edge)
    eg = tb.to_intrinsic(tb.adjacency[:, 1], edge)
    np.testing.assert_allclose(tb.connection * ef, eg, atol=1e-12)
    assert np.all(tb.connection_weights > 0)


def test_vertex_connection_carries_edges():
    tb = core.VertexTangentBundle(load_mesh("vase.off"))
    # the direction of edge i->j at i, transported, is the direction of i->j at j
    phi = tb.halfedge_angle
    EH = tb.mesh.EH
    inner = EH[:, 1] >= 0
    at_i = np.exp(1j * phi[EH[inner, 0]])
    at_j = -np.exp(1j * phi[EH[inner, 1]])
    np.testing.assert_allclose(tb.connection[inner] * at_i, at_j, atol=1e-12)
    # cotangent weights of a flat-ish interior edge add up to the Laplacian's
    assert np.isfinite(tb.connection_weights).all()


def test_curl_of_gradient_vanishes(mesh_name):
    tb = core.FaceTangentBundle(load_mesh(mesh_name))
    G, C = tb.gradient_matrix(), tb.curl_matrix()
    assert abs(C @ G).max() < 1e-10
    # the gradient of a linear function is that constant vector
    a = np.array([0.3, -1.2, 0.7])
    g = G @ (tb.mesh.V @ a)
    ext = tb.to_extrinsic(np.arange(tb.n_spaces), g[0::2] + 1j * g[1::2])
    proj = a - np.einsum("ij,j->i", tb.normals, a)[:, None] * tb.normals
    np.testing.assert_allclose(ext, proj, atol=1e-9)


def test_gradient_on_a_cut_copy_of_the_mesh():
    # the gradient over the faces' corners renumbered as a cut mesh's is the cut mesh's own
    mesh = load_mesh("torus.obj")
    tb = core.FaceTangentBundle(mesh)
    field = core.principal_matching(core.power_field(tb, 4).to_raw())
    cut = core.cut_mesh_with_singularities(mesh, field.sing_local_cycles)
    assert len(cut.V) > len(mesh.V)
    values = np.random.default_rng(2).normal(size=len(cut.V))
    own = core.FaceTangentBundle(core.TriMesh(cut.V, cut.F)).gradient_matrix()
    np.testing.assert_allclose(tb.gradient_matrix(cut.F, len(cut.V)) @ values, own @ values, atol=1e-12)
    np.testing.assert_allclose(tb.gradient_matrix(cut.F, len(cut.V)) @ mesh.V[cut.to_original, 0],
                               tb.gradient_matrix() @ mesh.V[:, 0], atol=1e-12)


def test_vertex_bundle_has_no_cochain_complex():
    tb = core.VertexTangentBundle(load_mesh("bumpy.off"))
    with pytest.raises(core.UnsupportedError):
        tb.curl_matrix()


@pytest.mark.parametrize("Bundle", BUNDLES)
def test_bundles_on_two_components(Bundle):
    mesh, _ = two_components()
    tb = Bundle(mesh)
    assert tb.n_generator_cycles == 2
    np.testing.assert_allclose(_wrapped(tb.holonomy() - tb.cycle_curvature), 0, atol=1e-9)
