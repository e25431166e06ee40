import numpy as np
import pytest

import core
from conftest import data, load_mesh, two_components


@pytest.mark.parametrize("Bundle", [core.FaceTangentBundle, core.VertexTangentBundle])
def test_prescribed_singularities_are_recovered_on_bumpy(Bundle):
    mesh = load_mesh("bumpy.off")
    tb = Bundle(mesh)
    if Bundle is core.FaceTangentBundle:
        _, elements, indices = core.read_singularities(data("bumpy.sings"))
    else:  # a face cycle has three adjacencies: only +-1 stays below pi/N per adjacency
        _, vertices, indices = core.read_singularities(data("bumpy.sings"))
        indptr, faces = mesh.vertex_faces()
        elements = faces[indptr[vertices]]
    result = core.index_prescription(tb, 4, elements, indices)
    assert result.error < 1e-9
    matched = core.principal_matching(result.field)
    order = np.argsort(elements)
    assert np.array_equal(matched.sing_local_cycles, elements[order])
    assert np.array_equal(matched.sing_indices, indices[order])
    np.testing.assert_allclose(np.abs(result.field.raw), 1)


def test_generator_indices_on_the_torus():
    tb = core.FaceTangentBundle(load_mesh("torus.obj"))
    for generators in ([0, 0], [4, -4], [1, 2]):
        result = core.index_prescription(tb, 4, [10, 300], [1, -1], generator_indices=generators)
        matched = core.principal_matching(result.field)
        assert list(matched.sing_local_cycles) == [10, 300] and list(matched.sing_indices) == [1, -1]
        assert list(matched.generator_indices) == generators
        assert result.error < 1e-9
    # left free, generators get the nearest integer indices
    free = core.index_prescription(tb, 4, [], [])
    assert core.principal_matching(free.field).sing_indices.size == 0


def test_boundary_mesh():
    mesh = load_mesh("vase.off")
    tb = core.FaceTangentBundle(mesh)
    inner = np.flatnonzero(~mesh.is_boundary_vertex)
    result = core.index_prescription(tb, 4, inner[[5, 400, 900]], [1, 1, -1])
    matched = core.principal_matching(result.field)
    assert list(matched.sing_local_cycles) == sorted(inner[[5, 400, 900]])
    assert matched.sing_indices.sum() + matched.boundary_indices.sum() == 4 * mesh.euler_characteristic
    assert list(matched.boundary_indices) == list(result.cycle_indices[tb.boundary_cycle_rows])
    # a prescribed boundary index is held too
    held = core.index_prescription(tb, 4, inner[[5]], [2], boundary_indices=[2])
    assert list(core.principal_matching(held.field).boundary_indices) == [2]
    with pytest.raises(core.FieldError, match="boundary"):
        core.index_prescription(tb, 4, [np.flatnonzero(mesh.is_boundary_vertex)[0]], [1])
    # two boundary loops, both free
    station = load_mesh("train-station.off")
    tb2 = core.FaceTangentBundle(station)
    res = core.index_prescription(tb2, 5, [], [])
    m2 = core.principal_matching(res.field)
    assert m2.sing_indices.sum() + m2.boundary_indices.sum() == 0


def test_poincare_hopf_violation_is_a_clear_error():
    tb = core.FaceTangentBundle(load_mesh("bumpy.off"))
    with pytest.raises(core.FieldError, match="Poincare-Hopf"):
        core.index_prescription(tb, 4, [0, 3], [1, 1])
    with pytest.raises(core.FieldError, match="twice"):
        core.index_prescription(tb, 4, [0, 0], [4, 4])


def test_solver_keeps_its_factorization():
    mesh = load_mesh("spherers.obj")
    tb = core.FaceTangentBundle(mesh)
    solver = core.IndexPrescriptionSolver(tb, 4)
    ends = [np.argmax(mesh.V[:, 0]), np.argmin(mesh.V[:, 0]), np.argmax(mesh.V[:, 1]), np.argmin(mesh.V[:, 1]),
            np.argmax(mesh.V[:, 2]), np.argmin(mesh.V[:, 2])]
    for elements in (ends[:4], ends[2:], ends[:2] + ends[4:]):
        k = core.singularity_cycle_indices(tb, 4, elements, [2, 2, 2, 2])
        result = solver.solve(k)
        assert list(core.principal_matching(result.field).sing_local_cycles) == sorted(elements)
    assert len(solver._cache) == 1


def test_two_components():
    mesh, _ = two_components()
    tb = core.FaceTangentBundle(mesh)
    n0 = len(load_mesh("bumpy.off").V)
    _, elements, indices = core.read_singularities(data("bumpy.sings"))
    result = core.index_prescription(tb, 4, np.r_[elements, n0 + 10, n0 + 300], np.r_[indices, 1, -1])
    matched = core.principal_matching(result.field)
    assert list(matched.sing_local_cycles) == list(elements) + [n0 + 10, n0 + 300]
    with pytest.raises(core.FieldError, match="component 1"):
        core.index_prescription(tb, 4, np.r_[elements, n0 + 10], np.r_[indices, 1])
