import numpy as np
import pytest

import core
from core.tangent_bundle import FaceTangentBundle
from conftest import load_mesh


def _smooth_field(name):
    bundle = FaceTangentBundle(load_mesh(name))
    return core.principal_matching(core.power_field(bundle, 4).to_raw())


def test_cones_above_a_quarter_are_split_into_their_neighbours():
    # the decimated knight concentrates its curvature on a few vertices: its smoothest
    # 4-field has +2/4 cones and a +3/4 one, which no quad mesh can hold
    field = _smooth_field("decimated-knight.off")
    bundle, mesh = field.bundle, field.bundle.mesh
    before = field.cycle_indices[: bundle.n_local_cycles]
    assert before.max() >= 3
    split = core.split_cones(field)
    after = split.cycle_indices[: bundle.n_local_cycles]
    assert after.max() <= 1
    # Poincare-Hopf, and the generator and boundary indices, are kept
    assert after.sum() == 4 * mesh.euler_characteristic
    np.testing.assert_array_equal(split.cycle_indices[bundle.n_local_cycles:],
                                  field.cycle_indices[bundle.n_local_cycles:])
    # indices moved only from a high cone to its neighbours
    changed = bundle.local_cycle_elements[np.flatnonzero(after != before)]
    high = bundle.local_cycle_elements[np.flatnonzero(before > 1)]
    EV = mesh.EV
    near_high = np.isin(EV, high).any(axis=1)
    neighbours = np.union1d(high, EV[near_high].ravel())
    assert np.all(np.isin(changed, neighbours))
    # away from the moved cones the field barely turns
    edge = np.linalg.norm(mesh.V[EV[:, 0]] - mesh.V[EV[:, 1]], axis=1).mean()
    far = np.linalg.norm(bundle.sources[:, None] - mesh.V[changed][None], axis=2).min(axis=1)
    away = far > 2 * edge
    assert away.sum() > 0.2 * bundle.n_spaces
    turn = np.abs(np.angle(split.raw[:, 0] ** 4 / field.raw[:, 0] ** 4)) / 4
    assert np.median(turn[away]) < 0.03 and np.median(turn[away]) < 0.25 * np.median(turn[~away])


def test_a_prepared_index_prescription_splits_the_same():
    field = _smooth_field("decimated-knight.off")
    prepared = core.IndexPrescriptionSolver(field.bundle, 4).prepare_rotations()
    np.testing.assert_array_equal(core.split_cones(field, prescription=prepared).raw, core.split_cones(field).raw)
    other = core.IndexPrescriptionSolver(FaceTangentBundle(load_mesh("decimated-knight.off")), 4)
    with pytest.raises(core.FieldError, match="another bundle"):
        core.split_cones(field, prescription=other)


def test_a_field_without_high_cones_is_returned_as_it_is():
    field = _smooth_field("bumpy.off")
    assert field.sing_indices.max() <= 1
    assert core.split_cones(field) is field


def test_splitting_needs_a_matched_field():
    bundle = FaceTangentBundle(load_mesh("bumpy.off"))
    with pytest.raises(core.FieldError):
        core.split_cones(core.power_field(bundle, 4).to_raw())


def test_close_opposite_cones_cancel():
    field = _smooth_field("decimated-knight.off")
    mesh = field.bundle.mesh
    reach = 0.05 * mesh.bounding_box_diagonal

    def close_opposite_pairs(f):
        v, k = f.sing_local_cycles, f.sing_indices
        d = np.linalg.norm(mesh.V[v][:, None] - mesh.V[v][None], axis=2)
        return int(np.sum((d < reach) & (k[:, None] * k[None, :] < 0)) // 2)

    assert close_opposite_pairs(field) > 0
    simpler = core.split_cones(field, cancel_within=reach)
    assert close_opposite_pairs(simpler) == 0
    assert len(simpler.sing_local_cycles) < len(field.sing_local_cycles)
    assert simpler.sing_indices.sum() == 4 * mesh.euler_characteristic
    assert simpler.sing_indices.max() <= 1


def test_cones_split_the_same_way_whatever_the_numbering():
    # Where two cones could take the same neighbour, or two neighbours tie in index and
    # angle defect, the vertices' positions decide, not their numbers. The knight's field
    # as the remesher designs it at 3,000 faces, split as it splits it.
    from core.field_design import remesh_fields

    mesh = load_mesh("decimated-knight.off")
    rng = np.random.default_rng(0)
    F = mesh.F[rng.permutation(mesh.n_faces)]
    F = np.take_along_axis(F, (np.arange(3) + rng.integers(0, 3, len(F))[:, None]) % 3, axis=1)
    relabel = rng.permutation(len(mesh.V))
    other = core.TriMesh(mesh.V[relabel], np.argsort(relabel)[F])
    spacing = np.sqrt(mesh.face_areas.sum() / 3000)
    cones = []
    for m, original in ((mesh, np.arange(len(mesh.V))), (other, relabel)):
        bundle = FaceTangentBundle(m)
        none = np.zeros(m.n_edges, dtype=bool)
        design = remesh_fields(bundle, spacing, none, core.sharp_edges(m, np.radians(40)))[0]
        split = core.split_cones(core.principal_matching(design.to_raw()), cancel_within=core.RemeshTuning().cancel_within * spacing)
        cones.append(sorted(zip(original[split.sing_local_cycles].tolist(), split.sing_indices.tolist())))
    assert cones[0] == cones[1]
