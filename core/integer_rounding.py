"""Rounding a seamless integration's variables to integers, and the constrained system it
solves after every choice.

:func:`round_to_integers` fixes variables stage by stage (the singular values and the
boundary's, then the translations), each choice taken from the values the seam lattice
still allows and checked by a solve of :class:`SeamSystem`, whose factorization is kept
across choices (the values fixed since enter through a Schur complement).
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from scipy.spatial import cKDTree

from .elimination import null_space_basis
from .errors import SingularSystemError
from .linear_solvers import ConstrainedSolver, regularizer

_REROUNDINGS = 8  # second roundings tried at most
# the residual a trial solve is refined to, relative to its terms (about 1e-10 in the
# values: ten times inside the guards' 1e-9); the rounded solution is refined to 1e-13
_TRIAL_TOLERANCE = 1e-11


@dataclass(frozen=True, eq=False)
class RoundingGuards:
    """Configurations that a rounding choice must not create (see :func:`round_to_integers`).

    Attributes
    ----------
    apart : ((k, n) int64, (k, n) int64), optional
        Pairs of variable blocks that must not take identical values.
    pinned : (t, 3, 2) int64, optional
        Variables (f0, f1) at the corners of faces whose image, once all are on the grid,
        must not collapse or turn over.
    sides : ((k,) int64, (k,) int64, (k,) float64), optional
        Variables a, b and a sign s: a - b must keep the sign s.
    """

    apart: tuple = None
    pinned: np.ndarray = None
    sides: tuple = None

    @cached_property
    def guarded(self):
        """(g,) int64 every variable a guard looks at."""
        watched = [*(self.apart if self.apart is not None else ()), *([] if self.pinned is None else [self.pinned]),
                   *(self.sides[:2] if self.sides is not None else ())]
        return np.unique(np.concatenate([np.ravel(w) for w in watched] + [np.zeros(0)]).astype(np.int64))

    def collisions(self, y, known=None):
        """(c,) bool guarded configurations that y ((n,) float64) makes collide; with
        ``known`` ((n,) bool), only those whose variables are all known."""
        apart, pinned, sides = self.apart, self.pinned, self.sides
        known = np.ones(len(y), dtype=bool) if known is None else known
        bad = [np.zeros(0, dtype=bool) if apart is None else
               np.all((np.abs(y[apart[0]] - y[apart[1]]) < 1e-9) & known[apart[0]] & known[apart[1]], axis=1)]
        if pinned is not None and len(pinned):
            u, v = y[pinned[..., 0]], y[pinned[..., 1]]
            area = (u[:, 1] - u[:, 0]) * (v[:, 2] - v[:, 0]) - (u[:, 2] - u[:, 0]) * (v[:, 1] - v[:, 0])
            on_grid = np.all((np.abs(y[pinned] - np.rint(y[pinned])) < 1e-9) & known[pinned], axis=(1, 2))
            bad.append(on_grid & (area < 1e-9))
        if sides is not None:
            bad.append(((y[sides[0]] - y[sides[1]]) * sides[2] < 1e-9) & known[sides[0]] & known[sides[1]])
        return np.concatenate(bad)


def round_to_integers(system, x, stages, rounding, apart=None, lattice=None, relax=None, pinned=None, sides=None,
                       first=(), foresee_collisions=True, progress=None):
    """Fix variables to integers, stage by stage, re-solving after every choice.

    stages : list of (k,) int64 candidate variable ids. Candidates nearest an admissible
    integer go first (one per solve for "greedy", a quarter of the open ones for "batch").
    lattice : SeamLattice, optional
        The integer solutions of the seam conditions: every choice is taken from the
        values a variable may still take (so it can always be completed), and fixing it
        updates the lattice. Without it (non-integral reductions) a choice that
        contradicts earlier ones is undone and retried one by one, then with the other
        neighbouring integer; in the last stage (the translations, which must all become
        integers) a batch stage that still meets a contradiction is redone greedily.
        A candidate that cannot be fixed in an earlier stage is left fractional (a
        singularity off the grid).
    apart : ((k, n) int64, (k, n) int64), optional
        Pairs of variable blocks (the functions at two nearby singular vertices) that
        must not take identical values: a choice making them equal counts as a
        contradiction (two singularities on one grid point collapse the quads between),
        except in the last stage with a lattice when neither neighbouring integer of a
        translation avoids it (the translations must all become integers).
    pinned : (t, 3, 2) int64, optional
        Variables (f0, f1) at the corners of the faces whose corners are all singular
        vertices: once they are all on the grid the face's image is fixed, so a choice
        that leaves it collapsed or turned over counts as a contradiction too.
    sides : ((k,) int64, (k,) int64, (k,) float64), optional
        Variables a, b and a sign s: a - b must keep the sign s (a singular value on the
        inner side of a boundary isoline); a choice that puts it on or across counts as
        a contradiction too.
    relax : callable(variable) -> ((k,) int64, bool, callable(fixed) -> SeamLattice or None), optional
        With a lattice, for a variable that cannot be fixed in an earlier stage: every
        variable of its vertex, whether that vertex was held on the grid (its
        integrality is then given up), and a builder of the lattice without it, with
        the values ``fixed`` ((variables, values)) fixed in it (which gives None if it
        cannot be built). A vertex that was not (on a boundary isoline
        only) keeps the lattice as it is, unless some of its variables had been fixed.
    first : sequence of (variable, integer value), optional
        Choices made together before the stages, in one solve; one that the choices before
        it determine or make inadmissible is left out. Should the guards or the solve
        refuse them, the first alone is tried.

    foresee_collisions : bool
        With a lattice, a choice that the guards refuse already through the values the
        lattice then determines is refused without a solve (the same results, fewer
        solves).
    progress : callable(fraction, text), optional
        Called before every choice (fraction: of the candidates settled); an exception it
        raises stops the rounding.

    Returns the solution, the number of solves, the candidates left fractional and the
    variables fixed.
    """
    state = IntegerRounding(system, x, lattice, RoundingGuards(apart, pinned, sides), relax, foresee_collisions,
                            progress)
    return state.run(stages, rounding, first)


class IntegerRounding:
    """One rounding in progress: the solution ``x``, the values fixed so far (``fixed_cols``
    at ``fixed_vals``, in the order fixed), the seam lattice as they have restricted it,
    and the solves made. :meth:`run` does the whole of :func:`round_to_integers`."""

    def __init__(self, system, x, lattice=None, guards=RoundingGuards(), relax=None, foresee_collisions=True,
                 progress=None):
        self.system, self.x, self.lattice, self.guards = system, x, lattice, guards
        self.relax, self.foresee_collisions = relax, foresee_collisions
        self.progress = progress or (lambda fraction, text: None)
        self._settled, self._candidates = 0, 1  # candidates of the stages done, of all
        self._reported = 0.0  # a release reopens candidates: the fraction reported never falls
        self.fixed_cols, self.fixed_vals = [], []
        self.solves = 0
        self.unroundable = []

    def run(self, stages, rounding, first=()):
        """(x, solves, candidates left fractional, variables fixed)."""
        if len(first):
            cols, vals = [int(c) for c, _ in first], [float(v) for _, v in first]
            if not self.try_fix(cols, vals) and len(cols) > 1:
                self.try_fix(cols[:1], vals[:1])
        self._candidates = max(sum(len(c) for c in stages), 1)
        for stage, candidates in enumerate(stages):
            self._round_stage(candidates, rounding, last=stage == len(stages) - 1)
            self._settled += len(candidates)
        if self.fixed_cols:
            self.x = self.system.solve(self.fixed_cols, self.fixed_vals)
            self.solves += 1
        return self.x, self.solves, self.unroundable, self.fixed_cols

    def _collide_when_determined(self):
        """Whether the values the lattice now determines make guarded configurations
        collide that do not in x (the solve would find them so)."""
        lattice, x = self.lattice, self.x
        if lattice is None or not self.foresee_collisions:
            return False
        guarded = self.guards.guarded
        ids = guarded[np.isin(guarded, lattice.variables)]  # a vertex left off the grid has left it
        if not ids.size:
            return False
        near, steps = lattice.nearest(ids, x[ids])
        y, known = x.copy(), np.zeros(len(x), dtype=bool)
        y[ids[steps == 0]], known[ids[steps == 0]] = near[steps == 0], True
        return bool(np.any(self.guards.collisions(y, known) & ~self.guards.collisions(x)))

    def nearest(self, c):
        """(value, step) nearest admissible value of variable c; step 0: determined."""
        if self.lattice is None:
            return float(np.rint(self.x[c])), 1
        near, steps = self.lattice.nearest([c], self.x[[c]])
        return float(near[0]), int(steps[0])

    def try_fix(self, cols, vals=None, guard=True):
        """Fix cols (at vals, or each at its nearest admissible value) and re-solve; with
        ``guard``, a choice that makes singular vertices collide is a contradiction.
        Returns whether the choice stands."""
        lattice = self.lattice
        saved = lattice.state() if lattice is not None else None
        new_cols, new_vals = [], []
        for i, c in enumerate(cols):
            v, step = (vals[i], 1) if vals is not None else self.nearest(c)
            if vals is not None and lattice is not None:
                near, steps = lattice.nearest([c], [v])
                if steps[0] == 0 or abs(near[0] - v) > 1e-9:
                    continue  # determined, or made inadmissible, by the choices before it
            if step == 0:
                continue  # determined by the choices before it
            if lattice is not None:
                lattice.fix(c, v)
            new_cols.append(int(c))
            new_vals.append(float(v))
        if not new_cols:
            return True
        if guard and self._collide_when_determined():
            lattice.restore(saved)
            return False
        self.fixed_cols.extend(new_cols)
        self.fixed_vals.extend(new_vals)
        trial = self.system.solve(self.fixed_cols, self.fixed_vals, _TRIAL_TOLERANCE)
        self.solves += 1
        # contradicting choices show up as violated seam conditions as much as fixed values
        if self.system.violation(trial, self.fixed_cols, self.fixed_vals) < 1e-8 and not (
                guard and np.any(self.guards.collisions(trial) & ~self.guards.collisions(self.x))):
            self.x = trial
            return True
        del self.fixed_cols[-len(new_cols):], self.fixed_vals[-len(new_cols):]
        if saved is not None:
            lattice.restore(saved)
        return False

    def _distances(self, candidates, skip):
        """Distance of every candidate to its nearest admissible value (0 where skipped)."""
        out = np.zeros(candidates.size)
        live = candidates[~skip]
        x = self.x
        if self.lattice is None:
            out[~skip] = np.abs(x[live] - np.rint(x[live]))
        else:
            near, steps = self.lattice.nearest(live, x[live])
            out[~skip] = np.where(steps == 0, 0.0, np.abs(x[live] - near))
        return out

    def _round_stage(self, candidates, rounding, last):
        """Fix the candidates of one stage ((k,) int64), nearest an admissible value first:
        in batches (a quarter of the open ones, capped; the cap halves when a batch meets
        a contradiction and doubles again after every batch that does not) or one at a
        time ("greedy"). A candidate that still contradicts is tried at its other
        neighbouring integer; in the ``last`` stage (the translations, which must all
        become integers) then without the guards, or, without a lattice, the batch stage
        is redone greedily; in an earlier one its vertex is released (``relax``) or it is
        left fractional."""
        start = (len(self.fixed_cols), self.x.copy())
        cap, restarted = (1 if rounding == "greedy" else None), False
        skip = np.zeros(candidates.size, dtype=bool)
        while True:
            distance = self._distances(candidates, skip)
            open_ = np.flatnonzero((distance > 1e-10) & ~skip)
            if open_.size == 0:
                break
            self._reported = max(self._reported, (self._settled + candidates.size - open_.size) / self._candidates)
            self.progress(self._reported, "rounding to integers")
            order = open_[np.argsort(distance[open_], kind="stable")]
            size = max(1, open_.size // 4)
            take = order[: size if cap is None else min(size, cap)]
            if self.try_fix(candidates[take].tolist()):
                if cap is not None and rounding == "batch":
                    cap *= 2
                continue
            if take.size > 1:
                cap = take.size // 2
                continue
            c = int(candidates[take[0]])
            value, step = self.nearest(c)
            if step:
                other = value + (step if self.x[c] > value else -step)
                if self.try_fix([c], [other]):
                    continue
                if last and self.lattice is not None and self.try_fix([c], guard=False):
                    continue  # the translations must all become integers: keep the collision
            if last and rounding == "batch" and not restarted and self.lattice is None:
                restarted, cap = True, 1
                del self.fixed_cols[start[0]:], self.fixed_vals[start[0]:]
                self.x = start[1].copy()
                skip[:] = False
                continue
            if self.lattice is not None and self.relax is not None and not last:
                gone = np.isin(candidates, self._release(c))
                skip |= gone
                self.unroundable.extend(candidates[gone].tolist())
                continue
            skip[take] = True
            self.unroundable.extend(candidates[take].tolist())

    def _release(self, c):
        """Leave the singular vertex of variable c off the grid: its values become real,
        so the lattice no longer forces them onto the grid (and onto another cone).
        Returns the variables released."""
        released, on_the_grid, build = self.relax(c)
        keep = ~np.isin(self.fixed_cols, released)
        if on_the_grid or not keep.all():
            self.fixed_cols[:] = np.asarray(self.fixed_cols, dtype=np.int64)[keep].tolist()
            self.fixed_vals[:] = np.asarray(self.fixed_vals)[keep].tolist()
            # None: rounding goes on as without a lattice
            self.lattice = build((self.fixed_cols, self.fixed_vals))
        return released


class SeamSystem:
    """min x^T A x / 2 - b^T x subject to C x = 0 and fixed values of chosen variables.

    With a ``basis`` T of the seam conditions' solutions (:func:`seam_basis`) it is solved
    over z, x = T N z, N a basis of the solutions of the rows of C that T does not
    satisfy (the loops around cones, the gauge, the boundary isolines): a positive-
    definite system with one unknown per vertex and function instead of one per cut
    copy, and no constraints (about half the fill of the constrained one). Should its
    factorization fail, the constrained system is solved instead. ``solve`` and
    ``violation`` speak of x either way.
    """

    def __init__(self, A, C, b, basis):
        self.A, self.C, self.b = A, C, b
        self.basis = basis
        if basis is None:
            self.solver = self._constrained()
            return
        C_y = (C @ basis).tocsr()
        C_y.data[np.abs(C_y.data) < 1e-12] = 0
        C_y.eliminate_zeros()
        basis = (basis @ null_space_basis(C_y[np.flatnonzero(np.diff(C_y.indptr))])).tocsr()
        A_z = (basis.T @ A @ basis).tocsr()
        self.basis = basis
        self.solver = ConstrainedSolver(A_z, sp.csr_matrix((0, A_z.shape[0])), basis.T @ b, np.zeros(0),
                                        regularizer(A_z), fixing=basis)

    def solve(self, fixed_cols=(), fixed_vals=(), tolerance=1e-13):
        """x with the variables ``fixed_cols`` at ``fixed_vals`` (see :meth:`ConstrainedSolver.solve`)."""
        if self.basis is None:
            return self.solver.solve(fixed_cols, fixed_vals, tolerance)
        try:
            return self.basis @ self.solver.solve(fixed_cols, fixed_vals, tolerance)
        except SingularSystemError:  # the reduced system: the constrained one may not be
            self.basis, self.solver = None, self._constrained()
            return self.solver.solve(fixed_cols, fixed_vals, tolerance)

    def rewind(self):
        """Forget the values fixed since the first solve (see :meth:`ConstrainedSolver.rewind`)."""
        self.solver.rewind()

    def _constrained(self):
        return ConstrainedSolver(self.A, self.C, self.b, np.zeros(self.C.shape[0]), regularizer(self.A))

    def violation(self, x, fixed_cols=(), fixed_vals=()):
        """Largest violation of C x = 0 and of the fixed values by x."""
        worst = np.abs(self.C @ x).max(initial=0.0)
        if len(fixed_cols):
            worst = max(worst, np.abs(x[list(fixed_cols)] - np.asarray(fixed_vals, dtype=float)).max())
        return float(worst)


def solve_for(A, C, b, x, free, reg):
    """x ((n,) float64) with the variables ``free`` ((k,) int64) solved again for
    min y^T A y / 2 - b^T y subject to C y = 0, every other variable held at its value."""
    is_free = np.zeros(len(x), dtype=bool)
    is_free[free] = True
    A_rows = A[free]
    C = sp.csc_matrix(C)
    C_free, C_held = C[:, free], C[:, ~is_free]
    rows = np.flatnonzero(np.diff(C_free.tocsr().indptr) > 0)
    system = ConstrainedSolver(A_rows[:, free], C_free[rows], b[free] - A_rows[:, ~is_free] @ x[~is_free],
                               -(C_held[rows] @ x[~is_free]), reg)
    x = x.copy()
    x[free] = system.solve()
    return x


def rounding_stages(cut, cones, conditions, boundary, boundary_vars, x, scale):
    """What the rounding fixes, stage by stage, and the guards on its choices (see
    :func:`round_to_integers`): (stages, apart, pinned, sides, (s,) int64 the variables
    of the ``cones``' cut copies). The singular values (of ``cones``, None: not rounded)
    and the boundary's go first: (I - Q) f = tau makes them half-integral for some
    integer translations, so rounding them last could contradict the rounded
    translations. x is the first solution; isolines are about ``1 / scale`` apart."""
    n = conditions.n
    singular_vars = np.zeros(0, dtype=np.int64)
    apart = pinned = sides = None
    if cones is not None:
        singular = np.flatnonzero(np.isin(cut.to_original, cones))
        singular_vars = (singular[:, None] * n + np.arange(n)).ravel()
    stages = [np.unique(np.r_[singular_vars, boundary_vars])] if cones is not None or boundary_vars.size else []
    stages.append(conditions.translation_variables)
    if cones is not None:
        apart = _nearby_singular_pairs(cut, cones, 1.5 / scale, n)
        if n >= 2:
            corners = cut.F[np.isin(cut.to_original[cut.F], cones).all(axis=1)]
            pinned = corners[:, :, None] * n + np.arange(2)
        if len(boundary):
            sides = _inner_side(cut, singular_vars, boundary, x, n, 3.0 / scale)
    return stages, apart, pinned, sides, singular_vars


def rerounding_choices(mesh, cut, cut_edges, n, n_f_vars, solved, rounded, folded):
    """Second choices for the translations next to the folded faces, cheapest first, and
    the variables to round again with them: ([(variable, value)], at most
    ``_REROUNDINGS``; set of int).

    Next to them are the vertices of the faces within a ring of the folded ones ((nF,)
    bool) and the cut edges with an end there. Each of these edges' translations is
    offered at the integers on either side of its rounded value, at the cost of their
    distance to its solved value (x of the first solve, ``solved``, against the rounded
    map's x, ``rounded``; (m,) float64, translation i of cut edge e at
    ``n_f_vars + e * n + i``); translations tied along a seam have equal solved values,
    and each is offered once. Rounded again are these translations and the values at
    these vertices.
    """
    near = np.zeros(len(mesh.V), dtype=bool)
    near[mesh.F[folded].ravel()] = True
    near[mesh.F[near[mesh.F].any(axis=1)].ravel()] = True
    edges = np.flatnonzero(near[mesh.EV[cut_edges]].any(axis=1))
    variables = (n_f_vars + edges[:, None] * n + np.arange(n)).ravel()
    copies = np.flatnonzero(near[cut.to_original])
    released = set(variables.tolist()) | set((copies[:, None] * n + np.arange(n)).ravel().tolist())
    choices = {}
    for c in variables.tolist():
        for value in np.rint(rounded[c]) + np.array([-1.0, 1.0]):
            # translations tied along a seam: one function, one solved value, one choice
            key = (c % n, round(float(solved[c]), 9), float(value))
            choices.setdefault(key, (abs(value - solved[c]), c, float(value)))
    ranked = sorted(choices.values())
    return [(c, value) for _, c, value in ranked[:_REROUNDINGS]], released


def _inner_side(cut, singular_vars, boundary, x, n, distance):
    """(a, b, sign) for ``round_to_integers``: the value a of a singular vertex near a
    boundary isoline (closer than ``distance``, and in the same chart: the solution x
    places them less than 3 units apart) against the isoline's value b, and the side of
    it the singular vertex is on in x."""
    singular = np.unique(singular_vars // n)
    ends = np.unique(np.r_[boundary[:, [0, 2]], boundary[:, [1, 2]]], axis=0)
    if singular.size == 0 or ends.size == 0:
        return None
    near = cKDTree(cut.V[ends[:, 0]]).query_ball_point(cut.V[singular], distance)
    pairs = np.array([(w, k) for w, ks in zip(singular, near) for k in ks], dtype=np.int64).reshape(-1, 2)
    w, (b, i) = pairs[:, 0], ends[pairs[:, 1]].T
    same_chart = np.all(np.abs(x[w[:, None] * n + np.arange(n)] - x[b[:, None] * n + np.arange(n)]) < 3, axis=1)
    a, b = (w * n + i)[same_chart], (b * n + i)[same_chart]
    return a, b, np.sign(x[a] - x[b])


def _nearby_singular_pairs(cut, singular_vertices, distance, n):
    """Variable blocks ((k, n), (k, n)) of cut copies of distinct singular vertices that
    share a face, or lie closer than ``distance`` on the surface (straight-line distance
    of the original vertices)."""
    is_copy = np.isin(cut.to_original, singular_vertices)
    copies = np.flatnonzero(is_copy)
    if copies.size < 2:
        return None
    pairs = copies[cKDTree(cut.V[copies]).query_pairs(distance, output_type="ndarray")].reshape(-1, 2)
    sides = np.concatenate([cut.F[:, [0, 1]], cut.F[:, [1, 2]], cut.F[:, [2, 0]]])
    pairs = np.unique(np.sort(np.r_[pairs, sides[is_copy[sides].all(axis=1)]], axis=1), axis=0)
    pairs = pairs[cut.to_original[pairs[:, 0]] != cut.to_original[pairs[:, 1]]]
    if len(pairs) == 0:
        return None
    a, b = pairs[:, 0], pairs[:, 1]
    return a[:, None] * n + np.arange(n), b[:, None] * n + np.arange(n)
