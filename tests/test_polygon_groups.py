import numpy as np
import pytest

import core


def quad_torus(nu=24, nv=12, R=1.0, r=0.4):
    """A torus of nu x nv quads (a Blender-like polygon mesh), fan-triangulated."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    v = np.linspace(0, 2 * np.pi, nv, endpoint=False)
    U, W = np.meshgrid(u, v, indexing="ij")
    V = np.stack([(R + r * np.cos(W)) * np.cos(U), (R + r * np.cos(W)) * np.sin(U), r * np.sin(W)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = i * nv + j
    b = ((i + 1) % nu) * nv + j
    c = ((i + 1) % nu) * nv + (j + 1) % nv
    d = i * nv + (j + 1) % nv
    quads = np.stack([a, b, c, d], -1).reshape(-1, 4)
    polygons = core.PolygonMesh(V, quads)
    return polygons


@pytest.fixture(scope="module")
def grouped():
    pm = quad_torus()
    mesh = core.TriMesh(pm.V, pm.F)
    tb = core.FaceTangentBundle(mesh)
    return tb, core.polygon_groups(tb, pm.triangle_to_face)


def test_transport_is_the_connection_across_diagonals(grouped):
    tb, groups = grouped
    f, g = tb.adjacency[groups.internal].T
    tau = groups.transport
    # a vector carried to f and to g differs by exactly the connection from f to g
    np.testing.assert_allclose(tau[g], tb.connection[groups.internal] * tau[f], atol=1e-12)
    assert np.all(tau[groups.reference] == 1)


@pytest.mark.parametrize("hard", [True, False])
def test_grouped_power_field_round_trips_per_polygon(grouped, hard):
    tb, groups = grouped
    field = core.power_field(tb, 4, [0, 101], [1 + 0j, np.exp(0.4j)], hard=hard, groups=groups)
    raw = field.raw
    back = groups.expand(groups.restrict(raw))  # the same vector sets (labels may rotate)
    np.testing.assert_allclose(core.raw_to_polyvector(back), core.raw_to_polyvector(raw), atol=1e-9)
    matched = core.principal_matching(field)
    np.testing.assert_allclose(matched.effort[groups.internal], 0, atol=1e-9)
    assert matched.sing_indices.sum() == 0
    if hard:
        np.testing.assert_allclose(field.data[[0, 101]], [1, np.exp(1.6j)], atol=1e-12)


def test_unconstrained_grouped_field_is_optimal_among_grouped(grouped):
    tb, groups = grouped
    best = core.rayleigh_quotient(tb, core.power_field(tb, 4, groups=groups).data, 4)
    fixed = core.power_field(tb, 4, [5], [1j], groups=groups)
    assert best <= core.rayleigh_quotient(tb, fixed.data, 4) + 1e-9
    # grouping only restricts the field: never smoother than the free optimum
    assert best >= core.rayleigh_quotient(tb, core.power_field(tb, 4).data, 4) - 1e-9


def test_bad_groups(grouped):
    tb, _ = grouped
    with pytest.raises(core.FieldError, match="polygon id per triangle"):
        core.polygon_groups(tb, np.zeros(3, int))
    far_apart = np.zeros(tb.n_spaces, int)
    far_apart[1:] = np.arange(1, tb.n_spaces) // 2
    far_apart[[0, tb.n_spaces // 2]] = 0
    far_apart = np.unique(far_apart, return_inverse=True)[1]
    with pytest.raises(core.FieldError, match="not connected"):
        core.polygon_groups(tb, far_apart)


def test_index_prescription_keeps_polygons_rigid(grouped):
    tb, groups = grouped
    result = core.index_prescription(tb, 4, [10, 200], [1, -1], groups=groups)
    assert result.error < 1e-9
    np.testing.assert_allclose(result.rotation_angles[groups.internal], 0, atol=1e-12)
    back = groups.expand(groups.restrict(result.field.raw))
    np.testing.assert_allclose(core.raw_to_polyvector(back), core.raw_to_polyvector(result.field.raw), atol=1e-9)
    matched = core.principal_matching(result.field)
    assert list(matched.sing_local_cycles) == [10, 200] and list(matched.sing_indices) == [1, -1]


def test_polygons_stay_uncut_in_seamless_integration(grouped):
    tb, groups = grouped
    field = core.principal_matching(core.index_prescription(tb, 4, [10, 200], [1, -1], groups=groups).field)
    res = core.seamless_integration(field, scale=3.0, groups=groups)
    internal_edges = tb.inner_edges[groups.internal]
    assert not res.cut.cut_edges[internal_edges].any()
    # every polygon corner has one value: triangles of a polygon agree at shared vertices
    mesh = tb.mesh
    for e in internal_edges[:50]:
        f, g = mesh.EF[e]
        for p in mesh.EV[e]:
            wf = res.cut.F[f][list(mesh.F[f]).index(p)]
            wg = res.cut.F[g][list(mesh.F[g]).index(p)]
            assert wf == wg
