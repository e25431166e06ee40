"""PolyVector, curl-reduced, conjugate, mixed-integer, frame and mirror-symmetric fields."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

import core
from conftest import load_mesh

CLOSED_MESHES = ["bumpy.off", "decimated-knight.off", "rocker-arm1250.off", "spherers.obj", "torus.obj"]


def _random_constraints(n_spaces, count, seed):
    rng = np.random.default_rng(seed)
    spaces = rng.choice(n_spaces, count, replace=False)
    return spaces, np.exp(1j * rng.uniform(0, 2 * np.pi, count)) * rng.uniform(0.5, 2.0, count)


def _poincare_hopf(field, mesh):
    f = core.principal_matching(field)
    return f.sing_indices.sum() + f.boundary_indices.sum() == field.N * mesh.euler_characteristic


def _is_ccw(raw):
    angle = np.angle(raw)
    gaps = np.mod(np.diff(np.concatenate([angle, angle[:, :1]], axis=1), axis=1), 2 * np.pi)
    return np.all(np.abs(gaps.sum(axis=1) - 2 * np.pi) < 1e-9) and gaps.min() > 0


# ------------------------------------------------------------------ PolyVector
@pytest.mark.parametrize("name", CLOSED_MESHES)
def test_every_method_obeys_poincare_hopf_on_closed_meshes(name):
    mesh = load_mesh(name)
    tb = core.FaceTangentBundle(mesh)
    spaces, vectors = _random_constraints(tb.n_spaces, 6, 1)
    frames = np.stack([vectors, 1j * vectors * np.exp(0.3j)], axis=1)
    fields = {
        "power": core.power_field(tb, 4, spaces, vectors),
        "polyvector": core.polyvector_field(tb, 4, spaces, vectors),
        "polyvector N=6": core.polyvector_field(tb, 6, spaces, vectors, sign_symmetric=False, rosy=1.0),
        "miq": core.mixed_integer_field(tb, 4, spaces, vectors).field,
        "frame": core.frame_field(tb, spaces, frames).field,
    }
    for method, field in fields.items():
        assert _poincare_hopf(field, mesh), method


def test_polyvector_hard_constraints_are_roots():
    tb = core.FaceTangentBundle(load_mesh("bumpy.off"))
    spaces, vectors = _random_constraints(tb.n_spaces, 20, 2)
    # two independent vectors in the first five spaces, one in the others
    second = vectors[:5] * np.exp(1.1j) * 1.7
    hs = np.r_[spaces, spaces[:5]]
    hv = np.r_[vectors, second]
    for sign_symmetric in (True, False):
        field = core.polyvector_field(tb, 4, hs, hv, sign_symmetric=sign_symmetric)
        raw = field.raw[hs]
        nearest = raw[np.arange(hs.size), np.argmin(np.abs(raw - hv[:, None]), axis=1)]
        assert np.max(np.abs(np.angle(nearest / hv))) < 1e-9
        np.testing.assert_allclose(np.abs(nearest), np.abs(hv), rtol=1e-9)
    # sign symmetry: the roots come in opposite pairs everywhere
    raw = core.polyvector_field(tb, 4, hs, hv).raw
    np.testing.assert_allclose(raw[:, 2:], -raw[:, :2], atol=1e-9)


def test_polyvector_soft_weight_moves_monotonically_toward_constraints():
    mesh = load_mesh("bumpy.off")
    tb = core.FaceTangentBundle(mesh)
    faces, directions = core.edge_constraints(mesh, core.sharp_edges(mesh, np.radians(30)))
    z = tb.to_intrinsic(faces, directions)
    errors = []
    for w in [0.01, 0.1, 1, 10, 100]:
        field = core.polyvector_field(tb, 4, soft_spaces=faces, soft_vectors=directions,
                                      soft_weights=np.full(faces.size, w))
        raw = field.raw[faces]
        errors.append(np.mean(np.min(np.abs(np.angle(raw / z[:, None])), axis=1)))
    assert all(a > b for a, b in zip(errors, errors[1:]))
    assert errors[-1] < 0.05 * errors[0]


def test_rosy_weight_makes_the_polyvector_a_rosy():
    tb = core.FaceTangentBundle(load_mesh("torus.obj"))
    spaces, vectors = _random_constraints(tb.n_spaces, 4, 3)
    spread = []
    for rosy in (0.0, 10.0, 1000.0):
        raw = core.polyvector_field(tb, 4, soft_spaces=spaces, soft_vectors=vectors, rosy=rosy).raw
        gaps = np.mod(np.angle(raw[:, 1] / raw[:, 0]), 2 * np.pi)
        ratio = np.abs(raw[:, 1]) / np.abs(raw[:, 0])
        spread.append(np.mean(np.abs(gaps - np.pi / 2)) + np.mean(np.abs(np.log(ratio))))
    assert spread[0] > spread[1] > spread[2]
    assert spread[2] < 1e-2


def test_polyvector_solver_reuses_its_factorization_for_new_targets():
    tb = core.FaceTangentBundle(load_mesh("vase.off"))
    spaces, vectors = _random_constraints(tb.n_spaces, 3, 4)
    solver = core.PolyVectorSolver(tb, 4, spaces, vectors, proximity=5.0)
    start = core.polyvector_field(tb, 4, spaces, vectors)
    for target in (start.data, 2 * start.data):
        fresh = core.PolyVectorSolver(tb, 4, spaces, vectors, proximity=5.0).solve(target)
        np.testing.assert_allclose(solver.solve(target).data, fresh.data, atol=1e-10)


@pytest.mark.parametrize("kwargs, words", [
    (dict(hard_spaces=[3, 3, 3], hard_vectors=[1, 1j, 1 + 1j]), "at most 2"),
    (dict(hard_spaces=[3, 3], hard_vectors=[1, -1]), "not independent"),
    (dict(hard_spaces=[3], hard_vectors=[0j]), "non-zero"),
    (dict(hard_spaces=[3], hard_vectors=[1, 1j]), "1 spaces but 2 vectors"),
    (dict(sign_symmetric=True, N=3), "even N"),
])
def test_polyvector_bad_input(kwargs, words):
    tb = core.FaceTangentBundle(load_mesh("torus.obj"))
    args = dict(N=4)
    args.update(kwargs)
    with pytest.raises(core.FieldError, match=words):
        core.polyvector_field(tb, **args)


# -------------------------------------------------------------- curl reduction
def test_polycurl_vanishes_on_gradients():
    mesh = load_mesh("bumpy.off")
    tb = core.FaceTangentBundle(mesh)
    G = tb.gradient_matrix()
    grads = [G @ mesh.V[:, k] for k in (0, 1)]
    u, v = (g[0::2] + 1j * g[1::2] for g in grads)
    ccw = np.where((np.conj(u) * v).imag > 0, v, -v)
    field = core.CartesianField.from_raw(tb, np.stack([u, ccw, -u, -ccw], axis=1))
    assert core.polycurl(field).max() < 1e-12 * np.abs(u).max()
    rotated = core.CartesianField.from_raw(tb, field.raw * np.exp(0.4j))
    assert core.polycurl(rotated).max() > 1e-2


def test_curl_reduction_on_bumpy():
    tb = core.FaceTangentBundle(load_mesh("bumpy.off"))
    start = core.CartesianField.from_raw(tb, core.power_to_raw(core.power_field(tb, 4).data, 4, normalize=True))
    result = core.reduce_curl(start, iterations=50)
    history = result.max_polycurl
    assert history[-1] <= history[0] / 100
    assert _is_ccw(result.field.raw)
    raw = result.field.raw
    np.testing.assert_allclose(raw[:, 2:], -raw[:, :2])
    assert _poincare_hopf(result.field, tb.mesh)


def test_curl_reduction_keeps_hard_faces():
    tb = core.FaceTangentBundle(load_mesh("torus.obj"))
    start = core.CartesianField.from_raw(tb, core.power_to_raw(core.power_field(tb, 4).data, 4, normalize=True))
    result = core.reduce_curl(start, iterations=5, hard_spaces=[0, 10])
    np.testing.assert_array_equal(result.field.raw[[0, 10]], start.raw[[0, 10]])


# ----------------------------------------------------------- conjugate fields
@pytest.mark.parametrize("name", ["bumpy.off", "spherers.obj"])
def test_conjugate_iteration_drives_conjugacy_error_down(name):
    tb = core.FaceTangentBundle(load_mesh(name))
    result = core.conjugate_field(tb)
    assert result.errors[-1] < 1e-3 * result.errors[0]
    error = core.conjugacy_error(result.field)
    weights = tb.masses / tb.masses.sum()
    assert weights @ error == pytest.approx(result.errors[-1])
    assert _poincare_hopf(result.field, tb.mesh)


def test_closest_conjugate_pair_is_conjugate_and_nearer_than_alternatives():
    tb = core.FaceTangentBundle(load_mesh("bumpy.off"))
    S = core.shape_operator(tb)
    rng = np.random.default_rng(5)
    n = tb.n_spaces
    u = rng.normal(size=n) + 1j * rng.normal(size=n)
    v = rng.normal(size=n) + 1j * rng.normal(size=n)
    pu, pv = core.closest_conjugate_pair(u, v, S)
    vec = lambda z: np.stack([z.real, z.imag], -1)
    scale = np.abs(S).max() * np.abs(u).max() * np.abs(v).max()
    assert np.abs(np.einsum("fi,fij,fj->f", vec(pu), S, vec(pv))).max() < 1e-9 * scale
    # another conjugate pair: keep u, project v on the line perpendicular to S u
    Su = np.einsum("fij,fj->fi", S, vec(u))
    perp = -Su[:, 1] + 1j * Su[:, 0]
    perp /= np.abs(perp)
    alt_v = perp * (np.conj(perp) * v).real
    mine = np.abs(pu - u) ** 2 + np.abs(pv - v) ** 2
    other = np.abs(alt_v - v) ** 2
    assert np.all(mine <= other + 1e-9)


# --------------------------------------------------------- mixed-integer field
def test_mixed_integer_field_is_smoother_in_angle_energy_than_power_field():
    for name in ("bumpy.off", "torus.obj", "spherers.obj"):
        tb = core.FaceTangentBundle(load_mesh(name))
        miq = core.mixed_integer_field(tb, 4)
        assert miq.energy == pytest.approx(core.rosy_smoothness(miq.field))
        assert miq.energy < core.rosy_smoothness(core.power_field(tb, 4))
        assert np.issubdtype(miq.period_jumps.dtype, np.integer)


def test_mixed_integer_hard_constraints_hold():
    tb = core.FaceTangentBundle(load_mesh("vase.off"))
    spaces, vectors = _random_constraints(tb.n_spaces, 8, 6)
    field = core.mixed_integer_field(tb, 4, spaces, vectors).field
    raw = field.raw[spaces]
    assert np.min(np.abs(np.angle(raw / vectors[:, None])), axis=1).max() < 1e-9
    assert _poincare_hopf(field, tb.mesh)


# ----------------------------------------------------------------- frame field
def test_frame_field_reproduces_constrained_frames():
    tb = core.FaceTangentBundle(load_mesh("bumpy.off"))
    rng = np.random.default_rng(7)
    spaces = rng.choice(tb.n_spaces, 10, replace=False)
    u = np.exp(1j * rng.uniform(0, 2 * np.pi, 10)) * rng.uniform(0.5, 2, 10)
    v = 1j * u * np.exp(1j * rng.uniform(-0.6, 0.6, 10)) * rng.uniform(0.5, 2, 10)
    frame = core.frame_field(tb, spaces, np.stack([u, v], axis=1))
    raw = frame.field.raw
    np.testing.assert_allclose(raw[spaces, 0], u, atol=1e-12)
    np.testing.assert_allclose(raw[spaces, 1], v, atol=1e-12)
    assert _is_ccw(raw)
    # anisotropic and non-orthogonal away from the constraints too, and W x = u
    np.testing.assert_allclose(frame.stretch(frame.cross), raw[:, 0])
    assert np.ptp(np.abs(raw[:, 0]) / np.abs(raw[:, 1])) > 0.5


def test_frame_field_with_clockwise_pair_and_bad_frames():
    tb = core.FaceTangentBundle(load_mesh("torus.obj"))
    frame = core.frame_field(tb, [4], [[1 + 0j, -2j]])
    np.testing.assert_allclose(frame.field.raw[4], [1, 2j, -1, -2j], atol=1e-12)
    with pytest.raises(core.FieldError, match="non-parallel"):
        core.frame_field(tb, [4], [[1 + 0j, 2 + 0j]])
    with pytest.raises(core.FieldError, match="at least one"):
        core.frame_field(tb, [], np.zeros((0, 2), complex))


# ------------------------------------------------------------------- symmetry
def split_torus(n=24, m=12, R=2.0, r=0.7):
    """A torus symmetric about x = 0 whose quads are split into four triangles at their
    centres; the plane runs through a column of quads, so some triangles are their own
    mirror images."""
    u = 2 * np.pi * (np.arange(n) + 0.5) / n
    v = 2 * np.pi * np.arange(m) / m
    point = lambda a, b: np.stack([(R + r * np.cos(b)) * np.cos(a), (R + r * np.cos(b)) * np.sin(a), r * np.sin(b)], -1)
    U, W = np.meshgrid(u, v, indexing="ij")
    P = point(U, W).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    i, j = i.ravel(), j.ravel()
    ids = lambda a, b: (a % n) * m + (b % m)
    centre = point(2 * np.pi * (i + 1) / n, 2 * np.pi * (j + 0.5) / m)
    k = len(P) + np.arange(i.size)
    a, b, c, d = ids(i, j), ids(i + 1, j), ids(i + 1, j + 1), ids(i, j + 1)
    F = np.stack([np.stack([a, b, k], 1), np.stack([b, c, k], 1), np.stack([c, d, k], 1), np.stack([d, a, k], 1)], 1)
    return core.TriMesh(np.vstack([P, centre]), F.reshape(-1, 3))


def diagonal_torus(n=24, m=12, R=2.0, r=0.7):
    """A quad torus symmetric about x = 0, each quad split along the diagonal that makes
    the triangulation symmetric too; triangles 2q and 2q + 1 form quad q."""
    u, v = 2 * np.pi * np.arange(n) / n, 2 * np.pi * np.arange(m) / m
    U, W = np.meshgrid(u, v, indexing="ij")
    P = np.stack([(R + r * np.cos(W)) * np.cos(U), (R + r * np.cos(W)) * np.sin(U), r * np.sin(W)], -1)
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    i, j = i.ravel(), j.ravel()
    ids = lambda a, b: (a % n) * m + (b % m)
    a, b, c, d = ids(i, j), ids(i + 1, j), ids(i + 1, j + 1), ids(i, j + 1)
    left = np.cos(2 * np.pi * (i + 0.5) / n) < 0
    first = np.where(left[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    second = np.where(left[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    return core.TriMesh(P.reshape(-1, 3), np.stack([first, second], 1).reshape(-1, 3))


def _symmetry_error(field, symmetry):
    ext = core.CartesianField.from_raw(field.bundle, core.power_to_raw(field.data, field.N, normalize=True)).extrinsic()
    reflected = symmetry.reflect_vectors(ext)
    target = ext[symmetry.mirror]
    return np.linalg.norm(reflected[:, :, None, :] - target[:, None, :, :], axis=-1).min(axis=2).max()


def test_symmetric_field_on_a_torus_with_faces_on_the_plane():
    tb = core.FaceTangentBundle(split_torus())
    symmetry = core.mirror_symmetry(tb, [0, 0, 0], [1, 0, 0])
    assert np.count_nonzero(symmetry.mirror == np.arange(tb.n_spaces)) > 0
    free = core.symmetric_power_field(tb, 4, symmetry)
    assert _symmetry_error(free, symmetry) < 1e-6
    # the unconstrained symmetric field is as smooth as the unconstrained optimum here
    assert core.rayleigh_quotient(tb, free.data, 4) <= core.rayleigh_quotient(tb, core.power_field(tb, 4).data, 4) * 1.01
    constrained = core.symmetric_power_field(tb, 4, symmetry, [5, 100], [1 + 0.3j, 1j])
    assert _symmetry_error(constrained, symmetry) < 1e-6
    assert not (_symmetry_error(core.power_field(tb, 4, [5, 100], [1 + 0.3j, 1j]), symmetry) < 1e-3)
    assert _poincare_hopf(constrained, tb.mesh)


def test_symmetric_field_on_bumpy_and_with_polygon_groups():
    # bumpy is symmetric about x = 0 up to its file's 1e-6 precision; make it exact
    bumpy = load_mesh("bumpy.off")
    mirrored = bumpy.V * [-1, 1, 1]
    _, partner = cKDTree(bumpy.V).query(mirrored)
    V = 0.5 * (bumpy.V + mirrored[partner])
    mesh = core.TriMesh(V, bumpy.F)
    tb = core.FaceTangentBundle(mesh)
    symmetry = core.mirror_symmetry(tb, [0, 0, 0], [1, 0, 0])
    spaces, vectors = _random_constraints(tb.n_spaces, 3, 8)
    field = core.symmetric_power_field(tb, 4, symmetry, spaces, vectors)
    assert _symmetry_error(field, symmetry) < 1e-6
    raw = field.raw[spaces]
    assert np.min(np.abs(np.angle(raw / vectors[:, None])), axis=1).max() < 1e-9
    # a quad torus whose diagonals mirror each other, with its quads as polygon groups
    torus = diagonal_torus()
    ttb = core.FaceTangentBundle(torus)
    groups = core.polygon_groups(ttb, np.arange(ttb.n_spaces) // 2)
    gsym = core.mirror_symmetry(ttb, [0, 0, 0], [1, 0, 0], groups=groups)
    grouped = core.symmetric_power_field(ttb, 4, gsym, [0], [1j])
    full = core.mirror_symmetry(ttb, [0, 0, 0], [1, 0, 0])
    assert _symmetry_error(grouped, full) < 1e-6


def test_symmetry_errors():
    tb = core.FaceTangentBundle(load_mesh("bumpy.off"))
    with pytest.raises(core.FieldError, match="not mirror-symmetric"):
        core.mirror_symmetry(tb, [0, 0, 0], [1, 0.3, 0.2])
    torus = core.FaceTangentBundle(split_torus())
    symmetry = core.mirror_symmetry(torus, [0, 0, 0], [1, 0, 0])
    f = 7
    g = int(symmetry.mirror[f])
    # disagreeing constraints on mirror images: the smaller index wins, symmetrically
    field = core.symmetric_power_field(torus, 4, symmetry, [g, f], [np.exp(0.3j), 1 + 0j])
    assert _symmetry_error(field, symmetry) < 1e-6
    winner = min(f, g)
    assert np.abs(np.angle(field.data[winner] / (np.exp(0.3j) if winner == g else 1.0) ** 4)) < 1e-9
    on_plane = int(np.flatnonzero(symmetry.mirror == np.arange(torus.n_spaces))[0])
    with pytest.raises(core.FieldError, match="mirror plane"):
        core.symmetric_power_field(torus, 4, symmetry, [on_plane], [np.exp(0.3j) * symmetry.factor[on_plane] ** 0.5])


# ---------------------------------------------------------------- guide strokes
def test_stroke_constraints_follow_a_curve_on_the_surface():
    torus = split_torus()
    t = np.linspace(0, np.pi, 200)
    R, r = 2.0, 0.7
    stroke = np.stack([(R + r) * np.cos(t), (R + r) * np.sin(t), np.zeros_like(t)], 1)
    faces, directions = core.stroke_constraints(torus, [stroke])
    assert faces.size > 10
    tangent = np.stack([-np.sin(np.arctan2(torus.barycenters[faces, 1], torus.barycenters[faces, 0])),
                        np.cos(np.arctan2(torus.barycenters[faces, 1], torus.barycenters[faces, 0])),
                        np.zeros(faces.size)], 1)
    assert np.abs(np.einsum("ij,ij->i", directions, tangent)).min() > 0.95
    np.testing.assert_allclose(np.linalg.norm(directions, axis=1), 1.0)
    with pytest.raises(core.FieldError, match="near the surface"):
        core.stroke_constraints(torus, [stroke + [0, 0, 10.0]])
    with pytest.raises(core.FieldError, match="two distinct points"):
        core.stroke_constraints(torus, [stroke[:1]])


def test_polyvector_on_polygon_groups_is_rigid_per_polygon():
    torus = diagonal_torus()
    tb = core.FaceTangentBundle(torus)
    groups = core.polygon_groups(tb, np.arange(tb.n_spaces) // 2)
    faces, directions = np.array([0, 1, 40]), np.array([[1.0, 0, 0], [1.0, 0, 0], [0, 0, 1.0]])
    field = core.polyvector_field(tb, 4, faces, directions, groups=groups)
    # the two triangles of each quad hold the same vectors, carried by parallel transport
    degree = 4 - np.arange(4)
    carried = groups.transport[:, None] ** degree * field.data[groups.reference][groups.triangle_polygon]
    np.testing.assert_allclose(carried, field.data, atol=1e-12)
    raw = field.raw
    z = tb.to_intrinsic(faces, directions)
    got = raw[faces]
    assert np.min(np.abs(got - z[:, None] / np.abs(z[:, None]) * np.abs(got)), axis=1).max() < 1e-6
    # both triangles of quad 0 asked for the same direction: one root pair, not two
    gaps = np.mod(np.angle(raw[0, 1] / raw[0, 0]), np.pi)
    assert 0.3 < gaps < np.pi - 0.3


def test_curl_reduction_with_direction_constraints():
    mesh = load_mesh("bumpy.off")
    tb = core.FaceTangentBundle(mesh)
    faces, directions = core.edge_constraints(mesh, core.sharp_edges(mesh, np.radians(30)))
    power = core.power_field(tb, 4, faces, directions)
    start = core.CartesianField.from_raw(tb, core.power_to_raw(power.data, 4, normalize=True))
    result = core.reduce_curl(start, iterations=50, hard_spaces=faces, hard_vectors=directions)
    raw = result.field.raw
    z = tb.to_intrinsic(faces, directions)
    # one vector of every constrained face still lies along its edge
    assert np.min(np.abs(np.angle(raw[faces] / z[:, None])), axis=1).max() < 1e-9
    assert result.max_polycurl[-1] < result.max_polycurl[0] / 20
    assert _is_ccw(raw)


class _Stop(Exception):
    pass


def test_long_computations_report_progress_and_stop_when_asked():
    tb = core.FaceTangentBundle(load_mesh("torus.obj"))
    start = core.CartesianField.from_raw(tb, core.power_to_raw(core.power_field(tb, 4).data, 4, normalize=True))
    seen = []

    def stop_after_three(fraction, text):
        seen.append((fraction, text))
        if len(seen) == 3:
            raise _Stop()

    for run in (lambda p: core.reduce_curl(start, 20, progress=p),
                lambda p: core.conjugate_field(tb, iterations=20, progress=p),
                lambda p: core.mixed_integer_field(tb, 4, progress=p),
                lambda p: core.quad_remesh(tb.mesh, 200, progress=p)):
        seen.clear()
        with pytest.raises(_Stop):
            run(stop_after_three)
        fractions = [f for f, _ in seen]
        assert fractions == sorted(fractions) and all(0 <= f <= 1 for f in fractions)
        assert all(text for _, text in seen)


@pytest.mark.parametrize("name", ["bumpy.off", "torus.obj", "vase.off"])
def test_methods_on_the_vertex_bundle(name):
    mesh = load_mesh(name)
    vb = core.VertexTangentBundle(mesh)
    spaces, vectors = _random_constraints(vb.n_spaces, 5, 9)
    frames = np.stack([vectors, 1.5j * vectors], axis=1)
    for field in (core.polyvector_field(vb, 4, spaces, vectors),
                  core.mixed_integer_field(vb, 4, spaces, vectors).field,
                  core.frame_field(vb, spaces, frames).field):
        assert _poincare_hopf(field, mesh)
        raw = field.raw[spaces]
        assert np.min(np.abs(np.angle(raw / vectors[:, None])), axis=1).max() < 1e-9
    for method in (core.reduce_curl, core.conjugate_field):
        with pytest.raises(core.FieldError, match="face-based"):
            method(core.polyvector_field(vb, 4, spaces, vectors).to_raw() if method is core.reduce_curl else vb)


def test_symmetric_field_on_the_vertex_bundle():
    bumpy = load_mesh("bumpy.off")
    mirrored = bumpy.V * [-1, 1, 1]
    _, partner = cKDTree(bumpy.V).query(mirrored)
    vb = core.VertexTangentBundle(core.TriMesh(0.5 * (bumpy.V + mirrored[partner]), bumpy.F))
    symmetry = core.mirror_symmetry(vb, [0, 0, 0], [1, 0, 0])
    assert _symmetry_error(core.symmetric_power_field(vb, 4, symmetry), symmetry) < 1e-6
