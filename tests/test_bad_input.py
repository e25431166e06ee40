"""Bad and awkward input: every case ends in one of the core's own errors, with a message
that names the problem, never a numpy or scipy exception."""

import numpy as np
import pytest

import core
from conftest import tetrahedron

SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])


def _tetrahedron_mesh():
    return core.TriMesh(*tetrahedron())


CASES = {
    "string coordinates": (lambda: core.TriMesh([["a", "b", "c"]] * 3, [[0, 1, 2]]), core.MeshError, "numbers"),
    "faces without vertices": (lambda: core.TriMesh(np.zeros((0, 3)), [[0, 1, 2]]), core.MeshError,
                               "no vertex positions"),
    "coordinates too large": (lambda: core.TriMesh(np.array([[0, 0, 0], [1e160, 0, 0], [0, 1e160, 0]]), [[0, 1, 2]]),
                              core.MeshError, "scale the mesh down"),
    "a target that is not a number": (lambda: core.quad_remesh(_tetrahedron_mesh(), float("nan")),
                                      core.SettingsError, "at least 4 faces"),
    "a target that is text": (lambda: core.quad_remesh(_tetrahedron_mesh(), "many"), core.SettingsError,
                              "must be a number"),
    "two triangles to remesh": (lambda: core.quad_remesh(core.TriMesh(SQUARE, [[0, 1, 2], [0, 2, 3]]), 10),
                                core.SingularSystemError, "too small"),
    "an unknown rounding": (lambda: core.SeamlessIntegrator(core.principal_matching(core.power_field(
        core.FaceTangentBundle(_tetrahedron_mesh()), 4).to_raw())).integrate("fastest"), core.SettingsError,
        "'batch' or 'greedy'"),
    "an unknown design method": (lambda: core.design_field(core.FaceTangentBundle(_tetrahedron_mesh()), "magic"),
                                 core.SettingsError, "Unknown design method"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_gets_a_clear_error_of_the_core(case):
    make, error, words = CASES[case]
    with pytest.raises(error, match=words):
        make()
