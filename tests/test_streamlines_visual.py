import numpy as np
import pytest

import core
from conftest import load_field, load_mesh


@pytest.mark.parametrize("name", ["bumpy.rawfield", "vase-7.rawfield", "train-station-5.rawfield"])
@pytest.mark.parametrize("seeding", ["poisson", "uniform"])
def test_streamlines_follow_the_field(name, seeding):
    field = core.principal_matching(load_field(name))
    mesh = field.bundle.mesh
    lines = core.trace_streamlines(field, n_seeds=60, seeding=seeding)
    N = field.N
    assert lines.n_lines % N == 0 and np.all(np.bincount(lines.line_seed) == N)
    assert np.all(np.diff(lines.offsets) >= 1)
    # every point lies in (the closure of) its face
    P = mesh.V[mesh.F[lines.point_face]]
    n = mesh.face_normals[lines.point_face]
    for k in range(3):
        a, b = P[:, k], P[:, (k + 1) % 3]
        side = np.einsum("ij,ij->i", np.cross(b - a, lines.points - a), n)
        assert side.min() > -1e-9 * mesh.bounding_box_diagonal
    # every segment runs along the followed field vector
    seg = lines.points[1:] - lines.points[:-1]
    inside = np.ones(len(seg), dtype=bool)
    inside[lines.offsets[1:-1] - 1] = False
    inside &= np.linalg.norm(seg, axis=1) > 1e-12
    ext = field.extrinsic()[lines.point_face[:-1][inside], lines.point_direction[:-1][inside]]
    cos = np.einsum("ij,ij->i", seg[inside], ext) / np.linalg.norm(seg[inside], axis=1) / np.linalg.norm(ext, axis=1)
    assert cos.min() > 1 - 1e-9


def test_streamlines_stop_at_the_boundary():
    field = core.principal_matching(load_field("vase-4.rawfield"))
    mesh = field.bundle.mesh
    lines = core.trace_streamlines(field, n_seeds=40, separation=1e-9, max_steps=10_000)
    last_face = lines.point_face[lines.offsets[1:] - 1]
    # no separation and unbounded length: a line ends at the boundary or near a singularity
    sing = np.zeros(len(mesh.V), bool)
    sing[field.sing_local_cycles] = True
    near_sing = np.any(sing[mesh.F[last_face]], axis=1)
    on_boundary = np.any(mesh.is_boundary_edge[mesh.FE[last_face]], axis=1)
    # the rest stop where the field runs back along the edge they entered by: rare
    assert np.mean(near_sing | on_boundary) > 0.95
    assert on_boundary.sum() > 0.5 * lines.n_lines


def test_glyph_mesh_points_along_vectors():
    field = load_field("bumpy.rawfield")
    V, F, space, vec = core.glyph_mesh(field, length=0.1, kind="arrow")
    N = field.N
    assert len(F) == field.bundle.n_spaces * N * 3
    # the tip of every arrow sits at source + length * unit vector (+ lift)
    tips = V[F[2::3, 2]]
    s, k = space[2::3], vec[2::3]
    ext = field.extrinsic()[s, k]
    ext /= np.linalg.norm(ext, axis=1, keepdims=True)
    tb = field.bundle
    expected = tb.sources[s] + 0.1 * ext + 0.02 * 0.1 * tb.normals[s]
    np.testing.assert_allclose(tips, expected, atol=1e-12)
    sparse_spaces = core.glyph_spaces(tb, sparsity=10)
    assert 0.03 * tb.n_spaces < len(sparse_spaces) < 0.3 * tb.n_spaces
    seg, s2, v2 = core.line_segments(field, length=0.1, sparsity=10)
    assert seg.shape == (len(sparse_spaces) * N, 2, 3)


def test_colors():
    rgb = core.singularity_colors([-1, 1, -4, 4, 0], 4)
    np.testing.assert_allclose(rgb[:2], [[1, 0, 0], [0, 1, 0]])
    np.testing.assert_allclose(rgb[2], [1, 1, 0])  # strongly negative: yellow
    np.testing.assert_allclose(rgb[3], [0, 1, 1])  # strongly positive: cyan
    c = core.scalar_colors(np.linspace(-1, 1, 11), "coolwarm")
    assert c.shape == (11, 3) and np.all((c >= 0) & (c <= 1))
    np.testing.assert_allclose(c[5], [0.865] * 3)
    for cmap in core.colormap_names():
        assert core.scalar_colors(np.array([0.0, np.nan, 1.0]), cmap).shape == (3, 3)
    d = core.direction_colors(4)
    assert len({tuple(x) for x in d.round(3)}) == 4


def test_isoline_polylines_lie_on_levels_and_close_on_a_torus():
    mesh = load_mesh("torus.obj")
    lines = core.isoline_polylines(mesh.V, mesh.F, mesh.V[:, 2], spacing=0.1)
    assert len(lines) > 4
    for line in lines:
        level = line[:, 2] / 0.1
        assert np.abs(level - np.rint(level)).max() < 1e-6
        assert np.ptp(np.rint(level)) == 0  # one level per polyline
        assert np.allclose(line[0], line[-1])  # horizontal slices of a torus are closed
    # each level of z on the torus is one or two circles
    levels = np.unique(np.rint([line[0, 2] / 0.1 for line in lines]))
    assert len(lines) <= 2 * len(levels)


def test_isoline_polylines_of_a_parameterization_are_open_on_the_cut():
    field = load_field("vase-4.rawfield")
    result = core.seamless_integration(field, scale=8.0)
    lines = core.isoline_polylines(result.cut.V, result.cut.F, result.functions[:, 0])
    assert lines and all(len(line) >= 2 for line in lines)
    total = sum(len(line) - 1 for line in lines)
    # every triangle crossing a level contributes one segment
    f = result.functions[:, 0]
    f = np.where(np.abs(f - np.rint(f)) < 1e-9, f + 1e-9, f)[result.cut.F]  # levels miss vertices
    crossings = np.floor(f.max(axis=1)) - np.ceil(f.min(axis=1)) + 1
    assert total == int(np.maximum(crossings, 0).sum())
