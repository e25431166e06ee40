import numpy as np
import pytest

import core
from conftest import load_mesh


# Spherers at 600 faces needs the seam lattice: a free choice of its cones' values can
# leave the last one half-integral. The rocker arm (genus 1, sharp features) needs it too,
# and soft, smoothed feature alignment: following every edge of its zig-zagging features
# put three cones on one triangle.
@pytest.mark.parametrize("name, target", [("bumpy.off", 600), ("bumpy.off", 800), ("spherers.obj", 600),
                                          ("spherers.obj", 800), ("torus.obj", 600), ("rocker-arm1250.off", 1500)])
def test_pure_quad_remesh_of_closed_meshes(name, target):
    mesh = load_mesh(name)
    result = core.quad_remesh(mesh, target, fit_surface=False)
    assert result.pure_quad, result.message
    quality = core.mesh_quality(result.V, result.faces, mesh, samples=40_000)
    assert quality.quad_fraction == 1.0
    assert quality.manifold and quality.boundary_loops == 0
    assert quality.euler_characteristic == mesh.euler_characteristic
    assert quality.flipped_faces == 0
    assert quality.hausdorff_symmetric < 0.02
    assert 0.5 * target < len(result.faces) < 1.5 * target
    # unfitted, vertices lie on the input surface: each on the plane of an input triangle
    from scipy.spatial import cKDTree

    _, near = cKDTree(mesh.barycenters).query(result.V, k=min(64, mesh.n_faces))
    n = mesh.face_normals[near]
    offset = np.einsum("ikj,ikj->ik", result.V[:, None, :] - mesh.V[mesh.F[near, 0]], n)
    assert np.abs(offset).min(axis=1).max() < 1e-9 * mesh.bounding_box_diagonal


def test_pure_quad_remesh_of_the_decimated_knight():
    # its smoothest field has +2/4 and +3/4 cones on spiky vertices (split into their
    # neighbours), cones on all three corners of some triangles (rounded so that the
    # triangle keeps a positive area), and cones on adjacent vertices 2.8 grid spacings
    # apart (kept off one grid point); its spikes bend quads over them (straightened)
    mesh = load_mesh("decimated-knight.off")
    result = core.quad_remesh(mesh, 3000)
    assert result.pure_quad, result.message
    quality = core.mesh_quality(result.V, result.faces, mesh, samples=40_000)
    assert quality.quad_fraction == 1.0
    assert quality.manifold and quality.boundary_loops == 0
    assert quality.euler_characteristic == mesh.euler_characteristic
    assert quality.hausdorff_symmetric < 0.01
    # quads bent over a spike (their normal against the input's at their corners) are
    # straightened
    assert quality.flipped_faces == 0
    # and every spike tip (angle defect above 1 rad) carries an output vertex: most are
    # cones on grid points, others get the nearest vertex moved onto them, unless a quad
    # stays turned over with it there (straightening it then moves that vertex off)
    tips = mesh.V[(mesh.angle_defects > 1.0) & ~mesh.is_boundary_vertex]
    distance = np.linalg.norm(tips[:, None] - result.V[None], axis=2)
    missed = np.flatnonzero(distance.min(axis=1) > 1e-12)
    assert len(missed) <= 2, f"{len(missed)} of {len(tips)} spike tips carry no vertex"
    for tip in missed:
        snapped = result.V.copy()
        snapped[np.argmin(distance[tip])] = tips[tip]
        assert core.quality.flipped_polygons(snapped, result.faces, mesh).any()
    assert quality.irregular_vertices < 136  # QuadriFlow's, same target
    assert quality.mean_angle_deviation < 8.62  # Instant Meshes' (pure quads), same target


@pytest.mark.parametrize("name", ["bumpy.off", "decimated-knight.off", "rocker-arm1250.off", "spherers.obj",
                                  "torus.obj"])
def test_closed_meshes_remesh_to_pure_quads_within_one_percent(name):
    mesh = load_mesh(name)
    result = core.quad_remesh(mesh, 3000)
    assert result.pure_quad, result.message
    quality = core.mesh_quality(result.V, result.faces, mesh, samples=40_000)
    assert quality.manifold and quality.euler_characteristic == mesh.euler_characteristic
    assert quality.flipped_faces == 0
    assert quality.hausdorff_symmetric < 0.01


def test_the_field_turns_freely_where_creases_disagree():
    # at a corner of the rocker arm two creases pull the field 38 degrees apart across
    # one edge next to a cone; followed there, the map collapses on a triangle and leaves
    # a quad 2.4 grid spacings long
    mesh = load_mesh("rocker-arm1250.off")

    def distance(tuning=core.RemeshTuning()):
        result = core.quad_remesh(mesh, 3000, tuning=tuning)
        return core.mesh_quality(result.V, result.faces, mesh, samples=40_000).hausdorff_symmetric

    assert distance() < 0.01
    assert distance(core.RemeshTuning(max_turn=np.inf)) > 0.012


def test_closest_points_on_a_triangle():
    mesh = core.TriMesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.5]]), np.array([[0, 1, 2], [1, 3, 2]]))
    points = np.array([[0.2, 0.2, 0.3], [0.5, -1.0, 0.1], [-1.0, -1.0, 0.0]])
    np.testing.assert_allclose(core.closest_points(mesh, points),
                               [[0.2, 0.2, 0.0], [0.5, 0.0, 0.0], [0.0, 0.0, 0.0]], atol=1e-12)


def test_two_triangles_around_a_half_cone_become_one_quad():
    # quad (0, 1, 2, 3) split along 0-2, next to a quad and a lone triangle
    faces = [np.array([0, 1, 2]), np.array([2, 3, 0]), np.array([1, 4, 5, 2]), np.array([4, 6, 5])]
    merged = core.remesh.merge_triangle_pairs(faces)
    assert len(merged) == 3
    assert [len(f) for f in merged] == [4, 4, 3]
    # the merged quad keeps the triangles' orientation: every directed edge but the shared one
    edges = {(int(f[k]), int(f[(k + 1) % len(f)])) for f in merged[:1] for k in range(4)}
    assert edges == {(0, 1), (1, 2), (2, 3), (3, 0)}


def test_remeshing_does_not_depend_on_how_the_mesh_is_numbered():
    """The cut, the field's phase, the gauge and ties between equal lengths are chosen by
    geometry, and the eigenvector is solved to 1e-10: the same triangles in another order,
    with their vertices renumbered and their corners rotated, give the same quads
    (bumpy's triangles tie in length, and its unit-length field amplifies differences)."""
    mesh = load_mesh("bumpy.off")
    rng = np.random.default_rng(2)
    relabel = rng.permutation(len(mesh.V))
    F = np.argsort(relabel)[mesh.F[rng.permutation(mesh.n_faces)]]
    F = np.take_along_axis(F, (np.arange(3) + rng.integers(0, 3, len(F))[:, None]) % 3, axis=1)
    results = [core.quad_remesh(m, 1500) for m in (mesh, core.TriMesh(mesh.V[relabel], F))]
    assert all(r.pure_quad for r in results)
    assert len(results[0].faces) == len(results[1].faces)
    # the same corners, to within 1e-3 of the diagonal (a 25th of the quads' size): the
    # floating-point noise of the solves, grown by the unit-length flow and the squaring
    corners = [np.sort(r.V[np.concatenate(r.faces)] / mesh.bounding_box_diagonal, axis=0) for r in results]
    np.testing.assert_allclose(corners[0], corners[1], atol=1e-3)


def test_relaxing_the_field_spreads_the_knights_cones_and_squares_its_quads():
    """The knight's soft features disagree at its corners, where the designed field fades
    and gathers cones (121 irregular vertices at 3,000 faces); relaxed towards unit length
    with the features kept, fewer cones remain and the quads come closer to squares
    (mean angle deviation 8.4 -> 7.3 degrees)."""
    mesh = load_mesh("decimated-knight.off")
    measured = []
    for relax in (False, True):
        result = core.quad_remesh(mesh, 3000, relax_field=relax)
        quality = core.mesh_quality(result.V, result.faces, mesh, samples=20_000)
        assert result.pure_quad and quality.hausdorff_symmetric < 0.01
        measured.append((quality.mean_angle_deviation, quality.irregular_vertices))
    assert measured[1][0] < 0.93 * measured[0][0] and measured[1][1] < measured[0][1]


def test_a_relaxed_field_keeps_following_its_constraints():
    mesh = load_mesh("rocker-arm1250.off")
    bundle = core.FaceTangentBundle(mesh)
    faces, directions = core.edge_constraints(mesh, core.sharp_edges(mesh, np.radians(40)))
    directions = bundle.to_intrinsic(faces, directions)
    designed = core.power_field(bundle, 4, faces, directions, hard=False)
    relaxed = core.unit_power_field(designed, 3 * mesh.face_areas.sum() / 3000, 20, faces, directions)
    np.testing.assert_allclose(np.abs(relaxed.data), 1.0)
    target = (directions / np.abs(directions)) ** 4
    # the power field's angle to the constraints (4x the directions' angle), in degrees
    gap = lambda field: np.degrees(np.abs(np.angle(field.data[faces] * np.conj(target)))) / 4
    # measured: 2.6 degrees designed, 3.4 relaxed, 8.4 relaxed without the constraints
    assert np.median(gap(relaxed)) < 1.5 * np.median(gap(designed))
    free = core.unit_power_field(designed, 3 * mesh.face_areas.sum() / 3000, 20)
    assert np.median(gap(free)) > 2 * np.median(gap(relaxed))


def test_rounding_spares_the_solves_the_seam_lattice_shows_would_fail():
    """A rounding choice whose values, as the seam lattice then determines them, already
    put two cones on one grid point or a cone onto a boundary isoline is refused without
    a solve: the rocker arm's relaxed fields at 1,000 faces, integrated as the remesher
    does, round to the same maps with fewer solves (measured: 11 + 69 against 22 + 70)."""
    from core.field_design import remesh_fields

    mesh = load_mesh("rocker-arm1250.off")
    bundle = core.FaceTangentBundle(mesh)
    spacing = np.sqrt(mesh.face_areas.sum() / 1000)
    fields = remesh_fields(bundle, spacing, mesh.is_boundary_edge, core.sharp_edges(mesh, np.radians(40)), relax=True)
    solves = {True: 0, False: 0}
    for field in fields[:2]:
        split = core.split_cones(core.principal_matching(field.to_raw()), cancel_within=0.5 * spacing)
        integrator = core.SeamlessIntegrator(split, 1 / spacing, round_singularities=True, injective=True,
                                             boundary_isolines=True)
        foreseen, solved = (integrator.integrate(reround=False, foresee_collisions=f) for f in (True, False))
        np.testing.assert_array_equal(np.rint(foreseen.translations), np.rint(solved.translations))
        np.testing.assert_allclose(foreseen.functions, solved.functions, rtol=0, atol=1e-9)
        solves[True] += foreseen.solves
        solves[False] += solved.solves
    assert solves[True] < 0.9 * solves[False]


def test_remesh_falls_back_and_says_so():
    result = core.quad_remesh(load_mesh("rocker-arm1250.off"), 500)
    assert not result.pure_quad
    assert result.message.startswith("Quad-dominant")
    assert np.mean([len(f) == 4 for f in result.faces]) > 0.8


def test_rounding_that_leaves_folds_is_tried_again_greedily(monkeypatch):
    # batch rounding is made to report folds: the cones are rounded again one at a time
    # (with the same integrator), and that result, without folds, is the one meshed
    from dataclasses import replace

    roundings, integrators = [], []
    real = core.SeamlessIntegrator.integrate

    def folding_in_batches(self, rounding="batch", *args, **kwargs):
        roundings.append(rounding)
        integrators.append(self)
        result = real(self, rounding, *args, **kwargs)
        return replace(result, flipped=3) if rounding == "batch" else result

    monkeypatch.setattr(core.SeamlessIntegrator, "integrate", folding_in_batches)
    result = core.quad_remesh(load_mesh("torus.obj"), 500)
    assert roundings[:2] == ["batch", "greedy"] and integrators[0] is integrators[1]
    assert result.pure_quad and "folds" not in result.message


def test_quality_of_a_perfect_grid():
    n = 6
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    V = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    idx = lambda i, j: i * (n + 1) + j
    quads = [[idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)] for i in range(n) for j in range(n)]
    pm = core.PolygonMesh(V, quads)
    ref = core.TriMesh(pm.V, pm.F)
    q = core.mesh_quality(V, quads, ref, samples=5000)
    assert q.quad_fraction == 1 and q.irregular_vertices == 0
    assert q.mean_angle_deviation < 1e-9 and q.min_scaled_jacobian > 1 - 1e-12
    assert q.hausdorff_symmetric < 1e-12 and q.flipped_faces == 0 and q.manifold
    assert q.euler_characteristic == 1 and q.boundary_loops == 1


def test_hausdorff_distances_are_point_to_surface():
    # the unit square against a copy lifted by h, and against its left half
    square = core.TriMesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float), np.array([[0, 1, 2], [0, 2, 3]]))
    diagonal = np.sqrt(2)
    h = 0.003
    lifted = square.V + [0, 0, h]
    q = core.mesh_quality(lifted, [np.arange(4)], square, samples=2000)
    # nearest-sample distances would be off by about the samples' spacing (0.02 here)
    assert abs(q.hausdorff_to_reference - h / diagonal) < 1e-12
    assert abs(q.hausdorff_symmetric - h / diagonal) < 1e-12
    half = np.array([[0, 0, 0], [0.5, 0, 0], [0.5, 1, 0], [0, 1, 0]], float)
    q = core.mesh_quality(half, [np.arange(4)], square, samples=2000)
    assert q.hausdorff_to_reference < 1e-12
    assert 0.49 / diagonal < q.hausdorff_symmetric <= 0.5 / diagonal + 1e-12


def test_hausdorff_measures_quads_as_bilinear_patches():
    """The saddle z = xy over the unit square is the bilinear patch of its four corners:
    the quad measures (up to its 4 x 4 tessellation, 1/16 of the bend) no distance from
    it, either split into two triangles strays by about a quarter at the centre, and where
    the quad's list starts does not matter."""
    n = 60
    t = np.linspace(0, 1, n + 1)
    x, y = np.meshgrid(t, t, indexing="ij")
    a = (np.arange(n)[:, None] * (n + 1) + np.arange(n)).ravel()
    saddle = core.TriMesh(np.c_[x.ravel(), y.ravel(), (x * y).ravel()],
                          np.r_[np.c_[a, a + n + 1, a + n + 2], np.c_[a, a + n + 2, a + 1]])
    corners = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 1], [0, 1, 0]], float)
    quad = core.mesh_quality(corners, [np.arange(4)], saddle, samples=5000)
    assert quad.hausdorff_symmetric < 0.01
    assert core.mesh_quality(corners, [np.roll(np.arange(4), 1)], saddle, samples=5000).hausdorff_symmetric < 0.01
    for split in ([[0, 1, 2], [0, 2, 3]], [[1, 2, 3], [1, 3, 0]]):
        assert core.mesh_quality(corners, [np.array(f) for f in split], saddle, samples=5000).hausdorff_symmetric > 0.1


def _quad_centres_and_areas(result):
    faces = [f for f in result.faces if len(f) == 4]
    quads = np.array(faces)
    V = result.V
    centre = V[quads].mean(axis=1)
    area = 0.5 * np.linalg.norm(np.cross(V[quads[:, 2]] - V[quads[:, 0]], V[quads[:, 3]] - V[quads[:, 1]]), axis=1)
    return centre, area, quads


def test_orientation_is_judged_against_the_input_faces_at_the_corners():
    # a thin closed box: near the rim of its top, the nearest face barycenter is a side's
    x, y, h = np.meshgrid([-1.0, 1.0], [-1.0, 1.0], [0.0, 0.02], indexing="ij")
    V = np.c_[x.ravel(), y.ravel(), h.ravel()]  # vertex 4 i + 2 j + k
    quads = [q[::-1] for q in [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]]]
    box = core.TriMesh(V, np.array([[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads]))
    assert box.euler_characteristic == 2
    assert np.all(np.einsum("ij,ij->i", box.face_normals, box.barycenters - [0, 0, 0.01]) > 0)  # outwards
    top = np.flatnonzero(box.face_normals[:, 2] > 0.99)
    point = np.array([[0.95, -0.95, 0.02]])
    from scipy.spatial import cKDTree
    assert cKDTree(box.barycenters).query(point)[1][0] not in top
    assert core.closest_faces_and_points(box, point)[0][0] in top
    # a small quad lying on the top, counter-clockwise seen from above, is not flipped
    little = np.array([[0.9, -0.99, 0.02], [0.99, -0.99, 0.02], [0.99, -0.9, 0.02], [0.9, -0.9, 0.02]])
    assert core.mesh_quality(little, [np.arange(4)], box, samples=1000).flipped_faces == 0
    assert core.mesh_quality(little, [np.arange(4)[::-1]], box, samples=1000).flipped_faces == 1


def test_orientation_on_an_input_edge_or_vertex_takes_every_face_there():
    # a sharp roof: the corner of a polygon on its ridge is judged against both faces,
    # not against whichever the closest-point search meets first
    V = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, -0.1, 0.5], [-0.5, 0.87, 0.5]])
    roof = core.TriMesh(V, np.array([[0, 1, 2], [1, 0, 3]]))
    n_a, n_b = roof.face_normals
    up = np.array([1.0, -0.2, 0.0])  # a polygon facing this way on the ridge
    assert n_a @ up < 0 < (n_a + n_b) @ up  # one face alone would say the other way
    ridge, tip, inside = [0.0, 0.0, 0.4], [0.0, 0.0, 1.0], roof.barycenters[0]
    normals = core.quality._surface_normals(roof, np.array([ridge, tip, inside]))
    assert np.allclose(normals[0], n_a + n_b)
    assert np.allclose(normals[1], roof.vertex_normals[1])
    assert np.allclose(normals[2], n_a)


def test_adaptive_density_puts_smaller_quads_where_the_surface_bends():
    from scipy.spatial import cKDTree

    mesh = load_mesh("bumpy.off")
    density = core.curvature_density(mesh, core.FaceTangentBundle(mesh), 1.0)
    area = mesh.face_areas
    assert np.sum(area * density ** 2) == pytest.approx(area.sum())
    ratios = []
    for adaptive in (0.0, 1.0):
        centre, quad_area, _ = _quad_centres_and_areas(core.quad_remesh(mesh, 1500, adaptive=adaptive))
        _, near = cKDTree(mesh.barycenters).query(centre)
        curved = density[near] > np.percentile(density, 75)
        flat = density[near] < np.percentile(density, 25)
        ratios.append(quad_area[curved].mean() / quad_area[flat].mean())
    assert ratios[1] < ratios[0] / 1.5


def _spheroid(c, n_lat, n_lon):
    """TriMesh of the spheroid x^2 + y^2 + (z / c)^2 = 1 from n_lat - 1 rings of n_lon
    vertices at equal latitude steps, and the two poles."""
    lat = np.linspace(-np.pi / 2, np.pi / 2, n_lat + 1)[1:-1]
    lon = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    V = np.c_[(np.cos(la) * np.cos(lo)).ravel(), (np.cos(la) * np.sin(lo)).ravel(), (c * np.sin(la)).ravel()]
    V = np.r_[V, [[0, 0, -c], [0, 0, c]]]
    ring = np.arange(n_lon)
    rows = np.arange(len(lat) - 1)[:, None] * n_lon
    a, b = (rows + ring).ravel(), (rows + (ring + 1) % n_lon).ravel()
    F = np.r_[np.c_[a, b, b + n_lon], np.c_[a, b + n_lon, a + n_lon]]
    south, north, top = len(V) - 2, len(V) - 1, (len(lat) - 1) * n_lon
    F = np.r_[F, np.c_[np.full(n_lon, south), (ring + 1) % n_lon, ring],
              np.c_[np.full(n_lon, north), top + ring, top + (ring + 1) % n_lon]]
    return core.TriMesh(V, F)


def test_unit_power_field_centres_the_cones_the_eigenvector_leaves_off_centre():
    """On a UV sphere whose triangles' diagonals all run one way, the smallest eigenvector
    has a cone at each pole and a ring of six 0.2 above the equator (its magnitude fades
    there); relaxed to unit length, the ring moves onto the equator and the quads of its
    integration come closer to squares (mean angle deviation 5.7 -> 4.9 degrees)."""
    mesh = _spheroid(1.0, 32, 64)
    bundle = core.FaceTangentBundle(mesh)
    eigen = core.power_field(bundle, 4)
    unit = core.unit_power_field(eigen, 3 * mesh.face_areas.sum() / 3000)
    np.testing.assert_allclose(np.abs(unit.data), 1.0)
    heights = []
    for field in (eigen, unit):
        z = np.sort(mesh.V[core.principal_matching(field.to_raw()).sing_local_cycles][:, 2])
        assert len(z) == 8 and z[0] < -0.99 and z[-1] > 0.99
        heights.append(np.abs(z[1:-1]))
    assert heights[0].min() > 0.1 and heights[1].max() < 0.05
    scale = np.sqrt(3000 / mesh.face_areas.sum())
    angles = []
    for field in (eigen, unit):
        integration = core.seamless_integration(core.principal_matching(field.to_raw()), scale=scale,
                                                round_singularities=True)
        quads = core.mesh_isolines(integration, mesh)
        angles.append(core.mesh_quality(quads.V, quads.faces, mesh, samples=5000).mean_angle_deviation)
    assert angles[1] < 0.9 * angles[0]
    result = core.quad_remesh(mesh, 3000)
    quality = core.mesh_quality(result.V, result.faces, mesh, samples=20_000)
    assert result.pure_quad and len(result.faces) > 2700 and quality.mean_angle_deviation < 6


def test_chord_density_follows_the_curvature_the_mesh_resolves():
    """On the unit sphere a quad of side 0.2 strays by about 0.2^2 / 4 = 0.01: a tolerance
    of 0.005 asks for sqrt(2) times the density, 0.02 for none; a coarse sphere's flat
    triangles ask for none."""
    fine = core.FaceTangentBundle(_spheroid(1.0, 100, 120))
    density = core.chord_density(fine, 0.2, 0.005)
    assert np.percentile(density, 5) > 0.99 * np.sqrt(2) and np.median(density) < 1.01 * np.sqrt(2)
    assert core.chord_density(fine, 0.2, 0.02) is None
    assert core.chord_density(core.FaceTangentBundle(_spheroid(1.0, 12, 16)), 0.2, 0.005) is None


def test_quads_shrink_where_they_would_stray_from_a_curved_rim():
    """A flat spheroid's rim bends with radius 0.0225, far tighter than the quads: at the
    default tolerance the quads there are smaller and stray less from it."""
    mesh = _spheroid(0.15, 100, 120)
    distances = []
    for tolerance in (None, 0.008):
        result = core.quad_remesh(mesh, 1500, chord_tolerance=tolerance)
        assert result.pure_quad, result.message
        distances.append(core.mesh_quality(result.V, result.faces, mesh, samples=20_000).hausdorff_symmetric)
    assert distances[1] < 0.92 * distances[0]


def test_fitted_quads_straddle_the_surface_and_stray_less_far():
    """On a sphere, quads with their corners on it sag inside by their bend; fitted, the
    corners lie outside and the centres inside, and the largest distance shrinks to about
    half (measured 0.54 to 0.67 on this sphere, as the largest quads differ)."""
    mesh = _spheroid(1.0, 60, 72)
    results = [core.quad_remesh(mesh, 300, fit_surface=fit) for fit in (False, True)]
    on, fitted = (core.mesh_quality(r.V, r.faces, mesh, samples=20_000) for r in results)
    assert all(r.pure_quad for r in results) and fitted.flipped_faces == 0
    assert fitted.hausdorff_symmetric < 0.75 * on.hausdorff_symmetric

    def outside(points):  # signed distance to the input, along its normal
        faces = core.closest_faces_and_points(mesh, points)[0]
        return np.einsum("ij,ij->i", points - core.closest_points(mesh, points), mesh.face_normals[faces])

    V = results[1].V
    assert outside(V).min() > 0
    assert np.mean(outside(np.array([V[f].mean(axis=0) for f in results[1].faces])) < 0) > 0.95
    assert np.abs(outside(results[0].V)).max() < 1e-9  # unfitted: on the surface


def test_guide_directions_are_followed_by_the_quads():
    from scipy.spatial import cKDTree

    mesh = load_mesh("torus.obj")
    # a stroke around the torus's outer equator (the shared torus lies in the xz plane)
    axis = np.argmin(np.ptp(mesh.V, axis=0))
    plane = [k for k in range(3) if k != axis]
    radius = np.abs(mesh.V[:, plane]).max()
    t = np.linspace(0, 2 * np.pi, 400)
    stroke = np.zeros((t.size, 3))
    stroke[:, plane[0]], stroke[:, plane[1]] = radius * np.cos(t), radius * np.sin(t)
    faces, directions = core.stroke_constraints(mesh, [stroke])
    result = core.quad_remesh(mesh, 600, guide_faces=faces, guide_directions=directions)
    centre, _, quads = _quad_centres_and_areas(result)
    _, near = cKDTree(mesh.barycenters).query(centre)
    guided = np.isin(near, faces)
    assert guided.sum() > 5
    edge = result.V[quads[:, 1]] - result.V[quads[:, 0]]
    edge /= np.linalg.norm(edge, axis=1, keepdims=True)
    local = directions[np.searchsorted(faces, near[guided])]
    cos = np.abs(np.einsum("ij,ij->i", edge[guided], local))
    # one of the quad's edge directions runs along the stroke: cos near 1 or near 0
    assert np.median(np.minimum(cos, np.sqrt(1 - cos ** 2))) < 0.15


def test_symmetric_remesh_refuses_a_plane_the_mesh_is_not_symmetric_about():
    # the symmetric results themselves: test_mirroring.py
    mesh = load_mesh("bumpy.off")
    with pytest.raises(core.FieldError, match="not mirror-symmetric"):
        core.quad_remesh(mesh, 800, symmetry=([0, 0, 0], [0.3, 1, 0]))


# The boundary lies on integer isolines: the polygons along it are quads too, with a
# corner of the parameter domain at each corner of the plane.
@pytest.mark.parametrize("name, target", [("vase.off", 1500), ("plane.obj", 1000), ("half-torus.obj", 1000)])
def test_open_meshes_remesh_to_pure_quads_with_the_boundary_on_isolines(name, target):
    mesh = load_mesh(name)
    result = core.quad_remesh(mesh, target)
    assert result.pure_quad, result.message
    quality = core.mesh_quality(result.V, result.faces, mesh, samples=20_000)
    assert quality.quad_fraction == 1.0
    assert quality.manifold and quality.flipped_faces == 0
    assert quality.boundary_loops == len(mesh.boundary_loops)
    assert quality.euler_characteristic == mesh.euler_characteristic
    assert quality.hausdorff_symmetric < 0.01
    # the output's boundary vertices lie on the input's boundary edges, fitted off them
    # by half the sag of the output's boundary edges
    out = core.TriMesh(result.V, np.array([[f[0], f[i], f[i + 1]] for f in result.faces for i in (1, 2)]))
    ends = mesh.V[mesh.EV[mesh.is_boundary_edge]]  # (b, 2, 3)
    p = out.V[out.is_boundary_vertex][:, None, :]
    e = ends[None, :, 1] - ends[None, :, 0]
    t = np.clip(np.einsum("ijk,ijk->ij", p - ends[None, :, 0], e) / np.einsum("ijk,ijk->ij", e, e), 0, 1)
    distance = np.linalg.norm(p - (ends[None, :, 0] + t[..., None] * e), axis=2).min(axis=1)
    assert distance.max() < 3e-3 * mesh.bounding_box_diagonal


def test_smooth_parts_are_squared_longer():
    """Away from creases and curved spots squaring goes on for more rounds: on spherers
    (smooth, no creases) the corners come closer to right angles, and the quads stray no
    further from the surface. Moves that would not square a vertex's quads are left out,
    so that squaring longer still does not undo it (without that rule, 32 rounds: 2.40
    degrees mean deviation against 2.10 after the 16 rounds)."""
    mesh = load_mesh("spherers.obj")
    results = {}
    for rounds in (0, 16, 32):
        result = core.quad_remesh(mesh, 3000, tuning=core.RemeshTuning(placement=core.VertexPlacement(smooth_rounds=rounds)))
        results[rounds] = core.mesh_quality(result.V, result.faces, mesh, samples=20_000)
    assert results[16].mean_angle_deviation < 0.8 * results[0].mean_angle_deviation
    assert results[32].mean_angle_deviation <= results[16].mean_angle_deviation
    assert results[16].hausdorff_symmetric < 1.05 * results[0].hausdorff_symmetric
    assert results[16].flipped_faces == results[32].flipped_faces == 0


def test_squaring_straightens_corners_and_keeps_vertices_on_the_surface():
    # a 10 x 10 grid of unit squares, its inner vertices jittered in its plane
    n = 10
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    V = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    idx = lambda i, j: i * (n + 1) + j
    quads = [np.array([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)]) for i in range(n) for j in range(n)]
    pm = core.PolygonMesh(V, quads)
    plane = core.TriMesh(pm.V, pm.F)
    inner = (x.ravel() % n > 0) & (y.ravel() % n > 0)
    jittered = V.copy()
    jittered[inner, :2] += np.random.default_rng(0).uniform(-0.25, 0.25, (inner.sum(), 2))
    held = np.zeros(len(V), dtype=bool)
    held[idx(3, 3)] = True
    squared = core.square_up(plane, jittered, quads, held | ~inner)
    before = core.mesh_quality(jittered, quads, plane, samples=1000).mean_angle_deviation
    after = core.mesh_quality(squared, quads, plane, samples=1000).mean_angle_deviation
    assert after < 0.5 * before
    np.testing.assert_array_equal(squared[~inner], V[~inner])  # the boundary stays
    np.testing.assert_array_equal(squared[idx(3, 3)], jittered[idx(3, 3)])
    assert np.abs(squared[:, 2]).max() < 1e-12  # on the surface



def _open_cylinder(segments, rings, height):
    """TriMesh of the unit-radius open cylinder of ``rings`` bands of long triangles."""
    t = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    z = np.linspace(-height / 2, height / 2, rings + 1)
    V = np.c_[np.tile(np.cos(t), rings + 1), np.tile(np.sin(t), rings + 1), np.repeat(z, segments)]
    ring = np.arange(segments)
    rows = np.arange(rings)[:, None] * segments
    a, b = (rows + ring).ravel(), (rows + (ring + 1) % segments).ravel()
    return core.TriMesh(V, np.r_[np.c_[a, b, b + segments], np.c_[a, b + segments, a + segments]])


def _squared_distances_to_triangles(points, triangles):
    """(k, m) float64 squared distances from every point (k, 3) to every triangle
    (m, 3, 3), by brute force: the foot in the plane where it falls inside, else the
    nearest point of the three sides."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    normal = np.cross(b - a, c - a)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    p = points[:, None, :]
    foot = p - np.einsum("kmx,mx->km", p - a, normal)[..., None] * normal
    inside = np.ones(foot.shape[:2], dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("kmx,mx->km", np.cross(v - u, foot - u), normal) >= 0
    best = np.where(inside, np.sum((p - foot) ** 2, axis=2), np.inf)
    for u, v in ((a, b), (b, c), (c, a)):
        t = np.clip(np.einsum("kmx,mx->km", p - u, v - u) / np.sum((v - u) ** 2, axis=1), 0, 1)
        best = np.minimum(best, np.sum((p - (u + t[..., None] * (v - u))) ** 2, axis=2))
    return best


@pytest.mark.parametrize("exact", [False, True])
def test_closest_points_among_long_thin_triangles(exact):
    # the bench's open cylinder: triangles 30 times longer than wide, whose barycenters
    # lie far from most of their points, so that the nearest barycenters miss the face
    mesh = _open_cylinder(256, 4, 3.0)
    rng = np.random.default_rng(5)
    t, z = rng.uniform(0, 2 * np.pi, 400), rng.uniform(-1.5, 1.5, 400)
    points = np.c_[np.cos(t), np.sin(t), z] * np.r_[rng.uniform(0.99, 1.01, 400)][:, None] ** [1, 1, 0]
    distances = _squared_distances_to_triangles(points, mesh.V[mesh.F])
    truth = distances.min(axis=1)
    found = core.closest_points(mesh, points, exact=exact)
    np.testing.assert_allclose(np.sum((found - points) ** 2, axis=1), truth, atol=1e-12)
    barycenters_only = mesh.barycenter_tree.query(points, k=16)[1]
    assert np.any(np.take_along_axis(distances, barycenters_only, axis=1).min(axis=1) > truth + 1e-8)


def test_exact_closest_points_certify_the_nearest_face():
    mesh = load_mesh("decimated-knight.off")  # large flat triangles next to small ones
    rng = np.random.default_rng(2)
    points = mesh.V[rng.choice(mesh.n_vertices, 300)] + rng.normal(size=(300, 3)) * 0.02 * mesh.bounding_box_diagonal
    truth = _squared_distances_to_triangles(points, mesh.V[mesh.F]).min(axis=1)
    found = core.closest_points(mesh, points, exact=True)
    np.testing.assert_allclose(np.sum((found - points) ** 2, axis=1), truth, atol=1e-12)


@pytest.mark.parametrize("exact", [False, True])
def test_closest_points_searched_in_parts_by_threads_are_the_same(exact):
    mesh = load_mesh("bumpy.off")
    rng = np.random.default_rng(7)
    points = mesh.V[rng.choice(mesh.n_vertices, 20_000)] + rng.normal(size=(20_000, 3)) * 0.01
    faces, feet = core.closest_faces_and_points(mesh, points, exact=exact)  # in parts, on two threads
    alone = [core.closest_faces_and_points(mesh, part, exact=exact) for part in np.array_split(points, 40)]
    np.testing.assert_array_equal(feet, np.concatenate([q for _, q in alone]))  # 500 points: one part, one thread
    np.testing.assert_array_equal(faces, np.concatenate([f for f, _ in alone]))


def test_the_boundary_is_fitted_like_the_surface():
    # a coarse open cylinder's rims: unfitted, the rim edges cut inside the input's rim
    # by their sag; fitted, their corners lie outside and the edges straddle it
    mesh = _open_cylinder(256, 4, 3.0)
    results = [core.quad_remesh(mesh, 400, fit_surface=fit) for fit in (False, True)]
    assert all(r.pure_quad for r in results)
    rim = [np.abs(np.abs(r.V[:, 2]) - 1.5) < 1e-9 for r in results]
    radius = [np.linalg.norm(r.V[k][:, :2], axis=1) for r, k in zip(results, rim)]
    assert np.all((radius[0] > np.cos(np.pi / 256) - 1e-9) & (radius[0] < 1 + 1e-9))  # unfitted: on the rim
    assert radius[1].min() > 1.0  # fitted: outside it
    on, fitted = (core.mesh_quality(r.V, r.faces, mesh, samples=20_000) for r in results)
    assert fitted.flipped_faces == 0
    assert fitted.hausdorff_symmetric < 0.75 * on.hausdorff_symmetric



def test_a_polygon_sags_by_the_input_vertex_beneath_it():
    # a pyramid under a square: its apex, off the square's centre, is the farthest point,
    # farther than the surface's nearest point to the square's centre
    from core.vertex_placement import _polygon_sags

    h = 0.4
    pyramid = core.TriMesh(np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [0.5, 0.3, h]], float),
                           np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]))
    square = pyramid.V[:4].copy()
    centre = square.mean(axis=0, keepdims=True)
    centre_sag = centre - core.closest_points(pyramid, centre)
    assert -h < centre_sag[0, 2] < -0.5 * h
    np.testing.assert_allclose(_polygon_sags(pyramid, square, [np.arange(4)], centre_sag), [[0, 0, -h]], atol=1e-12)


def test_fitting_to_the_input_vertices_brings_the_quads_nearer_a_coarse_input():
    # the rocker arm has 625 vertices, the quads 3000: the input strays farthest from the
    # quads at its vertices, which the quads' centroids do not see
    mesh = load_mesh("rocker-arm1250.off")
    fitted = core.quad_remesh(mesh, 3000)
    centroids_only = core.quad_remesh(mesh, 3000, tuning=core.RemeshTuning(placement=core.VertexPlacement(fit_to_input_vertices=False)))
    distance = [core.mesh_quality(r.V, r.faces, mesh, samples=40_000).hausdorff_symmetric
                for r in (fitted, centroids_only)]
    assert distance[0] < 0.97 * distance[1]  # measured 0.657% against 0.698%


def test_knife_edges_keep_output_vertices_on_them():
    # quads across a crease over which the surface turns by more than 110 degrees cut it
    # off: the decimated knight's largest distance at 3,000 quads (1.09%) lay on one
    from core.surface_search import closest_on_edges

    mesh = load_mesh("decimated-knight.off")
    knife = core.sharp_edges(mesh, core.VertexPlacement().snap_crease)

    def on_knife(V):
        return int(np.sum(np.linalg.norm(closest_on_edges(mesh, knife, V) - V, axis=1) < 1e-12))

    snapped = core.quad_remesh(mesh, 3000)
    crossing = core.quad_remesh(mesh, 3000, tuning=core.RemeshTuning(placement=core.VertexPlacement(snap_crease=np.pi)))
    q_snapped, q_crossing = (core.mesh_quality(r.V, r.faces, mesh, samples=40_000) for r in (snapped, crossing))
    assert snapped.pure_quad and q_snapped.manifold and q_snapped.flipped_faces == 0
    assert on_knife(snapped.V) > 2 * on_knife(crossing.V)
    assert q_snapped.hausdorff_symmetric < 0.85 * q_crossing.hausdorff_symmetric


@pytest.mark.parametrize("where", ["first", "last"])
def test_a_loose_vertex_changes_nothing(where):
    # a vertex no face uses (left over from modelling) is kept in V but takes no part:
    # arrays over vertices have len(V) entries, not the count of used ones
    mesh = load_mesh("torus.obj")
    loose = np.array([[10.0, 10.0, 10.0]])
    if where == "first":
        with_loose = core.TriMesh(np.r_[loose, mesh.V], mesh.F + 1)
    else:
        with_loose = core.TriMesh(np.r_[mesh.V, loose], mesh.F)
    plain, result = core.quad_remesh(mesh, 500), core.quad_remesh(with_loose, 500)
    assert result.pure_quad and len(result.faces) == len(plain.faces)
    np.testing.assert_allclose(np.sort(result.V, axis=0), np.sort(plain.V, axis=0), atol=1e-9)
