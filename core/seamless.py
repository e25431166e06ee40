"""Seamless integration of a combed N-directional field (Directional's tutorial chapter 5;
Bommes et al. 2009, Kaelberer et al. 2007, Vaxman's seamless-integration report).

The combed N vectors of every face are candidate gradients of N scalar functions
``F = U f`` on the mesh cut to a disc (U the linear reduction, (N, n): sign symmetry
by default for even N, so n = N / 2 independent functions). Across every cut edge e,
between faces f and g with combed matching m, the functions continue with a
permutation and a translation: ``Q_m f(p_g) = f(p_f) + tau_e`` at both end points p,
where ``Q_m = U^+ P_m U`` and ``(P_m F)_k = F_(k+m)``. Minimised is
``sum_faces area * sum_k |grad F_k - scale * u_k|^2``. Integer ``tau`` (fully seamless)
makes the integer isolines of the functions connect across the cut.
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .combing import combing, cut_mesh_with_singularities, nearest_to_centroids
from .elimination import null_space_basis
from .errors import FieldError, UnsupportedError
from .injectivity import branch_vertices, face_gradients, not_injective, untangle
from .linear_solvers import ConstrainedSolver, regularizer
from .seam_lattice import seam_basis, seam_lattice
from .matching import principal_matching
from .trimesh import position_hash

_STIFF_RADIUS = 0.5  # grid spacings around a cone whose fan turns wrongly after rounding
_STIFFNESS = 100.0  # their weight in the fitting energy, against 1 elsewhere
_LOCAL_RADIUS = 6.0  # grid spacings around them within which the map is then solved again
_FORESEE_COLLISIONS = True  # refuse choices the seam lattice shows to collide without solving
_REROUNDED_FOLDS = 8  # faces left folded up to which the translations next to them are rounded again
_REROUNDINGS = 8  # second roundings tried at most


def sign_symmetry(N):
    """(N, N/2) reduction F_(k + N/2) = -F_k, for even N."""
    if N % 2:
        raise FieldError(f"Sign symmetry needs an even N, got {N}.")
    h = N // 2
    return np.vstack([np.eye(h), -np.eye(h)])


def triangular_symmetry(N=6):
    """(6, 2) reduction for N = 6: F = (f0, f1, f1 - f0, -f0, -f1, f0 - f1), so that the
    three line families of a hexagonal pattern meet at common points."""
    if N != 6:
        raise FieldError("Triangular symmetry is defined for N = 6.")
    return np.array([[1, 0], [0, 1], [-1, 1], [-1, 0], [0, -1], [1, -1]], dtype=float)


@dataclass(frozen=True, eq=False)
class SeamlessIntegration:
    """An integrated N-function on the cut mesh.

    Attributes
    ----------
    cut : CutMesh                      the mesh cut to discs; functions live on its vertices.
    reduction : (N, n) float64         F = reduction @ f.
    functions : (nVc, n) float64       the independent functions f per cut vertex.
    cut_edges : (k,) int64             original inner edges along the cut.
    cut_matching : (k,) int64          combed matching m of every cut edge (face EF0 -> EF1).
    translations : (k, n) float64      tau_e of every cut edge.
    integral : bool                    whether the translations were rounded to integers.
    energy : float                     fitting energy.
    solves : int                       solves of the constrained system (1 without rounding;
                                       all share one factorization).
    unrounded_singularities : int      singular vertices whose values could not all be made integral
                                       together with the others (round_singularities).
    flipped : int                      faces where the map (f0, f1) is not locally injective: they
                                       fold over, or wrap wrongly around a vertex (0 for n = 1).
    unrounded_boundary : int           boundary vertices left off their integer isoline
                                       (boundary_isolines).
    """

    cut: object
    reduction: np.ndarray
    functions: np.ndarray
    cut_edges: np.ndarray
    cut_matching: np.ndarray
    translations: np.ndarray
    integral: bool
    energy: float
    solves: int
    unrounded_singularities: int = 0
    flipped: int = 0
    unrounded_boundary: int = 0

    @property
    def N_functions(self):
        """(nVc, N) float64 all N functions per cut vertex."""
        return self.functions @ self.reduction.T

    def corner_values(self):
        """(nF, 3, n) float64 function values at every face corner."""
        return self.functions[self.cut.F]


def _cyclic_shift(N, m):
    P = np.zeros((N, N))
    P[np.arange(N), (np.arange(N) + m) % N] = 1.0
    return P


def _round_to_integers(system, x, stages, rounding, apart=None, lattice=None, relax=None, pinned=None, sides=None,
                       first=()):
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
    relax : callable(variable) -> ((k,) int64, bool, callable() -> SeamLattice or None), optional
        With a lattice, for a variable that cannot be fixed in an earlier stage: every
        variable of its vertex, whether that vertex was held on the grid (its
        integrality is then given up), and a builder of the lattice without it (which
        gives None if it cannot be built). A vertex that was not (on a boundary isoline
        only) keeps the lattice as it is, unless some of its variables had been fixed.
    first : sequence of (variable, integer value), optional
        Choices made together before the stages, in one solve; one that the choices before
        it determine or make inadmissible is left out. Should the guards or the solve
        refuse them, the first alone is tried.

    With a lattice, a choice that the guards refuse already through the values the lattice
    then determines is refused without a solve (on Suzanne-63k with Even Out Cones, 18 of
    37 solves are spared; the results are the same).

    Returns the solution, the number of solves, the candidates left fractional and the
    variables fixed.
    """
    fixed_cols, fixed_vals = [], []
    solves = 0

    def collisions(y, known=None):
        """(c,) bool guarded configurations that y ((n,) float64) makes collide; with
        ``known`` ((n,) bool), only those whose variables are all known."""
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

    watched = [*(apart if apart is not None else ()), *([] if pinned is None else [pinned]),
               *(sides[:2] if sides is not None else ())]
    guarded = np.unique(np.concatenate([np.ravel(w) for w in watched] + [np.zeros(0)]).astype(np.int64))

    def collide_when_determined():
        """Whether the values the lattice now determines make guarded configurations
        collide that do not in x (the solve would find them so)."""
        if lattice is None or not _FORESEE_COLLISIONS:
            return False
        ids = guarded[np.isin(guarded, lattice.variables)]  # a vertex left off the grid has left it
        if not ids.size:
            return False
        near, steps = lattice.nearest(ids, x[ids])
        y, known = x.copy(), np.zeros(len(x), dtype=bool)
        y[ids[steps == 0]], known[ids[steps == 0]] = near[steps == 0], True
        return bool(np.any(collisions(y, known) & ~collisions(x)))

    def nearest(c):
        """(value, step) nearest admissible value of variable c; step 0: determined."""
        if lattice is None:
            return float(np.rint(x[c])), 1
        near, steps = lattice.nearest([c], x[[c]])
        return float(near[0]), int(steps[0])

    def try_fix(cols, vals=None, guard=True):
        """Fix cols (at vals, or each at its nearest admissible value) and re-solve; with
        ``guard``, a choice that makes singular vertices collide is a contradiction."""
        nonlocal x, solves
        saved = lattice.state() if lattice is not None else None
        new_cols, new_vals = [], []
        for i, c in enumerate(cols):
            v, step = (vals[i], 1) if vals is not None else nearest(c)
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
        if guard and collide_when_determined():
            lattice.restore(saved)
            return False
        fixed_cols.extend(new_cols)
        fixed_vals.extend(new_vals)
        trial = system.solve(fixed_cols, fixed_vals)
        solves += 1
        # contradicting choices show up as violated seam conditions as much as fixed values
        if system.violation(trial, fixed_cols, fixed_vals) < 1e-8 and not (
                guard and np.any(collisions(trial) & ~collisions(x))):
            x = trial
            return True
        del fixed_cols[-len(new_cols):], fixed_vals[-len(new_cols):]
        if saved is not None:
            lattice.restore(saved)
        return False

    def distances(candidates, skip):
        """Distance of every candidate to its nearest admissible value (0 where skipped)."""
        out = np.zeros(candidates.size)
        live = candidates[~skip]
        if lattice is None:
            out[~skip] = np.abs(x[live] - np.rint(x[live]))
        else:
            near, steps = lattice.nearest(live, x[live])
            out[~skip] = np.where(steps == 0, 0.0, np.abs(x[live] - near))
        return out

    if len(first):
        cols, vals = [int(c) for c, _ in first], [float(v) for _, v in first]
        if not try_fix(cols, vals) and len(cols) > 1:
            try_fix(cols[:1], vals[:1])
    unroundable = []
    for stage, candidates in enumerate(stages):
        last = stage == len(stages) - 1
        start = (len(fixed_cols), x.copy())
        # batch size cap: 1 is greedy; halved when a batch meets a contradiction, doubled
        # again after every batch that does not
        cap, restarted = (1 if rounding == "greedy" else None), False
        skip = np.zeros(candidates.size, dtype=bool)
        while True:
            distance = distances(candidates, skip)
            open_ = np.flatnonzero((distance > 1e-10) & ~skip)
            if open_.size == 0:
                break
            order = open_[np.argsort(distance[open_], kind="stable")]
            size = max(1, open_.size // 4)
            take = order[: size if cap is None else min(size, cap)]
            if try_fix(candidates[take].tolist()):
                if cap is not None and rounding == "batch":
                    cap *= 2
                continue
            if take.size > 1:
                cap = take.size // 2
                continue
            c = int(candidates[take[0]])
            value, step = nearest(c)
            if step:
                other = value + (step if x[c] > value else -step)
                if try_fix([c], [other]):
                    continue
                if last and lattice is not None and try_fix([c], guard=False):
                    continue  # the translations must all become integers: keep the collision
            if last and rounding == "batch" and not restarted and lattice is None:
                restarted, cap = True, 1
                del fixed_cols[start[0]:], fixed_vals[start[0]:]
                x = start[1].copy()
                skip[:] = False
                continue
            if lattice is not None and relax is not None and not last:
                # leave this singular vertex off the grid: its values become real, so the
                # lattice no longer forces them onto the grid (and onto another cone)
                released, on_the_grid, build = relax(c)
                keep = ~np.isin(fixed_cols, released)
                if on_the_grid or not keep.all():
                    fixed_cols[:] = np.asarray(fixed_cols, dtype=np.int64)[keep].tolist()
                    fixed_vals[:] = np.asarray(fixed_vals)[keep].tolist()
                    lattice = build()
                    if lattice is not None:  # else rounding goes on as without a lattice
                        for fc, fv in zip(fixed_cols, fixed_vals):
                            lattice.fix(fc, fv)
                gone = np.isin(candidates, released)
                skip |= gone
                unroundable.extend(candidates[gone].tolist())
                continue
            skip[take] = True
            unroundable.extend(candidates[take].tolist())
    return x, solves, unroundable, fixed_cols


class _SeamSystem:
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

    def solve(self, fixed_cols=(), fixed_vals=()):
        if self.basis is None:
            return self.solver.solve(fixed_cols, fixed_vals)
        try:
            return self.basis @ self.solver.solve(fixed_cols, fixed_vals)
        except RuntimeError:  # SuperLU: a singular factor
            self.basis, self.solver = None, self._constrained()
            return self.solver.solve(fixed_cols, fixed_vals)

    def _constrained(self):
        return ConstrainedSolver(self.A, self.C, self.b, np.zeros(self.C.shape[0]), regularizer(self.A))

    def violation(self, x, fixed_cols=(), fixed_vals=()):
        """Largest violation of C x = 0 and of the fixed values by x."""
        worst = np.abs(self.C @ x).max(initial=0.0)
        if len(fixed_cols):
            worst = max(worst, np.abs(x[list(fixed_cols)] - np.asarray(fixed_vals, dtype=float)).max())
        return float(worst)


def _solve_for(A, C, b, x, free, reg):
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


def seamless_integration(field, scale=1.0, integral=True, round_singularities=False, reduction=None,
                         rounding="batch", groups=None, lengths=False, density=None, injective=False,
                         boundary_isolines=False, reround=True, progress=None):
    """Integrate a face-based N-field into seamless functions on its cut mesh.

    Parameters
    ----------
    field : CartesianField on a FaceTangentBundle
        N-directional (raw or convertible); matched and combed here.
    scale : float
        Gradient length: integer isolines are about ``1 / scale`` apart.
    integral : bool
        Round the translations to integers (fully seamless); otherwise permutationally
        seamless (real translations).
    round_singularities : bool
        Also round the function values at singular vertices (pure-quad results for N = 4).
    reduction : (N, n) array, optional
        Linear reduction F = U f; default sign symmetry for even N, none for odd N.
    rounding : {"batch", "greedy"}
        "greedy" fixes one variable (the one nearest an integer) per solve, as Directional
        does; "batch" fixes the nearest quarter of the remaining ones per solve.
    groups : PolygonGroups, optional
        Keep the mesh uncut inside polygons, so every polygon corner has one value.
    lengths : bool
        Follow the field's vector lengths (relative to their mean) instead of unit
        gradients: frame fields give rectangles, curl-reduced fields stay integrable.
    density : (nF,) float, optional
        Per-face multiplier of the gradient lengths (2: twice as many isolines there).
    injective : bool
        Make the map (f0, f1) locally injective: where it folds, move the function values
        (translations, rounded values and seam conditions kept exactly) until every face
        turns counter-clockwise (:func:`untangle`). Before that, the faces within half a
        grid spacing of a cone whose fan turns by the wrong angle after rounding are made
        100 times stiffer and the map is solved again with the same integers, within
        six grid spacings of those cones (the rest stays): the cone then moves a disc
        instead of stretching a fan that is small on a fine mesh.
        ``flipped`` in the result counts the faces where that could not be done (0 on
        success). Needs n >= 2 functions.
    reround : bool
        With ``injective`` and ``integral``: where untangling leaves a few faces folded
        (up to 8), the integers may allow no fold-free map at all; round again with one
        translation next to the folds at its other neighbouring integer (cheapest first,
        the choices away from the folds kept), and keep the map with the fewest folds.
        No new rounding starts once they have taken as many solves as the first one
        (the Blender torus at spacing 3: 1 fold left without, none with it).
    boundary_isolines : bool
        Put the boundary on integer isolines (with ``integral``): along every boundary
        edge within 30 degrees of the field, the function whose gradient is most nearly
        perpendicular to the edge is constant, and rounded with the singular values (for
        N = 4 the polygons along the boundary then become quads). ``unrounded_boundary``
        counts the boundary vertices left off their isoline.
    progress : callable(fraction, text), optional
        Called during untangling.

    Returns
    -------
    SeamlessIntegration
    """
    bundle = field.bundle
    if bundle.element_kind != "face":
        raise UnsupportedError("Seamless integration needs a face-based field.")
    if rounding not in ("batch", "greedy"):
        raise ValueError(f"rounding must be 'batch' or 'greedy', not {rounding!r}")
    N = field.N
    mesh = bundle.mesh
    U = np.asarray(reduction, float) if reduction is not None else (sign_symmetry(N) if N % 2 == 0 else np.eye(N))
    if U.shape[0] != N:
        raise FieldError(f"The reduction must have N = {N} rows, got {U.shape}.")
    n = U.shape[1]
    if injective and n < 2:
        raise UnsupportedError("A locally injective map needs at least two independent functions.")
    U_pinv = np.linalg.pinv(U)

    matched = principal_matching(field) if field.matching is None else field
    keep = None
    if groups is not None:
        keep = np.zeros(mesh.n_edges, dtype=bool)
        keep[bundle.inner_edges[groups.internal]] = True
    cut = cut_mesh_with_singularities(mesh, matched.sing_local_cycles, keep)
    combed, seams = combing(matched, tree=cut.dual_tree[bundle.inner_edges])
    if not np.all(cut.cut_edges[bundle.inner_edges[seams]]):
        raise FieldError("Internal error: a seam of the combed field lies off the cut.")
    nVc, nF = len(cut.V), mesh.n_faces

    raw = combed.raw
    length = np.abs(raw)
    if lengths:
        mean = np.sqrt(np.sum(bundle.masses[:, None] * length ** 2) / (N * bundle.masses.sum()))
        target = scale * raw / mean
    else:
        target = scale * np.divide(raw, length, out=np.zeros_like(raw), where=length > 0)
    if density is not None:
        density = np.asarray(density, dtype=np.float64).ravel()
        if density.shape != (nF,) or np.any(~np.isfinite(density)) or np.any(density <= 0):
            raise FieldError(f"The density needs one positive value per face ({nF}).")
        target = target * density[:, None]
    G = bundle.gradient_matrix(cut.F, nVc)  # the cut faces are the faces, with their corners renumbered
    interleaved = np.empty((2 * nF, N))
    interleaved[0::2], interleaved[1::2] = target.real, target.imag

    # seam constraints along every inner cut edge
    edge_to_adj = np.full(mesh.n_edges, -1, dtype=np.int64)
    edge_to_adj[bundle.inner_edges] = np.arange(len(bundle.inner_edges))
    cut_edges = np.flatnonzero(cut.cut_edges)
    f_face, g_face = mesh.EF[cut_edges, 0], mesh.EF[cut_edges, 1]
    m = combed.matching[edge_to_adj[cut_edges]] % N
    k_cut = len(cut_edges)
    n_f_vars = nVc * n
    n_vars = n_f_vars + k_cut * n
    rows, cols, vals = [], [], []
    r = 0
    shifts, which = np.unique(m, return_inverse=True)
    Qs = []
    for mm in shifts:
        P = _cyclic_shift(N, int(mm))
        Q = U_pinv @ P @ U
        if np.abs(P @ U - U @ Q).max() > 1e-9:
            raise FieldError(f"The linear reduction does not commute with a shift by {mm}; it cannot be "
                             "integrated across this field's seams.")
        Qs.append(Q)
    Q_edge = np.asarray(Qs).reshape(-1, n, n)[which.ravel()] if k_cut else np.zeros((0, n, n))
    ends = []  # (vertex, wf, wg): f(wf) = Q_e f(wg) - tau_e at both ends of every cut edge
    for end in (0, 1):
        p = mesh.EV[cut_edges, end]
        wf = cut.F[f_face, np.argmax(mesh.F[f_face] == p[:, None], axis=1)]
        wg = cut.F[g_face, np.argmax(mesh.F[g_face] == p[:, None], axis=1)]
        ends.append((p, wf, wg))
        for i in range(n):
            # sum_j Q[i, j] f_j(wg) - f_i(wf) - tau_i = 0
            row_ids = r + np.arange(k_cut) * n + i
            for j in range(n):
                q = Q_edge[:, i, j]
                nz = q != 0
                rows.append(row_ids[nz]); cols.append(wg[nz] * n + j); vals.append(q[nz])
            rows.append(row_ids); cols.append(wf * n + i); vals.append(-np.ones(k_cut))
            rows.append(row_ids); cols.append(n_f_vars + np.arange(k_cut) * n + i); vals.append(-np.ones(k_cut))
        r += k_cut * n
    gauge = _gauge_vertices(mesh, cut, matched.sing_local_cycles if integral and round_singularities else ())
    for w in gauge:
        for i in range(n):
            rows.append([r]); cols.append([w * n + i]); vals.append([1.0]); r += 1
    gradients = interleaved @ U_pinv.T  # (2 nF, n) target gradients of the independent functions
    boundary = np.zeros((0, 3), dtype=np.int64)
    if boundary_isolines and integral:
        boundary = _boundary_isolines(mesh, bundle, cut, gradients)
        q = len(boundary)
        rows += [r + np.arange(q), r + np.arange(q)]
        cols += [boundary[:, 0] * n + boundary[:, 2], boundary[:, 1] * n + boundary[:, 2]]
        vals += [np.ones(q), -np.ones(q)]
        r += q
    base_C = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r, n_vars))

    def fitting(masses):
        """The fitting energy x^T A x / 2 - b^T x over all variables, with its regularizer."""
        mass2 = np.repeat(masses, 2)
        A = sp.kron((G.T @ sp.diags(mass2) @ G).tocsr(), U.T @ U, format="csr")
        b = ((G.T @ (mass2[:, None] * interleaved)) @ U).ravel()
        A_full = sp.bmat([[A, None], [None, sp.csr_matrix((k_cut * n, k_cut * n))]], format="csr")
        return A_full, np.r_[b, np.zeros(k_cut * n)], regularizer(A)

    A_full, b_full, _ = fitting(bundle.masses)

    vertex, wf, wg = (np.concatenate(parts) for parts in zip(*ends))
    end_edge = np.r_[np.arange(k_cut), np.arange(k_cut)]  # the cut edge of every seam condition
    basis = seam_basis(n, k_cut, n_f_vars, vertex, wf, wg, end_edge, Q_edge, cut.to_original)
    singular_vars = np.zeros(0, dtype=np.int64)
    boundary_vars = np.unique(np.r_[boundary[:, 0], boundary[:, 1]] * n + np.r_[boundary[:, 2], boundary[:, 2]])
    on_grid = np.asarray(matched.sing_local_cycles if round_singularities else [], dtype=np.int64)

    def lattice_for(integer_vertices):
        return seam_lattice(n, k_cut, n_f_vars, vertex, wf, wg, end_edge, Q_edge, integer_vertices,
                            cut.to_original, gauge, np.c_[boundary_vars // n, boundary_vars % n],
                            boundary)

    def solved():
        system = _SeamSystem(A_full, base_C, b_full, basis)
        return system, system.solve()

    with ThreadPoolExecutor(max_workers=1) as pool:
        # the factorization releases the GIL: the rounding's lattice is built meanwhile
        first_solve = pool.submit(solved)
        lattice = lattice_for(on_grid) if integral else None
        system, x = first_solve.result()
    solves = 1
    stages, apart, pinned, sides, relax = [], None, None, None, None
    if integral:
        # Singular values first: (I - Q) f = tau makes them half-integral for some integer
        # translations, so rounding them last could contradict the rounded translations.
        if round_singularities:
            singular = np.flatnonzero(np.isin(cut.to_original, matched.sing_local_cycles))
            singular_vars = (singular[:, None] * n + np.arange(n)).ravel()
        if round_singularities or boundary_vars.size:
            stages.append(np.unique(np.r_[singular_vars, boundary_vars]))
        stages.append(n_f_vars + np.arange(k_cut * n))
        if round_singularities:
            apart = _nearby_singular_pairs(cut, matched.sing_local_cycles, 1.5 / scale, n)
            if n >= 2:
                corners = cut.F[np.isin(cut.to_original[cut.F], matched.sing_local_cycles).all(axis=1)]
                pinned = corners[:, :, None] * n + np.arange(2)
        if round_singularities and len(boundary):
            sides = _inner_side(cut, singular_vars, boundary, x, n, 3.0 / scale)

        def relax(variable):
            nonlocal on_grid
            p = cut.to_original[variable // n]
            was_on_grid = bool(np.isin(p, on_grid))
            on_grid = on_grid[on_grid != p]
            copies = np.flatnonzero(cut.to_original == p)
            return (copies[:, None] * n + np.arange(n)).ravel(), was_on_grid, lambda: lattice_for(on_grid)
    if n >= 2:
        gx, gy = face_gradients(G, cut.F)
        winding = (mesh.F, _turning_angles(mesh, cut, matched.sing_local_cycles, matched.sing_indices, N, Q_edge))
    solved_x = x

    def integer_map(lattice, first=(), most_folds=None):
        """The map rounded (the choices ``first`` made before all others), solved again
        stiffer around cones whose fans turn wrongly, and untangled, as asked (unless it
        folds over more than ``most_folds`` faces before): (x, solves, variables fixed by
        the rounding, (nF,) bool faces left not injective, faces not injective before
        untangling)."""
        x, solves, unroundable, fixed = solved_x, 0, [], []
        held = np.zeros(0, dtype=np.int64)  # rounded values the stiffened solve keeps
        A, b, masses = A_full, b_full, bundle.masses
        if integral:
            x, solves, unroundable, fixed = _round_to_integers(system, x, stages, rounding, apart, lattice,
                                                               relax, pinned, sides, first)
            if unroundable and np.any(np.asarray(unroundable) >= n_f_vars):
                raise FieldError("Rounding the translations to integers failed: they contradict each other.")
        if n >= 2 and integral and round_singularities and injective:
            values = x[:n_f_vars].reshape(nVc, n)[cut.F][:, :, :2]
            wrong = np.flatnonzero(branch_vertices(winding[0], values, winding[1]))
            wrong = wrong[np.isin(wrong, matched.sing_local_cycles)]
            if len(wrong):
                # A cone's rounded value pulls its fan alone on a fine mesh (a point costs
                # little), which then turns by the wrong angle; moving a disc with it
                # costs more but keeps the fan's shape.
                distance = cKDTree(mesh.V[wrong]).query(mesh.barycenters)[0]
                masses = bundle.masses * np.where(distance < _STIFF_RADIUS / scale, _STIFFNESS, 1.0)
                A, b, reg = fitting(masses)
                # every rounded value stays (some were only implied by the others), and
                # so does everything further than _LOCAL_RADIUS from these cones
                held = np.unique(np.concatenate(stages))
                held = held[(np.abs(x[held] - np.rint(x[held])) < 1e-6) & ~np.isin(held, unroundable)]
                x = x.copy()
                x[held] = np.rint(x[held])
                near = distance < _LOCAL_RADIUS / scale
                outside = np.bincount(cut.F[~near].ravel(), minlength=nVc) > 0
                inside = np.flatnonzero((np.bincount(cut.F[near].ravel(), minlength=nVc) > 0) & ~outside)
                free = np.setdiff1d((inside[:, None] * n + np.arange(n)).ravel(), held)
                x = _solve_for(A, base_C, b, x, free, reg)
                solves += 1
        left = np.zeros(nF, dtype=bool)
        if injective and reround:  # the second rounding compares attempts by it (untangle finds it itself)
            left = not_injective(gx, gy, x[:n_f_vars].reshape(nVc, n)[cut.F][:, :, :2], winding)
        folds = int(left.sum())
        if injective and (most_folds is None or folds <= most_folds):
            target = np.stack([gradients[0::2, :2], gradients[1::2, :2]], axis=2)  # (nF, 2, 2): row i the gradient of f_i
            keep_fixed = np.unique(np.r_[np.asarray(fixed, dtype=np.int64), held, n_f_vars + np.arange(k_cut * n)])
            x, left = untangle(A, b, base_C, x, keep_fixed, cut.F, n, gx, gy, target, masses, winding,
                               progress=progress)
        return x, solves, fixed, left, folds

    first_on_grid = on_grid
    x, extra, fixed, left, folds = integer_map(lattice)
    solves += extra
    if reround and injective and integral and 0 < left.sum() <= _REROUNDED_FOLDS:
        # The integers can leave no fold-free map at all (a translation rounded by half a
        # grid spacing next to a cone): round again (see ``reround``); the choices away
        # from the folds are fixed again in one solve.
        choices, released = _rerounding_choices(mesh, cut, cut_edges, n, n_f_vars, solved_x, x, left)
        kept = [(c, float(np.rint(x[c]))) for c in fixed if c not in released]
        budget = solves + extra
        for variable, value in choices:
            if solves >= budget:
                break
            on_grid = first_on_grid
            try:
                # an attempt that folds much more than the first one before untangling
                # would cost many times its untangling, and rarely ends with fewer folds
                trial = integer_map(lattice_for(on_grid), [(variable, value)] + kept, 2 * folds + 10)
            except FieldError:
                continue
            x_again, solves_again, _, left_again, _ = trial
            solves += solves_again
            if left_again.sum() < left.sum():
                x, left = x_again, left_again
                if not left.any():
                    break
    f = x[:n_f_vars].reshape(nVc, n)
    tau = x[n_f_vars:].reshape(k_cut, n)
    residual = G @ (f @ U.T) - interleaved
    energy = float(np.sum(np.repeat(bundle.masses, 2)[:, None] * residual ** 2))
    singular_values = x[singular_vars]
    off_grid = singular_vars[np.abs(singular_values - np.rint(singular_values)) > 1e-9]
    unrounded = len(np.unique(cut.to_original[off_grid // n]))
    boundary_values = x[boundary_vars]
    off_line = boundary_vars[np.abs(boundary_values - np.rint(boundary_values)) > 1e-9]
    unrounded_boundary = len(np.unique(cut.to_original[off_line // n]))
    flipped = int(not_injective(gx, gy, f[cut.F][:, :, :2], winding).sum()) if n >= 2 else 0
    return SeamlessIntegration(cut, U, f, cut_edges, m.astype(np.int64), tau, bool(integral), energy, solves,
                               unrounded, flipped, unrounded_boundary)


def _rerounding_choices(mesh, cut, cut_edges, n, n_f_vars, solved, rounded, folded):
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
    near = np.zeros(mesh.n_vertices, dtype=bool)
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


def _gauge_vertices(mesh, cut, cones):
    """(n_components,) int64: the cut vertex of every component whose values are held at
    zero. A cone nearest the component's centroid where it has cones to round (they go
    onto the grid anyway, so this fixes nothing more), else the vertex nearest it; of its
    copies on the cut, the one at the corner of the face whose barycentre hashes lowest.
    Geometric choices, so that the rounding does not depend on the numbering."""
    is_cone = np.zeros(len(mesh.V), dtype=bool)
    is_cone[np.asarray(cones, dtype=np.int64)] = True
    anchor = nearest_to_centroids(mesh, is_cone)
    anchor = np.where(anchor >= 0, anchor, nearest_to_centroids(mesh, np.ones(len(mesh.V), dtype=bool)))
    face, corner = np.nonzero(np.isin(mesh.F, anchor))
    owner = mesh.vertex_component[mesh.F[face, corner]]
    order = np.lexsort((position_hash(mesh, mesh.barycenters[face]), owner))
    first = np.r_[True, owner[order][1:] != owner[order][:-1]]
    gauge = np.empty(mesh.n_components, dtype=np.int64)
    gauge[owner[order][first]] = cut.F[face[order][first], corner[order][first]]
    return gauge


def _boundary_isolines(mesh, bundle, cut, gradients, tolerance=np.radians(30)):
    """(q, 3) int64 rows (wa, wb, i): function i is constant along a boundary edge, from cut
    vertex wa to wb; i is the function whose target gradient ((2 nF, n) float64, rows 2f
    and 2f + 1 the two coordinates in face f) is most nearly perpendicular to the edge.
    Edges further than ``tolerance`` from that are left out."""
    edges = np.flatnonzero(mesh.is_boundary_edge)
    face = np.where(mesh.EF[edges, 0] >= 0, mesh.EF[edges, 0], mesh.EF[edges, 1])
    a, b = mesh.EV[edges, 0], mesh.EV[edges, 1]
    d = mesh.V[b] - mesh.V[a]
    d2 = np.c_[np.einsum("ij,ij->i", d, bundle.basis_x[face]), np.einsum("ij,ij->i", d, bundle.basis_y[face])]
    g = np.stack([gradients[2 * face], gradients[2 * face + 1]], axis=2)  # (k, n, 2)
    along = np.abs(np.einsum("kij,kj->ki", g, d2))
    size = np.linalg.norm(g, axis=2) * np.linalg.norm(d2, axis=1)[:, None]
    cosine = np.divide(along, size, out=np.ones_like(along), where=size > 0)
    i = np.argmin(cosine, axis=1)
    keep = cosine[np.arange(len(edges)), i] < np.sin(tolerance)
    wa = cut.F[face, np.argmax(mesh.F[face] == a[:, None], axis=1)]
    wb = cut.F[face, np.argmax(mesh.F[face] == b[:, None], axis=1)]
    return np.c_[wa, wb, i][keep].astype(np.int64)


def _inner_side(cut, singular_vars, boundary, x, n, distance):
    """(a, b, sign) for ``_round_to_integers``: the value a of a singular vertex near a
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


def _turning_angles(mesh, cut, singular_vertices, singular_indices, N, Q_edge):
    """(nV,) float64 the angle the map (f0, f1) must turn by around every inner vertex
    (2 pi, or 2 pi (1 - k / N) at a cone of index k / N), nan where it is not checked:
    everywhere but off the cut unless the cut's transitions of (f0, f1) are rotations
    (then the angles add up across the cut)."""
    check = ~mesh.is_boundary_vertex & mesh.is_referenced
    Q2 = Q_edge[:, :2, :2]
    rotations = (np.abs(Q_edge[:, :2, 2:]).max(initial=0) < 1e-12 and np.abs(Q_edge[:, 2:, :2]).max(initial=0) < 1e-12
                 and np.allclose(np.einsum("kij,kil->kjl", Q2, Q2), np.eye(2)))
    expected = np.where(check, 2 * np.pi, np.nan)
    singular = np.asarray(singular_vertices, dtype=np.int64)
    if rotations:
        expected[singular] = 2 * np.pi * (1 - np.asarray(singular_indices, dtype=np.float64) / N)
    else:
        expected[singular] = np.nan
        expected[np.bincount(cut.to_original, minlength=len(expected)) != 1] = np.nan
    return expected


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
