import numpy as np
import pytest

from core.elimination import eliminate
from core.seam_lattice import SeamLattice, _integer_kernel

from conftest import load_field


def test_a_fixed_value_leaves_only_the_values_of_the_right_parity():
    # z = (y0 + y1, y0 - y1): the integer points with z0 + z1 even, as around a +1/4 cone
    lattice = SeamLattice([10, 11], [[1, 1], [1, -1]])
    near, steps = lattice.nearest([10, 11], [2.6, 4.2])
    assert list(near) == [3.0, 4.0] and list(steps) == [1, 1]
    lattice.fix(10, 3)
    near, steps = lattice.nearest([11], [4.2])
    assert steps[0] == 2 and near[0] in (3.0, 5.0)
    lattice.fix(11, near[0])
    assert lattice.rank == 0
    assert lattice.nearest([10, 11], [0.0, 0.0])[1].tolist() == [0, 0]
    assert (lattice.offset[0] + lattice.offset[1]) % 2 == 0
    with pytest.raises(ValueError):
        SeamLattice([0, 1], [[1, 1], [1, -1]]).fix(0, 0.5)


def test_state_restores_an_undone_choice():
    lattice = SeamLattice([0, 1, 2], np.eye(3, dtype=np.int64))
    saved = lattice.state()
    lattice.fix(1, 7)
    assert lattice.rank == 2 and lattice.offset[1] == 7
    lattice.restore(saved)
    assert lattice.rank == 3 and not lattice.offset.any()


def test_integer_kernel():
    H = np.array([[2, 1, 0, 0], [0, 0, 2, 2]])
    W = _integer_kernel(H)
    assert W.shape == (4, 2)
    assert not (H @ W).any()
    # a basis of the integer kernel, not of a sublattice: (1, -2, 0, 0) and (0, 0, 1, -1)
    target = np.array([[1, -2, 0, 0], [0, 0, 1, -1]]).T
    coefficients = np.linalg.lstsq(W.astype(float), target.astype(float), rcond=None)[0]
    assert np.allclose(coefficients, np.rint(coefficients))
    assert abs(round(np.linalg.det(coefficients))) == 1


def test_elimination_pivots_on_unit_coefficients_only():
    # z0 = z1 + z2, and 2 z1 = 2 z3 (no unit coefficient: stays for the kernel)
    expressions, hard = eliminate([{0: 1, 1: -1, 2: -1}, {1: 2, 3: -2}], 4)
    assert list(expressions) == [0] and expressions[0] == {1: 1, 2: 1}
    assert hard == [{1: 2, 3: -2}]


def test_fixing_values_one_at_a_time_in_any_order_gives_the_same_lattice():
    # a random integer lattice of rank 6 over 10 variables, four of them fixed one at a
    # time in two orders: the spent columns are dropped along the way, and the values
    # every variable may still take are the same
    rng = np.random.default_rng(4)
    basis = rng.integers(-2, 3, size=(10, 6))
    point = basis @ rng.integers(-3, 4, size=6)  # a lattice point, so its values are admissible
    found = []
    for order in ([0, 1, 2, 3], [2, 0, 3, 1]):
        lattice = SeamLattice(np.arange(10), basis)
        for v in order:
            lattice.fix(v, int(point[v]))
        assert lattice.basis.shape[1] <= 2 * max(lattice.rank, 1)
        near, steps = lattice.nearest(np.arange(10), point + 0.4)
        found.append((lattice.rank, near.tolist(), steps.tolist()))
    assert found[0] == found[1]
    assert found[0][1][:4] == point[:4].tolist() and found[0][2][:4] == [0, 0, 0, 0]


def test_a_lattice_built_with_fixed_values_is_the_lattice_with_them_fixed():
    """Building the seam lattice with values fixed (in the one elimination) gives what fixing
    them one at a time does: the same admissible values and spacings of every variable.
    Bumpy's field with its cones on grid points; one variable in 25 fixed at a
    random point of the lattice."""
    import core
    from core.seamless import SeamlessIntegrator

    field = core.split_cones(core.principal_matching(load_field("bumpy.rawfield")))
    integrator = SeamlessIntegrator(field, 8.0, round_singularities=True)
    lattice = integrator._lattice_for(integrator.on_grid)
    rng = np.random.default_rng(3)
    point = lattice.offset + lattice.basis @ rng.integers(-3, 4, size=lattice.basis.shape[1])
    at = dict(zip(lattice.variables.tolist(), point.tolist()))
    chosen = rng.choice(lattice.variables, size=len(lattice.variables) // 25, replace=False).tolist()
    for v in chosen:
        if lattice.nearest([v], [at[v]])[1][0]:
            lattice.fix(v, at[v])
    built = integrator._lattice_for(integrator.on_grid, (chosen, [at[v] for v in chosen]))
    probe = rng.uniform(-20, 20, size=len(lattice.variables))
    near, steps = lattice.nearest(lattice.variables, probe)
    near_built, steps_built = built.nearest(lattice.variables, probe)
    assert steps_built.tolist() == steps.tolist() and near_built.tolist() == near.tolist()
    assert len(chosen) < np.count_nonzero(steps == 0) < len(steps)  # fixed, and determined by them
