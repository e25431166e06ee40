"""core.surface_problems: a mesher's output is checked part by part against its input,
and the meshers carry the result."""

import re

import numpy as np
import pytest

import core
from conftest import load_mesh, two_components


def _problems(output_faces, V=None):
    mesh, _ = two_components()
    return core.surface_problems(mesh, mesh.V if V is None else V, list(output_faces))


def test_the_input_itself_is_a_valid_surface_of_its_shape():
    mesh, _ = two_components()
    assert core.surface_problems(mesh, mesh.V, list(mesh.F)) == []


@pytest.mark.parametrize("change, words", [
    ("drop the torus", r"part 1 of the input \(\d+ triangles\) is missing"),
    ("punch a hole in the torus", r"part 1 .*: Euler characteristic -1 where the input has 0"),
    ("punch a hole in the torus", r"part 1 .*: 1 boundary loop where the input has no boundary loops"),
    ("torus twice", r"part 1 .*: 2 separate parts where the input has one"),
    ("a vertex far off", r"1 vertex lies up to \d+% of the input's size off its surface"),
    ("a face turned", r"oriented oppositely"),
    ("a fin", r"not a manifold surface"),
])
def test_every_way_of_failing_is_said(change, words):
    mesh, _ = two_components()
    V, F = mesh.V.copy(), mesh.F.copy()
    torus = mesh.face_component == 1
    if change == "drop the torus":
        F = F[~torus]
    elif change == "punch a hole in the torus":
        F = np.delete(F, np.flatnonzero(torus)[10], axis=0)
    elif change == "torus twice":
        used = np.unique(F[torus])
        copy = np.full(len(V), -1)
        copy[used] = len(V) + np.arange(len(used))
        V = np.r_[V, V[used] + 1e-3 * mesh.bounding_box_diagonal]
        F = np.r_[F, copy[F[torus]]]
    elif change == "a vertex far off":
        V[F[0, 0]] += [0, 0, 0.2 * mesh.bounding_box_diagonal]
    elif change == "a face turned":
        F[5] = F[5, ::-1]
    else:
        V = np.r_[V, [V[F[0, 0]] + 1.0]]
        F = np.r_[F, [[F[0, 0], F[0, 1], len(V) - 1]]]
    problems = core.surface_problems(mesh, V, list(F))
    assert any(re.search(words, p) for p in problems), problems


def test_isoline_meshes_carry_their_validity():
    # a genus-0 bumpy and the torus, integrated and meshed: closed, one part each
    for name, spacing in (("bumpy.off", 0.25), ("torus.obj", 0.5)):
        mesh = load_mesh(name)
        bundle = core.FaceTangentBundle(mesh)
        field = core.split_cones(core.principal_matching(core.power_field(bundle, 4).to_raw()))
        uv = core.seamless_integration(field, scale=spacing / np.sqrt(mesh.face_areas.mean()),
                                       round_singularities=True)
        polygons = core.mesh_isolines(uv, mesh)
        out = core.TriMesh(polygons.V, core.PolygonMesh(polygons.V, polygons.faces).F)
        assert out.n_components == 1 and out.euler_characteristic == mesh.euler_characteristic
        assert polygons.n_open_regions == 0
        assert polygons.valid and polygons.problems == []


def test_an_isoline_mesh_with_a_part_too_small_for_the_grid_says_so():
    mesh, _ = two_components()
    small = mesh.V.copy()
    torus = mesh.vertex_component == 1
    small[torus] = small[torus] * 0.02  # far below one grid cell
    mesh = core.TriMesh(small, mesh.F)
    field = core.split_cones(core.principal_matching(core.power_field(core.FaceTangentBundle(mesh), 4).to_raw()))
    uv = core.seamless_integration(field, scale=0.25 / np.sqrt(mesh.face_areas[mesh.face_component == 0].mean()),
                                   round_singularities=True)
    polygons = core.mesh_isolines(uv, mesh)
    assert not polygons.valid
    assert any("part 1" in p for p in polygons.problems), polygons.problems
