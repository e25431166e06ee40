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

Example: fully seamless: the torus' translations across the cut are integers

>>> import numpy as np
>>> import core
>>> torus = core.read_mesh("../shared/data/torus.obj")
>>> mesh = core.TriMesh(torus.V, torus.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> field = core.principal_matching(core.power_field(bundle, 4).to_raw())
>>> result = core.seamless_integration(field, scale=0.25 / np.sqrt(mesh.face_areas.mean()))
>>> bool(np.allclose(result.translations, np.rint(result.translations), atol=1e-9))
True
"""

from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .combing import combing, cut_mesh_with_singularities, nearest_to_centroids
from .errors import FieldError, SettingsError, UnsupportedError
from .injectivity import FittingEnergy, MapGeometry, branch_vertices, face_gradients, not_injective, untangle
from .integer_rounding import SeamSystem, rerounding_choices, round_to_integers, rounding_stages, solve_for
from .linear_solvers import regularizer
from .seam_lattice import SeamConditions, SeamLatticeBuilder, seam_basis
from .matching import principal_matching
from .trimesh import position_hash

_STIFF_RADIUS = 0.5  # grid spacings around a cone whose fan turns wrongly after rounding
_LOCAL_RADIUS = 6.0  # grid spacings around them within which the map is then solved again
_REROUNDED_FOLDS = 8  # faces left folded up to which the translations next to them are rounded again
# a second rounding whose map folds over more than _FOLD_GROWTH times the first one's faces
# plus _FOLD_SLACK before untangling is not untangled (it would cost many untanglings)
_FOLD_GROWTH = 2
_FOLD_SLACK = 10


def sign_symmetry(N):
    """The reduction ``F_(k + N/2) = -F_k`` for even N.

    Parameters
    ----------
    N : int

    Returns
    -------
    (N, N/2) float64
    """
    if N % 2:
        raise FieldError(f"Sign symmetry needs an even N, got {N}.")
    h = N // 2
    return np.vstack([np.eye(h), -np.eye(h)])


def triangular_symmetry(N=6):
    """The reduction for N = 6, ``F = (f0, f1, f1 - f0, -f0, -f1, f0 - f1)``: the three line
    families of a hexagonal pattern meet at common points.

    Parameters
    ----------
    N : int
        Must be 6.

    Returns
    -------
    (6, 2) float64
    """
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
    cones, cone_indices : (c,) int64   the integrated field's singular vertices and their
                                       index numerators (over N); None where unknown.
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
    cones: np.ndarray = None
    cone_indices: np.ndarray = None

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


def _target_gradients(combed, scale, lengths, density):
    """(2 nF, N) float64 the target gradients of the N functions, rows 2f and 2f + 1 the two
    coordinates in face f: the combed field's vectors at length ``scale`` (with
    ``lengths``, at their own lengths relative to their mean), times the density."""
    bundle, N = combed.bundle, combed.N
    nF = bundle.mesh.n_faces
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
    interleaved = np.empty((2 * nF, N))
    interleaved[0::2], interleaved[1::2] = target.real, target.imag
    return interleaved


def _seam_conditions(combed, cut, U):
    """SeamConditions of a combed field (seams on the cut) and a reduction U ((N, n)):
    the transition ``Q_m = U^+ P_m U`` of every cut edge's matching m, checked to commute
    with the reduction."""
    bundle, N, n = combed.bundle, combed.N, U.shape[1]
    mesh = bundle.mesh
    U_pinv = np.linalg.pinv(U)
    edge_to_adj = np.full(mesh.n_edges, -1, dtype=np.int64)
    edge_to_adj[bundle.inner_edges] = np.arange(len(bundle.inner_edges))
    cut_edges = np.flatnonzero(cut.cut_edges)
    f_face, g_face = mesh.EF[cut_edges, 0], mesh.EF[cut_edges, 1]
    m = combed.matching[edge_to_adj[cut_edges]] % N
    k_cut = len(cut_edges)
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
    vertex, wf, wg = (np.concatenate(parts) for parts in zip(*ends))
    end_edge = np.r_[np.arange(k_cut), np.arange(k_cut)]  # the cut edge of every seam condition
    return SeamConditions(n, k_cut, len(cut.V) * n, vertex, wf, wg, end_edge, Q_edge, cut.to_original, cut_edges,
                          m.astype(np.int64))


def _constraint_matrix(conditions, gauge, boundary):
    """(r, n_vars) csr float64 C of the linear constraints C x = 0: the seam conditions
    ``sum_j Q[i, j] f_j(wg) - f_i(wf) - tau_i = 0`` (row ``c n + i`` for condition c), the
    gauge (every function 0 at the cut vertices ``gauge``), and the boundary isolines
    (rows (wa, wb, i) of ``boundary``: f_i(wa) = f_i(wb))."""
    n, k_cut, n_f_vars = conditions.n, conditions.n_cut_edges, conditions.first_translation
    rows, cols, vals = [], [], []
    r = 0
    for end in (0, 1):
        wf, wg = conditions.wf[end * k_cut:(end + 1) * k_cut], conditions.wg[end * k_cut:(end + 1) * k_cut]
        for i in range(n):
            row_ids = r + np.arange(k_cut) * n + i
            for j in range(n):
                q = conditions.Q_edge[:, i, j]
                nz = q != 0
                rows.append(row_ids[nz]); cols.append(wg[nz] * n + j); vals.append(q[nz])
            rows.append(row_ids); cols.append(wf * n + i); vals.append(-np.ones(k_cut))
            rows.append(row_ids); cols.append(n_f_vars + np.arange(k_cut) * n + i); vals.append(-np.ones(k_cut))
        r += k_cut * n
    for w in gauge:
        for i in range(n):
            rows.append([r]); cols.append([w * n + i]); vals.append([1.0]); r += 1
    q = len(boundary)
    rows += [r + np.arange(q), r + np.arange(q)]
    cols += [boundary[:, 0] * n + boundary[:, 2], boundary[:, 1] * n + boundary[:, 2]]
    vals += [np.ones(q), -np.ones(q)]
    r += q
    n_vars = n_f_vars + k_cut * n
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r, n_vars))


class SeamlessIntegrator:
    """Seamless integration of one face-based N-field, set up once and rounded as often as
    asked.

    Building it matches and combs the field, cuts the mesh, writes the seam conditions
    (:class:`SeamConditions`), factorizes the fitting system and builds the rounding's
    integer lattice; :meth:`integrate` then rounds, solves and untangles, each time from
    that first solve, reusing the factorization (a second rounding costs no new one) and
    giving what a fresh integrator would.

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
        ``stiffness`` times stiffer and the map is solved again with the same integers,
        within six grid spacings of those cones (the rest stays): the cone then moves a disc
        instead of stretching a fan that is small on a fine mesh.
        ``flipped`` in the result counts the faces where that could not be done (0 on
        success). Needs n >= 2 functions.
    boundary_isolines : bool
        Put the boundary on integer isolines (with ``integral``): along every boundary
        edge within 30 degrees of the field, the function whose gradient is most nearly
        perpendicular to the edge is constant, and rounded with the singular values (for
        N = 4 the polygons along the boundary then become quads). ``unrounded_boundary``
        counts the boundary vertices left off their isoline.
    stiffness : float
        With ``injective``: the weight, against 1 elsewhere, of the faces near cones whose
        fans turn by the wrong angle after rounding (1: no stiffer disc).
    progress : callable(fraction, text), optional
        Called between the steps of setting up (and while the first solve factorizes);
        an exception it raises stops it.

    Attributes
    ----------
    cut : CutMesh
    conditions : SeamConditions
    solved_x : (n_vars,) float64
        The first solution, before rounding.
    """

    def __init__(self, field, scale=1.0, integral=True, round_singularities=False, reduction=None, groups=None,
                 lengths=False, density=None, injective=False, boundary_isolines=False, stiffness=100.0,
                 progress=None):
        report = (lambda: progress(0.0, "setting up the integration")) if progress is not None else (lambda: None)
        bundle = field.bundle
        if bundle.element_kind != "face":
            raise UnsupportedError("Seamless integration needs a face-based field.")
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
        report()
        combed, seams = combing(matched, tree=cut.dual_tree[bundle.inner_edges])
        if not np.all(cut.cut_edges[bundle.inner_edges[seams]]):
            raise FieldError("Internal error: a seam of the combed field lies off the cut.")
        nVc, nF = len(cut.V), mesh.n_faces

        interleaved = _target_gradients(combed, scale, lengths, density)
        G = bundle.gradient_matrix(cut.F, nVc)  # the cut faces are the faces, with their corners renumbered
        conditions = _seam_conditions(combed, cut, U)
        cut_edges, k_cut, n_f_vars = conditions.cut_edges, conditions.n_cut_edges, conditions.first_translation
        gauge = _gauge_vertices(mesh, cut, matched.sing_local_cycles if integral and round_singularities else ())
        gradients = interleaved @ U_pinv.T  # (2 nF, n) target gradients of the independent functions
        boundary = np.zeros((0, 3), dtype=np.int64)
        if boundary_isolines and integral:
            boundary = _boundary_isolines(mesh, bundle, cut, gradients)
        base_C = _constraint_matrix(conditions, gauge, boundary)

        # what the fitting energy and the lattice are built from, here and when rounding
        self.G, self.U, self.interleaved, self.k_cut, self.n = G, U, interleaved, k_cut, n
        self.conditions, self.gauge, self.boundary = conditions, gauge, boundary
        A_full, b_full, _ = self._fitting(bundle.masses)

        report()
        basis = seam_basis(conditions)
        boundary_vars = np.unique(np.r_[boundary[:, 0], boundary[:, 1]] * n + np.r_[boundary[:, 2], boundary[:, 2]])
        on_grid = np.asarray(matched.sing_local_cycles if round_singularities else [], dtype=np.int64)

        self.boundary_vars, self.on_grid = boundary_vars, on_grid
        self._lattices = None  # the SeamLatticeBuilder, once a lattice is asked for

        def solved():
            system = SeamSystem(A_full, base_C, b_full, basis)
            return system, system.solve()

        pool = ThreadPoolExecutor(max_workers=1)
        try:
            # the factorization releases the GIL: the rounding's lattice is built meanwhile
            first_solve = pool.submit(solved)
            report()
            lattice = self._lattice_for(on_grid) if integral else None
            while wait([first_solve], timeout=0.25).not_done:
                report()
            system, x = first_solve.result()
        finally:  # a cancel does not wait for the factorization
            pool.shutdown(wait=False, cancel_futures=True)
        singular_vars = np.zeros(0, dtype=np.int64)
        stages, apart, pinned, sides = [], None, None, None
        if integral:
            stages, apart, pinned, sides, singular_vars = rounding_stages(
                cut, matched.sing_local_cycles if round_singularities else None, conditions, boundary, boundary_vars,
                x, scale)
        gx = gy = winding = None
        if n >= 2:
            gx, gy = face_gradients(G, cut.F)
            winding = (mesh.F, _turning_angles(mesh, cut, matched.sing_local_cycles, matched.sing_indices, N,
                                               conditions.Q_edge))
        self.bundle, self.mesh, self.matched, self.cut, self.cut_edges = bundle, mesh, matched, cut, cut_edges
        self.nVc, self.nF, self.n_f_vars, self.scale = nVc, nF, n_f_vars, scale
        self.integral, self.round_singularities, self.injective = bool(integral), round_singularities, injective
        self.stiffness = float(stiffness)
        self.A_full, self.b_full, self.base_C, self.gradients = A_full, b_full, base_C, gradients
        self.system, self.solved_x, self.lattice = system, x, lattice
        self._lattice_start = lattice.state() if lattice is not None else None
        self.stages, self.apart, self.pinned, self.sides = stages, apart, pinned, sides
        self.singular_vars, self.gx, self.gy, self.winding = singular_vars, gx, gy, winding

    def _fitting(self, masses):
        """The fitting energy x^T A x / 2 - b^T x over all variables with these face
        masses ((nF,) float64), and its regularizer: (A, b, reg)."""
        G, U, k_cut, n = self.G, self.U, self.k_cut, self.n
        mass2 = np.repeat(masses, 2)
        A = sp.kron((G.T @ sp.diags(mass2) @ G).tocsr(), U.T @ U, format="csr")
        b = ((G.T @ (mass2[:, None] * self.interleaved)) @ U).ravel()
        A_full = sp.bmat([[A, None], [None, sp.csr_matrix((k_cut * n, k_cut * n))]], format="csr")
        return A_full, np.r_[b, np.zeros(k_cut * n)], regularizer(A)

    def _lattice_for(self, integer_vertices, fixed=None):
        """SeamLattice (or None) with the values at these original vertices integral (and
        ``fixed``, (variables, values), as given)."""
        if self._lattices is None:
            n = self.n
            self._lattices = SeamLatticeBuilder(self.conditions, self.gauge,
                                                np.c_[self.boundary_vars // n, self.boundary_vars % n], self.boundary)
        return self._lattices.build(integer_vertices, fixed)

    def _release(self, variable):
        """For the rounding: leave the singular vertex of ``variable`` off the grid (see
        ``relax`` in :func:`round_to_integers`)."""
        n, cut = self.n, self.cut
        p = cut.to_original[variable // n]
        was_on_grid = bool(np.isin(p, self._on_grid))
        self._on_grid = self._on_grid[self._on_grid != p]
        copies = np.flatnonzero(cut.to_original == p)
        on_grid = self._on_grid
        return (copies[:, None] * n + np.arange(n)).ravel(), was_on_grid, lambda fixed: self._lattice_for(on_grid, fixed)

    def _integer_map(self, rounding, reround, progress, foresee_collisions, first=(), most_folds=None):
        """The map rounded (the choices ``first`` made before all others), solved again
        stiffer around cones whose fans turn wrongly, and untangled, as asked (unless it
        folds over more than ``most_folds`` faces before): (x, solves, variables fixed by
        the rounding, (nF,) bool faces left not injective, faces not injective before
        untangling). Every call starts from the first solve, with the lattice as built."""
        n, n_f_vars, nVc, cut, mesh = self.n, self.n_f_vars, self.nVc, self.cut, self.mesh
        x, solves, unroundable, fixed = self.solved_x, 0, [], []
        held = np.zeros(0, dtype=np.int64)  # rounded values the stiffened solve keeps
        A, b, masses = self.A_full, self.b_full, self.bundle.masses
        if self.integral:
            self._on_grid = self.on_grid
            lattice = self.lattice
            if lattice is not None:
                lattice.restore(self._lattice_start)
            x, solves, unroundable, fixed = round_to_integers(self.system, x, self.stages, rounding, self.apart,
                                                               lattice, self._release, self.pinned, self.sides, first,
                                                               foresee_collisions,
                                                               progress and (lambda f, text: progress(0.5 * f, text)))
            if unroundable and np.any(np.asarray(unroundable) >= n_f_vars):
                raise FieldError("Rounding the translations to integers failed: they contradict each other.")
        if n >= 2 and self.integral and self.round_singularities and self.injective:
            values = x[:n_f_vars].reshape(nVc, n)[cut.F][:, :, :2]
            wrong = np.flatnonzero(branch_vertices(self.winding[0], values, self.winding[1]))
            wrong = wrong[np.isin(wrong, self.matched.sing_local_cycles)]
            if len(wrong):
                # A cone's rounded value pulls its fan alone on a fine mesh (a point costs
                # little), which then turns by the wrong angle; moving a disc with it
                # costs more but keeps the fan's shape.
                distance = cKDTree(mesh.V[wrong]).query(mesh.barycenters)[0]
                stiff = distance < _STIFF_RADIUS / self.scale
                masses = self.bundle.masses * np.where(stiff, self.stiffness, 1.0)
                A, b, reg = self._fitting(masses)
                # every rounded value stays (some were only implied by the others), and
                # so does everything further than _LOCAL_RADIUS from these cones
                held = np.unique(np.concatenate(self.stages))
                held = held[(np.abs(x[held] - np.rint(x[held])) < 1e-6) & ~np.isin(held, unroundable)]
                x = x.copy()
                x[held] = np.rint(x[held])
                near = distance < _LOCAL_RADIUS / self.scale
                outside = np.bincount(cut.F[~near].ravel(), minlength=nVc) > 0
                inside = np.flatnonzero((np.bincount(cut.F[near].ravel(), minlength=nVc) > 0) & ~outside)
                free = np.setdiff1d((inside[:, None] * n + np.arange(n)).ravel(), held)
                x = solve_for(A, self.base_C, b, x, free, reg)
                solves += 1
        left = np.zeros(self.nF, dtype=bool)
        if self.injective and reround:  # the second rounding compares attempts by it (untangle finds it itself)
            left = not_injective(self.gx, self.gy, x[:n_f_vars].reshape(nVc, n)[cut.F][:, :, :2], self.winding)
        folds = int(left.sum())
        if self.injective and (most_folds is None or folds <= most_folds):
            gradients = self.gradients
            # (nF, 2, 2): row i the target gradient of f_i
            target = np.stack([gradients[0::2, :2], gradients[1::2, :2]], axis=2)
            translations = self.conditions.translation_variables
            keep_fixed = np.unique(np.r_[np.asarray(fixed, dtype=np.int64), held, translations])
            x, left = untangle(FittingEnergy(A, b, self.base_C, masses),
                               MapGeometry(cut.F, n, self.gx, self.gy, target, self.winding), x, keep_fixed,
                               progress=progress and (lambda f, text: progress(0.5 + 0.5 * f, text)))
        return x, solves, fixed, left, folds

    def integrate(self, rounding="batch", reround=True, progress=None, foresee_collisions=True):
        """The integration, rounded and untangled as set up.

        Parameters
        ----------
        rounding : {"batch", "greedy"}
            "greedy" fixes one variable (the one nearest an integer) per solve, as
            Directional does; "batch" fixes the nearest quarter of the remaining ones per
            solve.
        reround : bool
            With ``injective`` and ``integral``: where untangling leaves a few faces
            folded (up to ``_REROUNDED_FOLDS``), the integers may allow no fold-free map at
            all; round again with one translation next to the folds at its other
            neighbouring integer (cheapest first, the choices away from the folds kept),
            and keep the map with the fewest folds. No new rounding starts once they have
            taken as many solves as the first one.
        progress : callable(fraction, text), optional
            Called while rounding (fractions up to 0.5) and untangling (from 0.5); an
            exception it raises stops the integration.
        foresee_collisions : bool
            Refuse without a solve the rounding choices whose values, as the seam lattice
            then determines them, put two cones on one grid point or a cone onto a
            boundary isoline (the same integers, fewer solves).

        Returns
        -------
        SeamlessIntegration
        """
        if rounding not in ("batch", "greedy"):
            raise SettingsError(f"The rounding must be 'batch' or 'greedy', not {rounding!r}.")
        n, n_f_vars = self.n, self.n_f_vars
        solves = 1
        self.system.rewind()  # as a new solver; the second roundings below go on from the first one's state
        x, extra, fixed, left, folds = self._integer_map(rounding, reround, progress, foresee_collisions)
        solves += extra
        if reround and self.injective and self.integral and 0 < left.sum() <= _REROUNDED_FOLDS:
            # The integers can leave no fold-free map at all (a translation rounded by half a
            # grid spacing next to a cone): round again (see ``reround``); the choices away
            # from the folds are fixed again in one solve.
            choices, released = rerounding_choices(self.mesh, self.cut, self.cut_edges, n, n_f_vars, self.solved_x,
                                                    x, left)
            kept = [(c, float(np.rint(x[c]))) for c in fixed if c not in released]
            budget = solves + extra
            for variable, value in choices:
                if solves >= budget:
                    break
                try:
                    # an attempt that folds much more than the first one before untangling
                    # would cost many times its untangling, and rarely ends with fewer folds
                    trial = self._integer_map(rounding, reround, progress, foresee_collisions,
                                              [(variable, value)] + kept, _FOLD_GROWTH * folds + _FOLD_SLACK)
                except FieldError:
                    continue
                x_again, solves_again, _, left_again, _ = trial
                solves += solves_again
                if left_again.sum() < left.sum():
                    x, left = x_again, left_again
                    if not left.any():
                        break
        return self._result(x, solves)

    def _result(self, x, solves):
        """SeamlessIntegration of the solution x ((n_vars,) float64)."""
        n, cut = self.n, self.cut
        f = x[:self.n_f_vars].reshape(self.nVc, n)
        tau = x[self.n_f_vars:].reshape(self.k_cut, n)
        residual = self.G @ (f @ self.U.T) - self.interleaved
        energy = float(np.sum(np.repeat(self.bundle.masses, 2)[:, None] * residual ** 2))

        def off_grid(variables):
            values = x[variables]
            off = variables[np.abs(values - np.rint(values)) > 1e-9]
            return len(np.unique(cut.to_original[off // n]))

        flipped = int(not_injective(self.gx, self.gy, f[cut.F][:, :, :2], self.winding).sum()) if n >= 2 else 0
        return SeamlessIntegration(cut, self.U, f, self.cut_edges, self.conditions.matching, tau, self.integral, energy,
                                   solves, off_grid(self.singular_vars), flipped, off_grid(self.boundary_vars),
                                   np.asarray(self.matched.sing_local_cycles), np.asarray(self.matched.sing_indices))


def seamless_integration(field, scale=1.0, integral=True, round_singularities=False, reduction=None,
                         rounding="batch", groups=None, lengths=False, density=None, injective=False,
                         boundary_isolines=False, reround=True, progress=None):
    """Integrate a face-based N-field into seamless functions on its cut mesh, once.

    A caller that integrates one field several times (with another rounding) keeps a
    :class:`SeamlessIntegrator` instead: the cut, the seam conditions, the factorization
    and the lattice are then built once.

    Parameters
    ----------
    field, scale, integral, round_singularities, reduction, groups, lengths, density, injective, boundary_isolines
        As for :class:`SeamlessIntegrator`.
    rounding, reround
        As for :meth:`SeamlessIntegrator.integrate`.
    progress
        As for :class:`SeamlessIntegrator` and its ``integrate``.

    Returns
    -------
    SeamlessIntegration
    """
    integrator = SeamlessIntegrator(field, scale, integral, round_singularities, reduction, groups, lengths, density,
                                    injective, boundary_isolines, progress=progress)
    return integrator.integrate(rounding, reround, progress)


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
