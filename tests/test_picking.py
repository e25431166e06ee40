"""core.ray_hit: the first face along a ray, checked on a convex mesh where it is known."""

import numpy as np

import core
from conftest import load_mesh


def test_rays_from_outside_a_convex_mesh_meet_the_face_they_aim_at():
    mesh = load_mesh("spherers.obj")  # a sphere: convex, so a face is first along its own normal
    rng = np.random.default_rng(0)
    for f in rng.choice(mesh.n_faces, 40, replace=False):
        target = mesh.barycenters[f]
        face, point = core.ray_hit(mesh, target + 3 * mesh.face_normals[f], -mesh.face_normals[f])
        assert face == f and np.allclose(point, target)
        # from inside, outward, the same face is met last: first is the one straight ahead
        face, point = core.ray_hit(mesh, target - 0.5 * mesh.face_normals[f], mesh.face_normals[f])
        assert face == f and np.allclose(point, target)


def test_a_ray_that_misses_meets_nothing():
    mesh = load_mesh("spherers.obj")
    far = 10 * mesh.bounding_box_diagonal
    assert core.ray_hit(mesh, [far, far, far], [1.0, 0, 0]) == (-1, None)
    assert core.ray_hit(mesh, [far, 0, 0], [1.0, 0, 0]) == (-1, None)  # pointing away
