import numpy as np
import pytest

import core
from conftest import load_mesh, two_components

BUNDLES = [core.FaceTangentBundle, core.VertexTangentBundle]


@pytest.mark.parametrize("Bundle", BUNDLES)
@pytest.mark.parametrize("N", [1, 4])
def test_power_fields_obey_poincare_hopf(mesh_name, Bundle, N):
    mesh = load_mesh(mesh_name)
    tb = Bundle(mesh)
    for field in (core.power_field(tb, N), core.power_field(tb, N, [0, 7], [1 + 0j, 1j])):
        f = core.principal_matching(field)
        assert f.sing_indices.sum() + f.boundary_indices.sum() == N * mesh.euler_characteristic


@pytest.mark.parametrize("Bundle", BUNDLES)
def test_unconstrained_field_is_globally_optimal(mesh_name, Bundle):
    tb = Bundle(load_mesh(mesh_name))
    best = core.rayleigh_quotient(tb, core.power_field(tb, 4).data, 4)
    for space in (0, tb.n_spaces // 2):
        fixed = core.power_field(tb, 4, [space], [1 + 0j])
        assert best <= core.rayleigh_quotient(tb, fixed.data, 4) + 1e-9


@pytest.mark.parametrize("Bundle", BUNDLES)
def test_hard_constraints_hold_exactly(Bundle):
    tb = Bundle(load_mesh("bumpy.off"))
    rng = np.random.default_rng(0)
    spaces = rng.choice(tb.n_spaces, 20, replace=False)
    directions = np.exp(1j * rng.uniform(0, 2 * np.pi, 20))
    field = core.power_field(tb, 4, spaces, directions)
    raw = field.raw[spaces]
    # one of the N vectors points exactly along the constraint
    err = np.min(np.abs(np.angle(raw / directions[:, None])), axis=1)
    assert err.max() < 1e-9
    # extrinsic constraints give the same field
    ext = tb.to_extrinsic(spaces, directions)
    np.testing.assert_allclose(core.power_field(tb, 4, spaces, ext).data, field.data, atol=1e-12)


def test_soft_weight_moves_monotonically_toward_constraints():
    tb = core.FaceTangentBundle(load_mesh("torus.obj"))
    spaces = np.array([0, 300, 700])
    directions = np.array([1, 1j, np.exp(0.5j)])
    errors = []
    for w in [0.01, 0.1, 1, 10, 100, 1000]:
        f = core.power_field(tb, 4, spaces, directions, hard=False, weights=np.full(3, w))
        errors.append(np.abs(np.angle(f.data[spaces] / directions ** 4)).max())
    assert all(a >= b for a, b in zip(errors, errors[1:]))
    assert errors[-1] < 0.1 * errors[0]


def test_solver_reuses_its_factorization():
    tb = core.FaceTangentBundle(load_mesh("vase.off"))
    solver = core.PowerFieldSolver(tb, 4, [3, 400])
    for directions in ([1, np.exp(0.3j)], [np.exp(0.3j), 1], [1j, np.exp(-1j)]):
        again = solver.solve(directions)
        fresh = core.power_field(tb, 4, [3, 400], directions)
        np.testing.assert_allclose(again.data, fresh.data, atol=1e-12)
        np.testing.assert_allclose(again.data[[3, 400]], np.asarray(directions) ** 4)


def test_components_without_constraints_get_their_optimal_field():
    mesh, _ = two_components()
    tb = core.FaceTangentBundle(mesh)
    n_first = load_mesh("bumpy.off").n_faces
    field = core.power_field(tb, 4, [5], [1 + 0j])
    second = field.data[n_first:]
    assert np.all(np.abs(second) > 0)
    alone = core.power_field(core.FaceTangentBundle(load_mesh("torus.obj")), 4).data
    ratio = second / alone  # same eigenvector up to a unit phase
    np.testing.assert_allclose(ratio, ratio[0], atol=1e-6)
    assert abs(abs(ratio[0]) - 1) < 1e-6
    f = core.principal_matching(field)
    assert f.sing_indices.sum() == 4 * mesh.euler_characteristic


@pytest.mark.parametrize("kwargs, words", [
    (dict(N=0), "N must be"),
    (dict(N=4, spaces=[1, 1], vectors=[1, 1]), "once"),
    (dict(N=4, spaces=[10**7], vectors=[1]), "must be in"),
    (dict(N=4, spaces=[1], vectors=[0j]), "non-zero"),
    (dict(N=4, spaces=[1, 2], vectors=[1]), "Expected 2"),
    (dict(N=4, spaces=[1], vectors=[1], hard=False, weights=[-1]), "positive"),
])
def test_bad_constraints(kwargs, words):
    tb = core.FaceTangentBundle(load_mesh("bumpy.off"))
    with pytest.raises(core.FieldError, match=words):
        core.power_field(tb, **kwargs)


def test_alignment_to_sharp_and_boundary_edges():
    # a cube-like closed mesh: sharp edges by angle, every face touching one gets the edge
    mesh = load_mesh("rocker-arm1250.off")
    sharp = core.sharp_edges(mesh, np.radians(40))
    assert sharp.any() and not sharp[mesh.is_boundary_edge].any()
    faces, directions = core.edge_constraints(mesh, sharp)
    assert len(np.unique(faces)) == len(faces)
    tb = core.FaceTangentBundle(mesh)
    field = core.power_field(tb, 4, faces, directions)
    # one vector of every constrained face lies along its edge
    ext = field.extrinsic()[faces]
    ext /= np.linalg.norm(ext, axis=2, keepdims=True)
    best = np.max(np.abs(np.einsum("ikj,ij->ik", ext, directions)), axis=1)
    assert best.min() > 1 - 1e-9
    vase = load_mesh("vase.off")
    faces, directions = core.edge_constraints(vase, vase.is_boundary_edge)
    assert set(faces) == set(vase.EF[vase.is_boundary_edge, 0])
    with pytest.raises(core.FieldError, match="empty"):
        core.edge_constraints(vase, np.zeros(vase.n_edges, bool))
    flat = core.dihedral_angles(load_mesh("plane.obj"))
    assert flat.max() < 1e-6


def test_smoothing_follows_a_zig_zag_feature_along_its_course():
    # a strip of triangles whose middle line zig-zags around the x axis
    n = 12
    top = np.c_[np.arange(n + 1), np.ones(n + 1), np.zeros(n + 1)]
    middle = np.c_[np.arange(n + 1) + 0.5, 0.2 * (-1.0) ** np.arange(n + 1), np.zeros(n + 1)]
    bottom = np.c_[np.arange(n + 1), -np.ones(n + 1), np.zeros(n + 1)]
    V = np.r_[top, middle, bottom]
    F = []
    for i in range(n):
        t, m, b = i, n + 1 + i, 2 * (n + 1) + i
        F += [[t, m, t + 1], [t + 1, m, m + 1], [m, b, b + 1], [m, b + 1, m + 1]]
    mesh = core.TriMesh(V, np.array(F))
    line = np.zeros(mesh.n_edges, dtype=bool)
    for i in range(n):
        a, b = n + 1 + i, n + 2 + i
        line[np.flatnonzero((mesh.EV == [min(a, b), max(a, b)]).all(axis=1))] = True
    faces, exact = core.edge_constraints(mesh, line)
    faces2, smooth = core.edge_constraints(mesh, line, smoothing=2)
    np.testing.assert_array_equal(faces, faces2)
    off_x = lambda d: np.degrees(np.arccos(np.abs(d[:, 0])))
    inner = np.abs(mesh.barycenters[faces, 0] - n / 2) < n / 2 - 3  # away from the chain's ends
    assert off_x(exact)[inner].min() > 20  # every edge is 21.8 degrees off the course
    assert off_x(smooth)[inner].max() < 0.5 * off_x(exact)[inner].min()
    # unit vectors in the faces' planes
    np.testing.assert_allclose(np.linalg.norm(smooth, axis=1), 1.0)
    assert np.abs(np.einsum("ij,ij->i", smooth, mesh.face_normals[faces])).max() < 1e-12
