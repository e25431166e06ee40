import numpy as np
import pytest
import scipy.sparse as sp

import core
from conftest import load_field, load_mesh


def seam_residuals(res, field):
    """Q f(p_g) - f(p_f) - tau at both ends of every cut edge, and the matchings."""
    mesh = field.bundle.mesh
    N, U = field.N, res.reduction
    combed, _ = core.combing(core.principal_matching(field))
    edge_to_adj = np.full(mesh.n_edges, -1)
    edge_to_adj[field.bundle.inner_edges] = np.arange(len(field.bundle.inner_edges))
    m = combed.matching[edge_to_adj[res.cut_edges]]
    out = []
    if len(res.cut_edges) == 0:
        return 0.0, m
    for end in (0, 1):
        p = mesh.EV[res.cut_edges, end]
        for face, side in ((mesh.EF[res.cut_edges, 0], "f"), (mesh.EF[res.cut_edges, 1], "g")):
            w = res.cut.F[face, np.argmax(mesh.F[face] == p[:, None], axis=1)]
            if side == "f":
                Ff = res.N_functions[w]
            else:
                Fg = res.N_functions[w]
        # (P_m F_g)_k = F_g[k + m] must equal F_f[k] + T
        shifted = np.take_along_axis(Fg, (np.arange(N)[None, :] + m[:, None]) % N, axis=1)
        out.append(shifted - Ff - res.translations @ U.T)
    return np.abs(np.stack(out)).max(), m


@pytest.mark.parametrize("name", ["bumpy.rawfield", "torus.rawfield", "vase-4.rawfield", "vase-2.rawfield"])
@pytest.mark.parametrize("integral", [False, True])
def test_seam_conditions_hold_exactly(name, integral):
    field = core.principal_matching(load_field(name))
    scale = 15 / field.bundle.mesh.bounding_box_diagonal
    res = core.seamless_integration(field, scale=scale, integral=integral)
    residual, _ = seam_residuals(res, field)
    assert residual < 1e-9
    if integral:
        assert np.abs(res.translations - np.rint(res.translations)).max() < 1e-9
    # the cut mesh is a disc carrying the functions
    assert core.TriMesh(res.cut.V, res.cut.F).euler_characteristic == 1


def test_integer_isolines_meet_across_the_cut():
    field = core.principal_matching(load_field("bumpy.rawfield"))
    mesh = field.bundle.mesh
    res = core.seamless_integration(field, scale=20 / mesh.bounding_box_diagonal, integral=True)
    _, m = seam_residuals(res, field)
    N = field.N
    F = res.N_functions
    f_face, g_face = mesh.EF[res.cut_edges, 0], mesh.EF[res.cut_edges, 1]
    a, b = mesh.EV[res.cut_edges, 0], mesh.EV[res.cut_edges, 1]
    corner = lambda face, p: res.cut.F[face, np.argmax(mesh.F[face] == p[:, None], axis=1)]
    checked = 0
    for i in range(len(res.cut_edges)):
        for k in range(N):
            fa, fb = F[corner(f_face[i:i + 1], a[i:i + 1])[0], k], F[corner(f_face[i:i + 1], b[i:i + 1])[0], k]
            kg = (k + m[i]) % N
            ga, gb = F[corner(g_face[i:i + 1], a[i:i + 1])[0], kg], F[corner(g_face[i:i + 1], b[i:i + 1])[0], kg]
            lo, hi = sorted((fa, fb))
            levels = np.arange(np.ceil(lo), np.floor(hi) + 1)
            if levels.size == 0 or fb == fa:
                continue
            t_f = (levels - fa) / (fb - fa)
            shift = np.rint(ga - fa)
            t_g = (levels + shift - ga) / (gb - ga)
            np.testing.assert_allclose(t_f, t_g, atol=1e-9)
            checked += levels.size
    assert checked > 50


def test_rounding_strategies():
    field = core.principal_matching(load_field("bumpy.rawfield"))
    scale = 20 / field.bundle.mesh.bounding_box_diagonal
    free = core.seamless_integration(field, scale=scale, integral=False)
    greedy = core.seamless_integration(field, scale=scale, rounding="greedy")
    batch = core.seamless_integration(field, scale=scale, rounding="batch")
    # rounding only adds constraints; batches need fewer solves
    assert free.energy <= min(greedy.energy, batch.energy) + 1e-9
    assert batch.solves < greedy.solves
    assert batch.energy < 1.1 * greedy.energy


def test_rounding_singularities_puts_them_on_integer_points():
    field = core.principal_matching(load_field("bumpy.rawfield"))
    res = core.seamless_integration(field, scale=15 / field.bundle.mesh.bounding_box_diagonal,
                                    round_singularities=True)
    singular = np.isin(res.cut.to_original, field.sing_local_cycles)
    values = res.functions[singular]
    assert np.abs(values - np.rint(values)).max() < 1e-9
    assert seam_residuals(res, field)[0] < 1e-9


def test_setting_up_and_rounding_report_their_progress_and_stop_on_cancel():
    field = core.principal_matching(load_field("bumpy.rawfield"))
    integrator = core.SeamlessIntegrator(field, 15 / field.bundle.mesh.bounding_box_diagonal,
                                         round_singularities=True, injective=True)
    calls = []
    integrator.integrate(progress=lambda fraction, text: calls.append((fraction, text)))
    setting_up = []
    core.SeamlessIntegrator(field, 15 / field.bundle.mesh.bounding_box_diagonal, round_singularities=True,
                            progress=lambda fraction, text: setting_up.append(text))
    assert len(setting_up) >= 3 and set(setting_up) == {"setting up the integration"}
    rounding = [f for f, text in calls if text == "rounding to integers"]
    assert len(rounding) >= 3 and rounding == sorted(rounding) and 0 <= rounding[0] and rounding[-1] <= 0.5
    assert all(f >= rounding[-1] for f, text in calls if text != "rounding to integers")  # the untangling's

    class Cancelled(Exception):
        pass

    def cancel(fraction, text):
        if text == "rounding to integers" and fraction > 0.01:
            raise Cancelled

    with pytest.raises(Cancelled):
        integrator.integrate(progress=cancel)


@pytest.mark.parametrize("target", [400, 600, 1000])
@pytest.mark.parametrize("rounding", ["batch", "greedy"])
def test_coupled_singular_values_are_all_rounded(target, rounding):
    # Spherers' eight cones are tied together through the cut: once seven are on grid
    # points the last one's value is implied, and a free choice of the others can make it
    # half-integral. Rounding one value at a time without the seam lattice left cones off
    # the grid at 600 faces and then failed on the translations.
    mesh = load_mesh("spherers.obj")
    field = core.principal_matching(core.power_field(core.FaceTangentBundle(mesh), 4).to_raw())
    res = core.seamless_integration(field, scale=np.sqrt(target / mesh.face_areas.sum()), round_singularities=True,
                                    rounding=rounding)
    assert res.unrounded_singularities == 0
    values = res.functions[np.isin(res.cut.to_original, field.sing_local_cycles)]
    assert np.abs(values - np.rint(values)).max() < 1e-9
    assert np.abs(res.translations - np.rint(res.translations)).max() < 1e-9
    assert seam_residuals(res, field)[0] < 1e-9


def test_crowded_singularities_stay_off_the_grid_and_the_translations_still_round():
    # The rocker arm's sharp features give 59 singularities on 1,250 triangles; at 800 faces
    # some lie closer than a grid spacing and cannot take distinct grid points. Those stay
    # off the grid (their values real) instead of failing the whole rounding.
    mesh = load_mesh("rocker-arm1250.off")
    bundle = core.FaceTangentBundle(mesh)
    f_e, d_e = core.edge_constraints(mesh, core.sharp_edges(mesh, np.radians(40)))
    field = core.principal_matching(core.power_field(bundle, 4, f_e, d_e).to_raw())
    res = core.seamless_integration(field, scale=np.sqrt(800 / mesh.face_areas.sum()), round_singularities=True)
    assert np.abs(res.translations - np.rint(res.translations)).max() < 1e-9
    assert seam_residuals(res, field)[0] < 1e-9
    singular = np.isin(res.cut.to_original, field.sing_local_cycles)
    values = res.functions[singular]
    on_grid = np.all(np.abs(values - np.rint(values)) < 1e-9, axis=1)
    assert len(np.unique(res.cut.to_original[singular][~on_grid])) == res.unrounded_singularities
    # 6 of 59 with numpy 1.26, 8 with numpy 2: which ones collide is a discrete outcome
    assert res.unrounded_singularities <= len(field.sing_indices) // 6


@pytest.mark.parametrize("mesh_name", ["vase.off", "torus.obj"])
@pytest.mark.parametrize("N", [2, 3, 4, 6, 7, 11])
def test_every_N_integrates(mesh_name, N):
    tb = core.FaceTangentBundle(load_mesh(mesh_name))
    field = core.principal_matching(core.power_field(tb, N).to_raw())
    res = core.seamless_integration(field, scale=10 / tb.mesh.bounding_box_diagonal)
    assert seam_residuals(res, field)[0] < 1e-8
    assert np.abs(res.translations - np.rint(res.translations)).max(initial=0) < 1e-9
    assert res.functions.shape[1] == (N // 2 if N % 2 == 0 else N)


def test_triangular_symmetry_for_hexagonal_patterns():
    tb = core.FaceTangentBundle(load_mesh("vase.off"))
    field = core.principal_matching(core.power_field(tb, 6).to_raw())
    res = core.seamless_integration(field, scale=8 / tb.mesh.bounding_box_diagonal,
                                    reduction=core.triangular_symmetry(6))
    F = res.N_functions
    np.testing.assert_allclose(F[:, 2], F[:, 1] - F[:, 0], atol=1e-12)
    assert seam_residuals(res, field)[0] < 1e-9


def test_incompatible_reduction_is_refused():
    field = core.principal_matching(load_field("bumpy.rawfield"))
    with pytest.raises(core.FieldError, match="does not commute"):
        core.seamless_integration(field, reduction=np.array([[1.0, 0], [0, 1], [0, 0], [0, 0]]))


def test_flipped_faces_are_counted():
    field = core.principal_matching(load_field("bumpy.rawfield"))
    result = core.seamless_integration(field, scale=15 / field.bundle.mesh.bounding_box_diagonal)
    # the same faces the cut mesh's own orientation test finds folded
    assert result.flipped == count_folded(result) == 0
    torus = core.principal_matching(load_field("torus.rawfield"))
    folded = core.seamless_integration(torus, scale=15 / torus.bundle.mesh.bounding_box_diagonal)
    # and the faces around cones whose fans turn by the wrong angle (a -1/4 cone that
    # turns by pi / 2 instead of 5 pi / 2), where some faces fold too
    assert folded.flipped > count_folded(folded) > 0


def uv_orientation(result):
    """(nF,) float64 twice the signed area of every face in the (f0, f1) plane."""
    uv = result.functions[:, :2][result.cut.F]
    e1, e2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    return e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]


def count_folded(result):
    """Faces whose (f0, f1) image turns clockwise or has (nearly) no area."""
    area = uv_orientation(result)
    return int(np.sum(area <= 1e-8 * np.median(np.abs(area))))


@pytest.mark.parametrize("round_singularities", [False, True])
def test_locally_injective_map_has_no_folds_and_keeps_its_integers(round_singularities):
    field = core.principal_matching(load_field("bumpy.rawfield"))
    mesh = field.bundle.mesh
    scale = 7 / mesh.bounding_box_diagonal  # the plain map folds over 2 and 7 faces
    plain = core.seamless_integration(field, scale=scale, round_singularities=round_singularities)
    untangled = core.seamless_integration(field, scale=scale, round_singularities=round_singularities,
                                          injective=True)
    assert plain.flipped > 0 and count_folded(plain) == plain.flipped
    assert untangled.flipped == 0 and uv_orientation(untangled).min() > 0
    # the integer data and the seam conditions are kept exactly
    np.testing.assert_array_equal(untangled.translations, plain.translations)
    assert seam_residuals(untangled, field)[0] < 1e-9
    if round_singularities:
        singular = np.isin(untangled.cut.to_original, field.sing_local_cycles)
        np.testing.assert_array_equal(untangled.functions[singular], plain.functions[singular])
    # only faces near the folds move, at a moderate price in fitting energy
    moved = np.abs(untangled.functions - plain.functions).max(axis=1) > 1e-9
    assert moved.mean() < 0.5
    assert plain.energy < untangled.energy < 1.5 * plain.energy
    # and the isolines close into a mesh of the surface's topology
    polygons = core.mesh_isolines(untangled, mesh)
    assert polygons.n_open_regions == 0
    quality = core.mesh_quality(polygons.V, polygons.faces, mesh, samples=1000)
    assert quality.manifold and quality.euler_characteristic == mesh.euler_characteristic


def test_a_fan_that_wraps_twice_is_a_branch_point():
    # eight triangles around vertex 0 whose images turn counter-clockwise, once or twice
    F = np.array([[0, 1 + k, 1 + (k + 1) % 8] for k in range(8)])
    check = np.r_[True, np.zeros(8, dtype=bool)]
    for turns, expected in ((1, False), (2, True)):
        angle = 2 * np.pi * turns * np.arange(8) / 8
        ring = np.c_[np.cos(angle), np.sin(angle)]
        values = np.concatenate([np.zeros((9, 2))[:1], ring])[F]
        u, v = values[:, 1] - values[:, 0], values[:, 2] - values[:, 0]
        det = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
        assert np.all(det > 0)  # no face folds either way
        assert core.injectivity.branch_vertices(F, values, check)[0] == expected
    # a -1/4 cone's faces must turn by 5 pi / 2: by pi / 2 (all counter-clockwise) is wrong
    cone = np.r_[2.5 * np.pi, np.full(8, np.nan)]
    for total, expected in ((2.5 * np.pi, False), (0.5 * np.pi, True)):
        angle = total * np.arange(9) / 8
        ring = np.c_[np.cos(angle), np.sin(angle)]
        corners = np.stack([np.zeros((8, 2)), ring[:-1], ring[1:]], axis=1)
        assert core.injectivity.branch_vertices(F, corners, cone)[0] == expected


def test_cones_whose_fans_turn_wrongly_after_rounding_move_a_disc():
    # rounded at 30 lines across, some -1/4 cones of torus.rawfield sit on fans small
    # against the grid: the least-squares map bends the fan alone, which turns by pi / 2
    field = core.principal_matching(load_field("torus.rawfield"))
    mesh = field.bundle.mesh
    scale = 30 / mesh.bounding_box_diagonal

    def integrate(stiffness=100.0):
        return core.SeamlessIntegrator(field, scale, round_singularities=True, injective=True,
                                       stiffness=stiffness).integrate()

    stiff = integrate()
    assert stiff.flipped == 0 and stiff.unrounded_singularities == 0
    values = stiff.functions[:, :2][stiff.cut.F]
    expected = 2 * np.pi * (1 - field.sing_indices / 4)
    turned = core.injectivity.angle_sums(mesh.F, values, mesh.n_vertices)[field.sing_local_cycles]
    np.testing.assert_allclose(turned, expected, atol=1e-6)
    assert seam_residuals(stiff, field)[0] < 1e-9
    singular = np.isin(stiff.cut.to_original, field.sing_local_cycles)
    np.testing.assert_allclose(stiff.functions[singular], np.rint(stiff.functions[singular]), atol=1e-9)
    # without the stiffer disc untangling cannot turn those fans back
    assert integrate(stiffness=1.0).flipped > 0


def test_injectivity_leaves_fold_free_maps_alone():
    field = core.principal_matching(load_field("bumpy.rawfield"))
    scale = 15 / field.bundle.mesh.bounding_box_diagonal
    plain = core.seamless_integration(field, scale=scale)
    untangled = core.seamless_integration(field, scale=scale, injective=True)
    assert plain.flipped == 0
    np.testing.assert_array_equal(untangled.functions, plain.functions)


def test_injectivity_reports_the_folds_it_cannot_remove(monkeypatch):
    # the decimated knight's field has singularities on neighbouring vertices: rounded, a few
    # triangles have all corners pinned onto one grid line
    mesh = load_mesh("decimated-knight.off")
    bundle = core.FaceTangentBundle(mesh)
    faces, directions = core.edge_constraints(mesh, core.sharp_edges(mesh, np.radians(40)))
    field = core.principal_matching(core.power_field(bundle, 4, faces, directions).to_raw())
    scale = np.sqrt(3000 / mesh.face_areas.sum())
    plain = core.seamless_integration(field, scale=scale)
    steps = []

    class Counted(core.injectivity.ConstrainedSolver):
        def __init__(self, *args, **kwargs):
            steps.append(1)
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(core.injectivity, "ConstrainedSolver", Counted)
    untangled = core.seamless_integration(field, scale=scale, injective=True, reround=False)
    assert 0 < untangled.flipped < plain.flipped
    # where the penalty is at its stiffest and no step helps, the region stops there
    # instead of repeating it to the last iteration (measured: 121 steps instead of 295)
    assert len(steps) < 150
    assert count_folded(untangled) == untangled.flipped
    assert seam_residuals(untangled, field)[0] < 1e-9


def test_folds_the_integers_leave_are_rounded_away():
    # torus.obj's designed field at a grid of 4 mean edges: the rounded translations leave
    # one fold that no untangling removes; another integer for a translation next to it
    # leaves none
    bundle = core.FaceTangentBundle(load_mesh("torus.obj"))
    field = core.principal_matching(core.power_field(bundle, 4).to_raw())
    mesh = bundle.mesh
    mean = np.linalg.norm(mesh.V[mesh.EV[:, 0]] - mesh.V[mesh.EV[:, 1]], axis=1).mean()
    scale = 1 / (4 * mean)
    once = core.seamless_integration(field, scale=scale, injective=True, reround=False)
    again = core.seamless_integration(field, scale=scale, injective=True)
    assert once.flipped == count_folded(once) == 1
    assert again.flipped == count_folded(again) == 0
    assert not np.array_equal(again.translations, once.translations)
    assert np.abs(again.translations - np.rint(again.translations)).max() < 1e-9
    assert seam_residuals(again, field)[0] < 1e-9


def test_the_untangling_region_checks_whole_fans_across_the_cut():
    # a fold-free map: the checks on a region along the cut must agree with the whole
    # mesh's, so they must see the fans of the cut vertices on both sides of the cut
    from core.injectivity import _region_checks, face_gradients, not_injective

    bundle = core.FaceTangentBundle(load_mesh("torus.obj"))
    field = core.principal_matching(core.power_field(bundle, 4).to_raw())
    mesh = bundle.mesh
    res = core.seamless_integration(field, scale=12 / mesh.bounding_box_diagonal)
    assert count_folded(res) == 0
    cut = res.cut
    gx, gy = face_gradients(bundle.gradient_matrix(cut.F, len(cut.V)), cut.F)
    n = res.functions.shape[1]
    var = cut.F[:, :, None] * n + np.arange(2)
    x = res.functions.ravel()
    expected = np.full(mesh.n_vertices, 2 * np.pi)
    expected[field.sing_local_cycles] = 2 * np.pi * (1 - field.sing_indices / field.N)
    winding = (mesh.F, expected)
    assert not not_injective(gx, gy, x[var], winding).any()
    along_cut = np.flatnonzero(np.isin(mesh.F, mesh.EV[res.cut_edges]).any(axis=1))
    reference = np.median(np.abs(core.injectivity.jacobian_determinants(gx, gy, x[var])))
    bad, wrapping = _region_checks(gx, gy, var, mesh.F, winding, reference, along_cut)
    assert not bad(x).any() and not wrapping(x).any()
    # and on a map that folds they find what the whole mesh's check finds
    folding = core.seamless_integration(field, scale=4 / mesh.bounding_box_diagonal)
    assert np.array_equal(folding.cut.F, cut.F)
    y = folding.functions.ravel()
    every = not_injective(gx, gy, y[var], winding, reference)
    assert every[along_cut].any()
    assert np.array_equal(bad(y), every[along_cut])


def test_injectivity_needs_a_two_dimensional_map():
    tb = core.FaceTangentBundle(load_mesh("vase.off"))
    field = core.principal_matching(core.power_field(tb, 2).to_raw())
    with pytest.raises(core.UnsupportedError, match="two independent functions"):
        core.seamless_integration(field, injective=True)


def test_rounding_keeps_nearby_singularities_on_different_grid_points():
    # four values that all round to 0: as two (u, v) blocks of nearby singular vertices
    # they must not both land on the grid point (0, 0)
    from core.linear_solvers import ConstrainedSolver
    from core.integer_rounding import round_to_integers

    A = sp.identity(4, format="csr")
    b = np.array([0.2, 0.1, 0.3, 0.05])
    system = ConstrainedSolver(A, sp.csr_matrix((0, 4)), b, np.zeros(0), 1e-12)
    stages = [np.arange(4)]
    together, _, _, _ = round_to_integers(system, system.solve(), stages, "batch")
    np.testing.assert_allclose(together, 0.0, atol=1e-12)
    blocks = (np.array([[0, 1]]), np.array([[2, 3]]))
    apart, _, left, _ = round_to_integers(system, system.solve(), stages, "batch", blocks)
    assert not left and np.allclose(apart, np.rint(apart), atol=1e-12)
    assert np.abs(apart[:2] - apart[2:]).max() > 0.5


def test_a_vertex_released_from_a_boundary_isoline_alone_keeps_the_lattice():
    # a singular value a that must stay below a boundary value b, tied to it by the
    # lattice (a == b): neither can be rounded, so both are released. A vertex held on
    # the grid gives up its integrality, and the lattice is built again without it; one
    # that was only on a boundary isoline leaves the lattice as it was (rebuilding it,
    # 66 ms a time on Suzanne, had taken 22 of 42 s at 1,000 faces)
    from core.linear_solvers import ConstrainedSolver
    from core.seam_lattice import SeamLattice
    from core.integer_rounding import round_to_integers

    system = ConstrainedSolver(sp.identity(2, format="csr"), sp.csr_matrix((0, 2)), np.array([0.4, 0.5]),
                               np.zeros(0), 1e-12)
    sides = (np.array([0]), np.array([1]), np.array([-1.0]))
    for on_the_grid in (False, True):
        built = []

        def relax(variable):
            def build(fixed):
                built.append(variable)
                return SeamLattice([0, 1], [[1], [1]])
            return np.array([variable]), on_the_grid, build

        x, _, left, fixed = round_to_integers(system, system.solve(), [np.arange(2), np.zeros(0, np.int64)],
                                               "batch", lattice=SeamLattice([0, 1], [[1], [1]]), relax=relax,
                                               sides=sides)
        assert sorted(left) == [0, 1] and not fixed
        assert x[0] < x[1]
        assert built == ([0, 1] if on_the_grid else [])


def test_rounding_keeps_a_triangle_of_singular_corners_from_collapsing():
    # three corners (u, v) that all round onto the line v = 0
    from core.linear_solvers import ConstrainedSolver
    from core.integer_rounding import round_to_integers

    b = np.array([0.1, 0.1, 1.2, 0.2, 2.1, 0.3])
    system = ConstrainedSolver(sp.identity(6, format="csr"), sp.csr_matrix((0, 6)), b, np.zeros(0), 1e-12)
    corners = np.arange(6).reshape(1, 3, 2)

    def area(y):
        u, v = y[corners[0, :, 0]], y[corners[0, :, 1]]
        return (u[1] - u[0]) * (v[2] - v[0]) - (u[2] - u[0]) * (v[1] - v[0])

    assert area(b) > 0
    free, _, _, _ = round_to_integers(system, system.solve(), [np.arange(6)], "batch")
    assert abs(area(free)) < 1e-12  # what rounding alone does
    guarded, _, left, _ = round_to_integers(system, system.solve(), [np.arange(6)], "batch", pinned=corners)
    assert not left and np.allclose(guarded, np.rint(guarded), atol=1e-12)
    assert area(guarded) > 0.5


def test_rounding_keeps_a_singular_value_inside_the_boundary_isoline():
    from core.linear_solvers import ConstrainedSolver
    from core.integer_rounding import round_to_integers

    b = np.array([0.4, 0.3])  # a singular value just inside a boundary value
    system = ConstrainedSolver(sp.identity(2, format="csr"), sp.csr_matrix((0, 2)), b, np.zeros(0), 1e-12)
    free, _, _, _ = round_to_integers(system, system.solve(), [np.arange(2)], "batch")
    assert abs(free[0] - free[1]) < 1e-12
    sides = (np.array([0]), np.array([1]), np.array([1.0]))
    guarded, _, left, _ = round_to_integers(system, system.solve(), [np.arange(2)], "batch", sides=sides)
    assert not left and np.allclose(guarded, np.rint(guarded)) and guarded[0] > guarded[1]


def test_boundary_on_integer_isolines():
    mesh = load_mesh("vase.off")
    bundle = core.FaceTangentBundle(mesh)
    faces, directions = core.edge_constraints(mesh, mesh.is_boundary_edge)
    field = core.principal_matching(core.power_field(bundle, 4, faces, directions).to_raw())
    scale = 1 / np.sqrt(mesh.face_areas.sum() / 1500)
    res = core.seamless_integration(field, scale=scale, round_singularities=True, boundary_isolines=True)
    assert res.unrounded_singularities == 0 and res.unrounded_boundary == 0
    residual, _ = seam_residuals(res, field)
    assert residual < 1e-9
    # along every boundary edge one of the two functions is constant, at an integer
    edges = np.flatnonzero(mesh.is_boundary_edge)
    face = np.maximum(mesh.EF[edges, 0], mesh.EF[edges, 1])
    ends = [res.cut.F[face, np.argmax(mesh.F[face] == mesh.EV[edges, k][:, None], axis=1)] for k in (0, 1)]
    f0, f1 = res.functions[ends[0]], res.functions[ends[1]]
    constant = np.abs(f0 - f1) < 1e-9
    integral = np.abs(f0 - np.rint(f0)) < 1e-9
    assert np.all(np.any(constant & integral, axis=1))
    plain = core.seamless_integration(field, scale=scale, round_singularities=True)
    g0, g1 = plain.functions[ends[0]], plain.functions[ends[1]]
    assert not np.all(np.any((np.abs(g0 - g1) < 1e-9) & (np.abs(g0 - np.rint(g0)) < 1e-9), axis=1))


@pytest.mark.parametrize("name, integral, round_singularities", [
    ("bumpy.rawfield", False, False), ("bumpy.rawfield", True, True), ("vase-4.rawfield", True, False),
    ("torus.rawfield", True, False)])
def test_the_seam_conditions_eliminated_give_the_same_integration(monkeypatch, name, integral,
                                                                  round_singularities):
    # the reduced system (one unknown per vertex and function, the seam conditions solved
    # exactly by elimination) against the full one that keeps them as constraints
    from core import seamless
    from core.seam_lattice import seam_basis

    field = core.principal_matching(load_field(name))
    scale = 15 / field.bundle.mesh.bounding_box_diagonal
    kwargs = dict(scale=scale, integral=integral, round_singularities=round_singularities)
    bases = []

    def recorded(*args):
        bases.append(seam_basis(*args))
        return bases[-1]

    monkeypatch.setattr(seamless, "seam_basis", recorded)
    reduced = core.seamless_integration(field, **kwargs)
    assert bases[0] is not None and bases[0].shape[1] < bases[0].shape[0]
    monkeypatch.setattr(seamless, "seam_basis", lambda *a: None)
    full = core.seamless_integration(field, **kwargs)
    np.testing.assert_allclose(reduced.functions, full.functions, atol=1e-7)
    np.testing.assert_allclose(reduced.translations, full.translations, atol=1e-7)
    assert seam_residuals(reduced, field)[0] < 1e-9


def test_a_fixed_combination_of_variables():
    from core.linear_solvers import ConstrainedSolver

    # min |x|^2 / 2 - b.x with x0 + x1 fixed at 1: x = b - mu (1, 1, 0), mu = (b0 + b1 - 1) / 2
    b = np.array([0.3, 0.9, 0.5])
    system = ConstrainedSolver(sp.identity(3, format="csr"), sp.csr_matrix((0, 3)), b, np.zeros(0), 1e-12,
                               fixing=sp.csr_matrix(np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])))
    mu = (b[0] + b[1] - 1) / 2
    np.testing.assert_allclose(system.solve([0], [1.0]), b - mu * np.array([1, 1, 0]), atol=1e-12)
    np.testing.assert_allclose(system.solve([0, 1], [1.0, 2.0]), [0.2, 0.8, 2.0], atol=1e-12)


def test_null_space_basis_of_sparse_rows():
    from core.elimination import null_space_basis

    rng = np.random.default_rng(3)
    n = 40
    rows = [rng.choice(n, size=rng.integers(1, 5), replace=False) for _ in range(12)]
    C = sp.lil_matrix((13, n))
    for i, cols in enumerate(rows):
        C[i, cols] = rng.normal(size=len(cols))
    C[12] = C[0] - 2 * C[1]  # a redundant row
    C = C.tocsr()
    T = null_space_basis(C)
    assert np.abs(C @ T).max() < 1e-12
    assert T.shape == (n, n - np.linalg.matrix_rank(C.toarray()))
    assert np.linalg.matrix_rank(T.toarray()) == T.shape[1]
    untouched = np.setdiff1d(np.arange(n), np.concatenate(rows))
    assert np.all(np.diff(T[untouched].indptr) == 1)  # columns no row touches stay their own


def test_a_failed_reduced_factorization_falls_back_to_the_constrained_system(monkeypatch):
    from core import linear_solvers

    field = core.principal_matching(load_field("bumpy.rawfield"))
    kwargs = dict(scale=15 / field.bundle.mesh.bounding_box_diagonal, integral=True, round_singularities=True)
    reduced = core.seamless_integration(field, **kwargs)

    def singular(B):
        raise core.SingularSystemError("Factor is exactly singular")

    monkeypatch.setattr(linear_solvers, "_splu", singular)  # the reduced system's symmetric factorization
    fallen_back = core.seamless_integration(field, **kwargs)
    np.testing.assert_allclose(fallen_back.functions, reduced.functions, atol=1e-7)
    assert seam_residuals(fallen_back, field)[0] < 1e-9


def test_schur_entries_from_sparse_forward_solves():
    # the rounding's Schur complement over fixed combinations of variables, from forward
    # solves over the rows the combinations reach, against full solves
    import scipy.sparse.linalg as spla
    from core.linear_solvers import ConstrainedSolver, _ForwardColumns, _splu

    mesh = load_mesh("bumpy.off")
    n = len(mesh.V)
    adjacency = sp.coo_matrix((np.ones(len(mesh.EV)), tuple(mesh.EV.T)), shape=(n, n))
    adjacency = adjacency + adjacency.T
    A = (sp.diags(np.asarray(adjacency.sum(axis=1)).ravel()) - adjacency + 1e-3 * sp.identity(n)).tocsc()
    rng = np.random.default_rng(5)
    k = 6
    cols = np.concatenate([rng.choice(n, 2, replace=False) for _ in range(k)])
    fixing = sp.csr_matrix((rng.normal(size=2 * k), (np.repeat(np.arange(k), 2), cols)), shape=(k, n))
    forward = _ForwardColumns(_splu(A))
    Y = forward.solve(fixing.T)
    assert Y.nnz < 0.5 * n * k  # only the rows the right-hand sides reach
    S = (Y.T @ Y.multiply(forward.inverse_diagonal[:, None])).toarray()
    np.testing.assert_allclose(S, fixing @ spla.spsolve(A, fixing.T.toarray()), rtol=1e-9, atol=1e-12)

    b, values = rng.normal(size=n), rng.normal(size=k)
    system = ConstrainedSolver(A, sp.csr_matrix((0, n)), b, np.zeros(0), 1e-12, fixing=fixing)
    system.solve()
    assert system._forward is not None
    kkt = sp.bmat([[A, fixing.T], [fixing, None]], format="csc")
    expected = spla.spsolve(kkt, np.r_[b, values])[:n]
    np.testing.assert_allclose(system.solve(range(k), values), expected, atol=1e-10)
    np.testing.assert_allclose(system.solve(range(3), values[:3]),
                               spla.spsolve(sp.bmat([[A, fixing[:3].T], [fixing[:3], None]], format="csc"),
                                            np.r_[b, values[:3]])[:n], atol=1e-10)


def test_an_integrator_rounds_again_as_a_new_one_would_without_factorizing_again(monkeypatch):
    # the knight's sharp-edge field: the batch rounding leaves cones off the grid, so a
    # greedy one follows on the same integrator, as the remesher's fallback does
    from core.linear_solvers import ConstrainedSolver

    mesh = load_mesh("decimated-knight.off")
    bundle = core.FaceTangentBundle(mesh)
    faces, directions = core.edge_constraints(mesh, core.sharp_edges(mesh, np.radians(40)))
    field = core.split_cones(core.principal_matching(core.power_field(bundle, 4, faces, directions).to_raw()))
    factorizations = []  # the solver of every factorization
    real = ConstrainedSolver._factor
    monkeypatch.setattr(ConstrainedSolver, "_factor", lambda self, *a: factorizations.append(self) or real(self, *a))
    options = dict(round_singularities=True, injective=True)
    scale = 1 / (4 * np.sqrt(mesh.face_areas.mean()))
    integrator = core.SeamlessIntegrator(field, scale, **options)
    batch = integrator.integrate("batch", reround=False)
    assert batch.unrounded_singularities > 0
    start = len(factorizations)
    again = integrator.integrate("greedy", reround=False)
    reused = sum(f is integrator.system.solver for f in factorizations[start:])
    other = core.SeamlessIntegrator(field, scale, **options)
    new = other.integrate("greedy", reround=False)
    assert reused == sum(f is other.system.solver for f in factorizations) - 1  # all but the first
    np.testing.assert_array_equal(again.functions, new.functions)
    np.testing.assert_array_equal(again.translations, new.translations)
    assert (again.solves, again.flipped) == (new.solves, new.flipped)


def test_a_solver_rewound_solves_as_a_new_one():
    from core.linear_solvers import ConstrainedSolver, regularizer

    rng = np.random.default_rng(3)
    B = sp.random(40, 40, density=0.1, random_state=rng) + sp.identity(40)
    A = (B @ B.T).tocsr()
    b = rng.normal(size=40)
    C = sp.csr_matrix((0, 40))
    order = rng.permutation(40)[:12]
    values = rng.integers(-3, 3, 12).astype(float)

    def solutions(solver):
        return [solver.solve(order[:k].tolist(), values[:k].tolist()) for k in range(len(order) + 1)]

    solver = ConstrainedSolver(A, C, b, np.zeros(0), regularizer(A), max_pending=3)
    solutions(solver)  # past three pending values it factorizes again
    solver.rewind()
    fresh = ConstrainedSolver(A, C, b, np.zeros(0), regularizer(A), max_pending=3)
    for x, y in zip(solutions(solver), solutions(fresh)):
        np.testing.assert_array_equal(x, y)


def test_a_singular_untangling_step_is_no_step_not_a_scipy_error():
    # the vase's boundary-aligned field at 2 mean edges: one untangling region's Newton
    # system factorizes exactly singular; SuperLU's RuntimeError escaped the core
    mesh = load_mesh("vase.off")
    bundle = core.FaceTangentBundle(mesh)
    exact = mesh.is_boundary_edge | core.sharp_edges(mesh, np.radians(40))
    field = core.power_field(bundle, 4, *core.edge_constraints(mesh, exact))
    edge = float(np.linalg.norm(mesh.V[mesh.EV[:, 1]] - mesh.V[mesh.EV[:, 0]], axis=1).mean())
    matched = core.split_cones(core.principal_matching(field.to_raw()), cancel_within=edge)
    result = core.seamless_integration(matched, scale=1 / (2 * edge), injective=True, boundary_isolines=True)
    assert seam_residuals(result, matched)[0] < 1e-9
    assert np.allclose(result.translations, np.rint(result.translations), atol=1e-9)


def test_without_the_singular_values_rounded_the_fallback_counts_them_off_the_grid(monkeypatch):
    # rounding the singular values is made to fail: the integration keeps integer jumps
    # only, and says how many singularities are off the grid
    field = core.principal_matching(load_field("bumpy.rawfield"))
    scale = 15 / field.bundle.mesh.bounding_box_diagonal
    real = core.SeamlessIntegrator.integrate

    def failing(self, *args, **kwargs):
        if self.round_singularities:
            raise core.FieldError("Rounding the singular values failed.")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(core.SeamlessIntegrator, "integrate", failing)
    found = core.robust_seamless_integration(field, scale, round_singularities=True)
    assert not found.round_singularities and found.integration.integral
    result = found.integration
    values = {int(p): result.functions[result.cut.to_original == p] for p in field.sing_local_cycles}
    off = sum(not np.allclose(v, np.rint(v), atol=1e-6) for v in values.values())
    assert found.off_grid == off > 0
