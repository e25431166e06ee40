import numpy as np

import core
from conftest import load_mesh
from test_polygon_groups import quad_torus


def test_torus_directions_and_curvatures_match_the_analytic_ones():
    R, r = 1.0, 0.35
    pm = quad_torus(96, 48, R, r)
    mesh = core.TriMesh(pm.V, pm.F)
    tb = core.FaceTangentBundle(mesh)
    pc = core.principal_curvature(tb)
    c = mesh.barycenters
    # around the tube the curvature is 1/r, along the ring cos(theta) / (R + r cos(theta))
    ring = np.stack([-c[:, 1], c[:, 0], np.zeros(len(c))], 1)
    ring /= np.linalg.norm(ring, axis=1, keepdims=True)
    tube = np.cross(mesh.face_normals, ring)
    d_max = tb.to_extrinsic(np.arange(tb.n_spaces), pc.d_max)
    alignment = np.abs(np.einsum("ij,ij->i", d_max, tube))
    assert np.median(alignment) > 0.99
    np.testing.assert_allclose(np.median(np.abs(pc.k_max)), 1 / r, rtol=0.05)
    rho = np.hypot(c[:, 0], c[:, 1])
    cos_theta = (rho - R) / r
    expected_min = cos_theta / (R + r * cos_theta)
    assert np.median(np.abs(np.abs(pc.k_min) - np.abs(expected_min))) < 0.1
    assert np.all((pc.confidence >= 0) & (pc.confidence <= 1))


def test_sphere_is_umbilic():
    mesh = load_mesh("spherers.obj")
    pc = core.principal_curvature(core.FaceTangentBundle(mesh))
    radius = np.linalg.norm(mesh.V - mesh.V.mean(0), axis=1).mean()
    np.testing.assert_allclose(np.median(np.abs(pc.k_max)), 1 / radius, rtol=0.1)
    assert np.median(pc.confidence) < 0.15


def test_curvature_aligned_power_field_follows_the_tube():
    pm = quad_torus(64, 24, 1.0, 0.35)
    mesh = core.TriMesh(pm.V, pm.F)
    tb = core.FaceTangentBundle(mesh)
    pc = core.principal_curvature(tb)
    faces = np.arange(tb.n_spaces)
    field = core.power_field(tb, 4, faces, pc.d_max, hard=False, weights=pc.confidence + 1e-3)
    raw = field.raw / np.abs(field.raw)
    best = np.max(np.abs((raw * np.conj(pc.d_max)[:, None]).real), axis=1)
    assert np.median(best) > 0.99
    assert core.principal_matching(field).sing_indices.size == 0
