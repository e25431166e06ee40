"""The constrained solver the rounding uses (core.linear_solvers.ConstrainedSolver): solves
with more and more fixed values, and some released again, against a direct solve of the
system with the fixed values eliminated."""

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import core.linear_solvers as linear_solvers
from conftest import load_mesh
from core.linear_solvers import ConstrainedSolver


def graph_laplacian_system(name):
    """(A SPD sparse, b): the vertex graph Laplacian of a shared mesh plus a small mass."""
    mesh = load_mesh(name)
    n = mesh.n_vertices
    W = sp.coo_matrix((np.ones(2 * mesh.n_edges), (np.r_[mesh.EV[:, 0], mesh.EV[:, 1]],
                                                   np.r_[mesh.EV[:, 1], mesh.EV[:, 0]])), shape=(n, n)).tocsr()
    A = (sp.diags(np.asarray(W.sum(axis=1)).ravel() + 1e-3) - W).tocsr()
    return A, np.random.default_rng(3).normal(size=n)


def eliminated(A, b, cols, vals):
    """The minimiser of x^T A x / 2 - b^T x with x[cols] = vals, by eliminating them."""
    x = np.zeros(A.shape[0])
    x[cols] = vals
    free = np.setdiff1d(np.arange(A.shape[0]), cols)
    x[free] = spla.spsolve(A[free][:, free].tocsc(), b[free] - A[free][:, cols] @ np.asarray(vals))
    return x


def test_growing_and_shrinking_fixed_sets_match_a_direct_solve_and_extend_the_schur_factor(monkeypatch):
    A, b = graph_laplacian_system("bumpy.off")
    n = A.shape[0]
    factorized = []  # rows of the Schur system's Cholesky factor computed, per call
    original = linear_solvers.cholesky

    def counted(S, **kwargs):
        factorized.append(S.shape[0])
        return original(S, **kwargs)

    monkeypatch.setattr(linear_solvers, "cholesky", counted)
    solver = ConstrainedSolver(A, sp.csr_matrix((0, n)), b, np.zeros(0), 1e-12)
    factorizations = []
    factor = solver._factor
    monkeypatch.setattr(solver, "_factor", lambda *a: (factorizations.append(1), factor(*a)))
    np.testing.assert_allclose(solver.solve(), spla.spsolve(A.tocsc(), b), atol=1e-9, rtol=0)
    order = np.random.default_rng(5).permutation(n)
    values = np.random.default_rng(6).integers(-3, 4, n).astype(float)
    cols, block = [], linear_solvers._SCHUR_BLOCK
    for batch in [7, 13, 40, 2, 90]:  # the rounding fixes more and more
        kept = len(cols) - len(cols) % block  # the complete blocks of the factor so far
        cols += order[len(cols):len(cols) + batch].tolist()
        factorized.clear()
        x = solver.solve(cols, values[cols])
        np.testing.assert_allclose(x, eliminated(A, b, cols, values[cols]), atol=1e-9, rtol=0)
        assert sum(factorized) == len(cols) - kept  # only the rows after the kept blocks
    assert len(factorizations) == 1  # the first solve's, without fixed values
    # the same pending values give the same solution however they were reached
    fresh = ConstrainedSolver(A, sp.csr_matrix((0, n)), b, np.zeros(0), 1e-12)
    fresh.solve()
    np.testing.assert_allclose(fresh.solve(cols, values[cols]), x, atol=1e-12, rtol=0)
    # a release (some fixed values dropped from the middle) refactors the small Schur system only
    cols = cols[:20] + cols[60:]
    factorized.clear()
    x = solver.solve(cols, values[cols])
    np.testing.assert_allclose(x, eliminated(A, b, cols, values[cols]), atol=1e-9, rtol=0)
    assert len(factorizations) == 1 and sum(factorized) == len(cols)


def test_redundant_fixed_values_fall_back_on_an_lu_of_the_schur_system():
    # the same variable fixed twice at the same value: S is singular, Cholesky fails
    A, b = graph_laplacian_system("torus.obj")
    n = A.shape[0]
    solver = ConstrainedSolver(A, sp.csr_matrix((0, n)), b, np.zeros(0), 1e-12, fixing=sp.vstack(
        [sp.identity(n, format="csr"), sp.csr_matrix(([1.0], ([0], [5])), shape=(1, n))], format="csr"))
    solver.solve()
    x = solver.solve([5, 9, n], [1.0, -2.0, 1.0])
    np.testing.assert_allclose(x, eliminated(A, b, [5, 9], [1.0, -2.0]), atol=1e-8, rtol=0)


def test_forward_columns_reach_the_rows_l_reaches_through_its_elimination_tree():
    from core.linear_solvers import _ForwardColumns, _splu

    A, _ = graph_laplacian_system("vase.off")
    n = A.shape[0]
    lu = _splu(A.tocsc())
    forward = _ForwardColumns(lu)
    assert forward._tree is not None  # every entry of L on its column's path to the root
    tree, rng = forward._tree, np.random.default_rng(2)
    L = lu.L.tocsc()
    for count in (1, 5, 60):
        starts = rng.choice(n, count, replace=False)
        by_tree = forward._reach(starts)
        forward._tree = None
        walked = forward._reach(starts)
        forward._tree = tree
        np.testing.assert_array_equal(by_tree, walked)
        # and the columns solved on them are L^-1 P B, by a dense solve
        B = sp.csc_matrix((np.ones(count), (starts, np.arange(count))), shape=(n, count))
        P = sp.csr_matrix((np.ones(n), (lu.perm_r, np.arange(n))), shape=(n, n))  # (P B)[perm_r[i]] = B[i]
        dense = np.linalg.solve(L.toarray(), (P @ B).toarray())
        np.testing.assert_allclose(forward.solve(B).toarray(), dense, atol=1e-10)


def test_past_a_thousand_fixed_values_a_factorization_of_a_alone_is_kept():
    """The rounding of a crowded field fixes thousands of values: with A factorized alone
    they all enter through the Schur system (a constrained factorization past 1,000 of
    them cost more than it saved); the solutions stay those of a direct solve."""
    A, b = graph_laplacian_system("train-station.off")
    n = A.shape[0]
    solver = ConstrainedSolver(A, sp.csr_matrix((0, n)), b, np.zeros(0), 1e-12)
    solver.solve()
    order = np.random.default_rng(7).permutation(n)
    values = np.random.default_rng(8).integers(-3, 4, n).astype(float)
    for count in (400, 800, 1200, 1500):
        cols = order[:count].tolist()
        x = solver.solve(cols, values[cols])
    assert solver._base == []  # still the first factorization, of A alone
    np.testing.assert_allclose(x, eliminated(A, b, cols, values[cols]), atol=1e-8, rtol=0)


def test_a_looser_tolerance_spares_refinement_and_stays_within_it():
    """Trial solves of the rounding ask for 1e-11: on a system the first Schur solution
    leaves at about 1e-12 they skip the refinement step the default 1e-13 takes, and stay
    within 1e-11 of the exact solution (relative to its size)."""
    A, b = graph_laplacian_system("bumpy.off")
    n = A.shape[0]
    cols = np.random.default_rng(7).permutation(n)[:300].tolist()
    vals = np.random.default_rng(8).integers(-5, 6, 300).astype(float)
    exact = eliminated(A, b, cols, vals)
    found = {}
    for tolerance in (1e-13, 1e-11):
        solver = ConstrainedSolver(A, sp.csr_matrix((0, n)), b, np.zeros(0), 1e-12)
        solver.solve()
        lu = solver._lu
        calls = []

        class Counting:
            def solve(self, r):
                calls.append(1)
                return lu.solve(r)

        solver._lu = Counting()
        x = solver.solve(cols, vals, tolerance)
        found[tolerance] = len(calls)
        assert np.abs(x - exact).max() <= 1e-11 * np.abs(exact).max()
        assert np.abs(x[cols] - vals).max() <= 1e-11 * np.abs(vals).max()
    assert found[1e-11] < found[1e-13]
