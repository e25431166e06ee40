"""core.FieldEditSession: after any sequence of edits the field is the one a fresh design
with the same constraints gives, and edits border the factorization instead of redoing it."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import core
from conftest import load_mesh, two_components


def _directions(k, seed):
    return np.exp(1j * np.random.default_rng(seed).uniform(0, 2 * np.pi, k))


def _fresh(bundle, constraints, hard=True):
    spaces = np.array(sorted(constraints), dtype=np.int64)
    directions = np.array([constraints[s] for s in spaces])
    return core.power_field(bundle, 4, spaces, directions, hard=hard).data


def _meshes():
    return {"bumpy": load_mesh("bumpy.off"), "vase (a boundary)": load_mesh("vase.off"),
            "bumpy and torus": two_components()[0]}


@pytest.mark.parametrize("name", ["bumpy", "vase (a boundary)", "bumpy and torus"])
def test_hard_edits_give_a_fresh_designs_field_with_one_factorization(name):
    bundle = core.FaceTangentBundle(_meshes()[name])
    rng = np.random.default_rng(1)
    n = bundle.n_spaces
    session = core.FieldEditSession(bundle, 4)
    constraints = {}
    # one constraint in every component first: later edits keep the components' roles
    first = [int(np.flatnonzero(bundle.space_component == c)[0]) for c in range(bundle.mesh.n_components)]
    for s, z in zip(first + list(rng.choice(n, 4, replace=False)), _directions(8, 2)):
        session.set(s, z)
        constraints[int(s)] = z
    assert np.allclose(session.field().data, _fresh(bundle, constraints), atol=1e-9)
    edits = [("set", int(s), z) for s, z in zip(rng.choice(n, 5, replace=False), _directions(5, 3))]
    spare = sorted(set(constraints) - set(first))
    edits += [("remove", spare[0], None), ("set", spare[1], 1j), ("move", spare[2], int(rng.integers(n)))]
    for action, s, value in edits:
        if action == "set":
            session.set(s, value)
            constraints[s] = value
        elif action == "remove":
            session.remove(s)
            del constraints[s]
        else:
            session.move(s, value)
            constraints[value] = constraints.pop(s)
        assert np.allclose(session.field().data, _fresh(bundle, constraints), atol=1e-9), action
    assert session.factorizations == 1


def test_soft_and_mixed_edits_match_a_direct_solve():
    mesh = load_mesh("bumpy.off")
    bundle = core.FaceTangentBundle(mesh)
    L = core.connection_laplacian(bundle, 4).tocsc()
    session = core.FieldEditSession(bundle, 4)
    soft = {12: (_directions(1, 4)[0], 2.0), 900: (1j, 0.5)}
    hard = {300: _directions(1, 5)[0]}
    for s, (z, w) in soft.items():
        session.set(s, z, hard=False, weight=w)
    assert np.allclose(session.field().data, core.power_field(
        bundle, 4, [12, 900], [soft[12][0], soft[900][0]], hard=False, weights=[2.0, 0.5]).data, atol=1e-9)

    def direct():
        """min y^H L y + sum w |y_s - t_s|^2 with the hard values fixed, by elimination."""
        n = bundle.n_spaces
        fixed = np.array(sorted(hard), dtype=np.int64)
        free = np.setdiff1d(np.arange(n), fixed)
        t_fixed = np.array([hard[s] ** 4 for s in fixed], dtype=complex)
        W = np.zeros(n)
        rhs = np.zeros(n, dtype=complex)
        for s, (z, w) in soft.items():
            W[s], rhs[s] = w, w * (z / abs(z)) ** 4
        A = (L + sp.diags(W)).tocsc()
        y = np.zeros(n, dtype=complex)
        y[fixed] = t_fixed
        y[free] = spla.spsolve(A[free][:, free], rhs[free] - A[free][:, fixed] @ t_fixed)
        return y

    def check():
        assert np.allclose(session.field().data, direct(), atol=1e-9)

    session.set(300, hard[300])  # a hard one besides
    check()
    soft[12] = (soft[12][0], 7.0)  # a weight changed
    session.set(12, soft[12][0], hard=False, weight=7.0)
    check()
    hard[900] = soft.pop(900)[0]  # soft made hard
    session.set(900, hard[900])
    check()
    soft[900] = (hard.pop(900), 0.5)  # and soft again
    session.set(900, soft[900][0], hard=False, weight=0.5)
    check()
    soft.pop(12)
    session.remove(12)
    check()
    assert session.factorizations == 1


def test_removing_a_base_constraint_and_adding_it_back_restores_the_field():
    bundle = core.FaceTangentBundle(load_mesh("bumpy.off"))
    session = core.FieldEditSession(bundle, 4)
    for s, z in zip([5, 600, 1500], _directions(3, 6)):
        session.set(s, z)
    before = session.field().data
    session.remove(600)  # a space the base fixes: an unknown again
    middle = session.field().data
    assert np.allclose(middle, _fresh(bundle, {5: _directions(3, 6)[0], 1500: _directions(3, 6)[2]}), atol=1e-9)
    session.set(600, _directions(3, 6)[1])
    assert np.allclose(session.field().data, before, atol=1e-12) and session.factorizations == 1


def test_the_base_is_factorized_again_only_when_it_must():
    bundle = core.FaceTangentBundle(two_components()[0])
    torus = np.flatnonzero(bundle.space_component == 1)
    session = core.FieldEditSession(bundle, 4)
    session.set(0, 1.0)
    optimal = core.power_field(bundle, 4).data
    field = session.field().data
    assert np.allclose(field[torus], optimal[torus], atol=1e-9)  # the unconstrained torus: its optimal field
    assert session.factorizations == 1
    session.set(int(torus[3]), 1j)  # the torus's first constraint: its component joins the system
    session.field()
    assert session.factorizations == 2
    rng = np.random.default_rng(7)
    for s in rng.choice(np.flatnonzero(bundle.space_component == 0), core.field_editing.MOST_BORDER, replace=False):
        session.set(int(s), 1.0)
    session.field()
    assert session.factorizations == 2  # a border of MOST_BORDER columns still
    session.set(int(torus[40]), 1.0)
    session.field()
    assert session.factorizations == 3  # past it: the base anew
    constraints = {s: np.exp(1j * np.angle(t) / 4) for s, t in zip(*session.constraints[:2])}
    assert np.allclose(session.field().data, _fresh(bundle, constraints), atol=1e-9)


def test_edits_are_refused_clearly():
    session = core.FieldEditSession(core.FaceTangentBundle(load_mesh("torus.obj")), 4)
    with pytest.raises(core.FieldError, match="not in 0"):
        session.set(10 ** 6, 1.0)
    with pytest.raises(core.FieldError, match="non-zero"):
        session.set(3, 0.0)
    with pytest.raises(core.FieldError, match="no constraint to remove"):
        session.remove(3)
    with pytest.raises(core.FieldError, match="weight must be positive"):
        session.set(3, 1.0, hard=False, weight=0.0)
    with pytest.raises(core.FieldError, match="complex number or a 3D vector"):
        session.set(3, "north")
    with pytest.raises(core.FieldError, match="by its number"):
        session.remove("face three")
    singular = core.SingularityEditSession(session.bundle, 4)
    with pytest.raises(core.FieldError, match="whole index numerator"):
        singular.set(5, "one")


def test_an_edit_costs_one_solve_at_most():
    bundle = core.FaceTangentBundle(load_mesh("bumpy.off"))
    session = core.FieldEditSession(bundle, 4)
    session.set(5, 1.0)
    session.field()
    solves = session.solves
    session.set(800, 1j)  # a new constraint: its border column
    session.field()
    assert session.solves == solves + 1
    session.set(800, np.exp(0.3j))  # its direction: the border system alone
    session.field()
    assert session.solves == solves + 1
    session.set(5, np.exp(1j * np.pi / 8))  # a base constraint's direction: the base rows' solution anew
    session.field()
    assert session.solves == solves + 2 and session.factorizations == 1


def test_moving_singularities_gives_exactly_the_indices_asked_without_refactorizing():
    mesh = load_mesh("bumpy.off")
    bundle = core.FaceTangentBundle(mesh)
    vertices = [10, 300, 700, 1100, 40, 500, 900, 1200]
    session = core.SingularityEditSession(bundle, 4, vertices, np.ones(8, dtype=int))
    session.field()
    made = session.factorizations
    rng = np.random.default_rng(3)
    for _ in range(4):
        at = int(rng.choice(session.singularities[0]))
        to = int(rng.choice(np.setdiff1d(np.arange(mesh.n_vertices), session.singularities[0])))
        session.move(at, to)
        result = session.field()
        # the field's own singularities, found independently by principal matching
        matched = core.principal_matching(result.field)
        found = dict(zip(matched.sing_local_cycles.tolist(), matched.sing_indices.tolist()))
        assert found == dict(zip(*(a.tolist() for a in session.singularities)))
        fresh = core.index_prescription(bundle, 4, *session.singularities)
        assert np.allclose(result.field.raw, fresh.field.raw, atol=1e-9)
    assert session.factorizations == made
    with pytest.raises(core.FieldError, match="no singularity to move"):
        session.move(2, 3)


def test_removing_a_base_constraint_costs_one_solve():
    bundle = core.FaceTangentBundle(load_mesh("bumpy.off"))
    session = core.FieldEditSession(bundle, 4)
    for s, z in zip([5, 600, 1500], _directions(3, 8)):
        session.set(s, z)
    session.field()
    solves = session.solves
    session.remove(600)  # base-fixed: its Laplacian column borders the base
    field = session.field().data
    assert session.solves == solves + 1
    assert np.allclose(field, _fresh(bundle, {5: _directions(3, 8)[0], 1500: _directions(3, 8)[2]}), atol=1e-9)
