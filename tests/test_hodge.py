import numpy as np
import pytest

import core
from conftest import load_mesh, two_components


def _random_field(tb, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=tb.n_spaces) + 1j * rng.normal(size=tb.n_spaces)


def test_parts_are_orthogonal_and_sum_back(mesh_name):
    tb = core.FaceTangentBundle(load_mesh(mesh_name))
    solver = core.HodgeSolver(tb)
    v = _random_field(tb)
    d = solver.decompose(v)
    norm = solver.inner(v, v)
    for a, b in ((d.exact, d.coexact), (d.exact, d.harmonic), (d.coexact, d.harmonic)):
        assert abs(solver.inner(a, b)) < 1e-10 * norm
    np.testing.assert_allclose(d.exact + d.coexact + d.harmonic, v, atol=1e-12)
    # the parts are what they claim to be
    assert np.abs(core.curl_across_edges(tb, d.exact)).max() < 1e-10
    assert np.abs(core.divergence(tb, d.coexact)).max() < 1e-9 * np.sqrt(norm)
    assert np.abs(core.curl_across_edges(tb, d.harmonic)).max() < 1e-9 * np.sqrt(norm)
    assert np.abs(core.divergence(tb, d.harmonic)).max() < 1e-9 * np.sqrt(norm)


def test_harmonic_dimension_is_the_first_betti_number(mesh_name):
    mesh = load_mesh(mesh_name)
    expected = 2 * mesh.genus + max(len(mesh.boundary_loops) - 1, 0)
    basis = core.harmonic_basis(core.FaceTangentBundle(mesh))
    assert len(basis) == expected


def test_torus_has_two_harmonic_fields_and_gradients_are_exact():
    tb = core.FaceTangentBundle(load_mesh("torus.obj"))
    basis = core.harmonic_basis(tb)
    assert basis.shape == (2, tb.n_spaces)
    solver = core.HodgeSolver(tb)
    gram = np.array([[solver.inner(a, b) for b in basis] for a in basis])
    np.testing.assert_allclose(gram, np.eye(2), atol=1e-9)
    g = tb.gradient_matrix() @ np.sin(3 * tb.mesh.V[:, 0])
    d = solver.decompose(g[0::2] + 1j * g[1::2])
    assert np.abs(d.coexact).max() < 1e-9 and np.abs(d.harmonic).max() < 1e-9


def test_two_components():
    mesh, _ = two_components()
    tb = core.FaceTangentBundle(mesh)
    assert len(core.harmonic_basis(tb)) == 2
    d = core.hodge_decomposition(tb, _random_field(tb, 3))
    assert np.abs(core.curl_across_edges(tb, d.exact)).max() < 1e-10


def test_vertex_bundle_is_refused():
    with pytest.raises(core.UnsupportedError):
        core.HodgeSolver(core.VertexTangentBundle(load_mesh("bumpy.off")))
