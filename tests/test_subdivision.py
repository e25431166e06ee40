"""Subdivision of integrable fields: the refined field stays curl-free with the same
singularities, and integrating it again reproduces the refined functions."""

import numpy as np
import pytest

import core
from conftest import load_field, load_mesh


def test_loop_matrix_reproduces_affine_functions_and_keeps_corners():
    mesh = load_mesh("vase.off")  # has a boundary
    S = core.loop_matrix(mesh)
    np.testing.assert_allclose(S.sum(axis=1), 1.0, atol=1e-14)
    corners = np.zeros(len(mesh.V), dtype=bool)
    corners[mesh.boundary_loops[0][:3]] = True
    S = core.loop_matrix(mesh, corners=corners)
    x = np.random.default_rng(0).normal(size=len(mesh.V))
    np.testing.assert_array_equal((S @ x)[: len(mesh.V)][corners], x[corners])
    # linear refinement keeps the surface: new vertices are edge midpoints
    lin = core.loop_matrix(mesh, smooth=False) @ mesh.V
    np.testing.assert_allclose(lin[len(mesh.V):], mesh.V[mesh.EV].mean(axis=1))


@pytest.mark.parametrize("name", ["bumpy.rawfield", "vase-4.rawfield", "vase-7.rawfield", "torus.rawfield"])
@pytest.mark.parametrize("levels", [1, 2])
def test_subdivided_field_is_curl_free_with_the_same_singularities(name, levels):
    field = core.principal_matching(load_field(name))
    mesh = field.bundle.mesh
    scale = 10 / mesh.bounding_box_diagonal
    result = core.subdivide_field(field, levels=levels, scale=scale)
    assert result.mesh.n_faces == mesh.n_faces * 4 ** levels
    fine = result.field
    size = np.abs(fine.raw).mean()
    assert np.abs(core.curl(fine)).max() < 1e-10 * size
    assert fine.sing_indices.sum() + fine.boundary_indices.sum() == field.N * mesh.euler_characteristic
    uv = result.coarse.functions[:, :2][result.coarse.cut.F]
    e1, e2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    folds = np.count_nonzero(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0)
    if folds == 0:
        # the coarse singularities, on the same vertex ids (where the coarse integration
        # folds, the gradients there turn over and the indices around them can change)
        assert sorted(zip(fine.sing_local_cycles, fine.sing_indices)) == \
            sorted(zip(field.sing_local_cycles, field.sing_indices))
    else:
        assert name == "torus.rawfield"


def test_integrating_the_fine_field_gives_back_the_refined_functions():
    field = core.principal_matching(load_field("bumpy.rawfield"))
    scale = 10 / field.bundle.mesh.bounding_box_diagonal
    result = core.subdivide_field(field, levels=1, scale=scale)
    again = core.seamless_integration(result.field, scale=1.0, integral=False, lengths=True)
    G = core.FaceTangentBundle(core.TriMesh(again.cut.V, again.cut.F)).gradient_matrix()
    g = G @ again.functions
    raw = (g[0::2] + 1j * g[1::2]) @ again.reduction.T
    # the same gradients up to the rescaling to unit mean length that lengths=True applies
    mean = np.sqrt(np.sum(result.mesh.face_areas[:, None] * np.abs(result.field.raw) ** 2)
                   / (4 * result.mesh.face_areas.sum()))
    combed, _ = core.combing(result.field)
    np.testing.assert_allclose(raw, combed.raw / mean, atol=1e-8)


def test_smooth_geometry_refines_the_shape_and_linear_keeps_it():
    field = core.principal_matching(load_field("vase-4.rawfield"))
    smooth = core.subdivide_field(field, levels=1, smooth=True)
    linear = core.subdivide_field(field, levels=1, smooth=False)
    nV = len(field.bundle.mesh.V)
    np.testing.assert_allclose(linear.mesh.V[:nV], field.bundle.mesh.V)
    assert np.abs(smooth.mesh.V[:nV] - field.bundle.mesh.V).max() > 0
    with pytest.raises(core.FieldError, match="at least once"):
        core.subdivide_field(field, levels=0)
