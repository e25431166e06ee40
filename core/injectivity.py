"""Removing fold-overs from a seamless map with its integer data kept.

A seamless integration ``(f0, f1)`` can fold: on some faces the map turns clockwise
(``det J < 0``), and the integer isolines there overlap. :func:`untangle` moves the
function values near the folds, with every translation, every fixed (rounded) value and
every seam condition kept exactly, until each face turns counter-clockwise. It minimises
the integration's fitting energy plus a penalty ``w * sum_f c_f max(0, eps tau_f - det_f)^2``
(``tau_f`` the target map's determinant, ``c_f = area_f / tau_f``) by Gauss-Newton steps
with a growing weight ``w``, on the variables of a few rings of faces around the folds
(the rest of the map stays as it is); the region grows when that is not enough. Once no
face folds, a few steps with a log barrier in place of the penalty give back fitting
energy. Faces that cannot be unfolded (e.g. all corners pinned by rounded values) are
reported, and the others are untangled without them.

Every face turning counter-clockwise is not enough: around a vertex the faces can wrap
twice (their angles in the map add up to 4 pi, a branch point), and the quads there
overlap just as at a fold. Such vertices count as folds. Where unfolding leaves them, a
second phase adds the penalty ``w * sum_f area_f / |T_f|^2 max(0, rho |T_f|^2 - <T_f, J_f>)^2``
on the faces around them, which keeps each face's Jacobian J_f within about a quarter
turn of its target T_f (``<T_f, J_f>`` is linear in the values); a double wrap must break
that somewhere. The iterate with the fewest faces left is kept.
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .errors import SingularSystemError
from .linear_solvers import ConstrainedSolver, lu, regularizer

_MAX_PENALTY = 1e6  # the fold penalty's weight grows fourfold per step up to this


def face_gradients(G, F):
    """(nF, 3) x and (nF, 3) y coefficients of the per-face gradient of a corner function.

    G : (2 nF, nV) sparse gradient matrix (rows 2f, 2f+1: x and y in face f's frame).
    F : (nF, 3) int64 corners.
    """
    G = sp.csr_matrix(G)
    f = np.arange(len(F))
    gx = np.asarray(G[np.repeat(2 * f, 3), F.ravel()]).reshape(-1, 3)
    gy = np.asarray(G[np.repeat(2 * f + 1, 3), F.ravel()]).reshape(-1, 3)
    return gx, gy


def folded(det):
    """(nF,) bool: faces that turn clockwise or collapse (det within rounding noise of 0)."""
    return det <= 1e-8 * np.median(np.abs(det))


def _jacobian(gx, gy, values):
    """(nF, 2) d/dx and (nF, 2) d/dy of the map (f0, f1) per face, in the face's frame."""
    return np.einsum("fk,fki->fi", gx, values), np.einsum("fk,fki->fi", gy, values)


def branch_vertices(F, values, check):
    """(nV,) bool: checked vertices where the faces around wrap a wrong number of times.

    F : (nF, 3) int64 vertex of every corner (the original vertex, so that faces on both
    sides of a cut add up; valid where the cut's transitions are rotations).
    values : (nF, 3, 2) the map at the corners; check : (nV,) bool vertices whose angles
    must add up to 2 pi, or (nV,) float64 the angle each must add up to (nan: unchecked;
    2 pi (1 - k / N) at a cone of index k / N).
    """
    check = np.asarray(check)
    expected = np.where(check, 2 * np.pi, np.nan) if check.dtype == bool else check.astype(np.float64)
    total = angle_sums(F, values, len(expected))
    with np.errstate(invalid="ignore"):
        return np.abs(total - expected) > np.pi  # False where unchecked (nan)


def angle_sums(F, values, n_vertices):
    """(n_vertices,) float64 the sum of the (unsigned) corner angles of the map around
    every vertex: F (nF, 3) int64 the vertex of every corner, values (nF, 3, 2) the map
    at the corners."""
    angles = np.empty(F.shape)
    for k in range(3):
        u = values[:, (k + 1) % 3] - values[:, k]
        v = values[:, (k + 2) % 3] - values[:, k]
        angles[:, k] = np.arctan2(np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]), np.einsum("fi,fi->f", u, v))
    return np.bincount(F.ravel(), angles.ravel(), minlength=n_vertices)


def not_injective(gx, gy, values, winding=None, reference=None):
    """(nF,) bool faces where the map is not locally injective: they fold or collapse
    (det at most 1e-8 ``reference``, by default the median |det|), or they touch a vertex
    where the faces wrap a wrong number of times.

    gx, gy : (nF, 3) gradient coefficients; values : (nF, 3, 2) the map at the corners;
    winding : ((nF, 3) int64, (nV,) bool or float64), optional, the vertex of every corner
    and the vertices to check, or the angle each must turn by (:func:`branch_vertices`).
    """
    det = jacobian_determinants(gx, gy, values)
    bad = folded(det) if reference is None else det <= 1e-8 * reference
    return bad | _around_branch_points(values, winding)


def _around_branch_points(values, winding):
    """(nF,) bool faces that touch a vertex where the faces wrap wrongly (none without
    ``winding``)."""
    if winding is None:
        return np.zeros(len(values), dtype=bool)
    corner_vertex, check = winding
    return branch_vertices(corner_vertex, values, check)[corner_vertex].any(axis=1)


def jacobian_determinants(gx, gy, values):
    """(nF,) det of the map's Jacobian per face.

    gx, gy : (nF, 3) gradient coefficients; values : (nF, 3, 2) the map at the corners.
    """
    a, b = _jacobian(gx, gy, values)
    return a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1]


@dataclass(frozen=True, eq=False)
class FittingEnergy:
    """The energy a map is fitted by, ``x^T A x / 2 - b^T x``, the linear constraints
    ``C x = C x0`` that must keep holding, and the face masses it weighs faces by.

    Attributes
    ----------
    A : (m, m) sparse
    b : (m,) float64
    C : (r, m) sparse
    masses : (nF,) float64
    """

    A: object
    b: np.ndarray
    C: object
    masses: np.ndarray


@dataclass(frozen=True, eq=False)
class MapGeometry:
    """How a map's variables lie on the cut mesh.

    Attributes
    ----------
    F : (nF, 3) int64
        Cut faces; ``x[w * n + i]`` is function i at cut vertex w (i < 2 are the map).
    n : int
        Functions per vertex (>= 2).
    gx, gy : (nF, 3) float64
        From :func:`face_gradients`.
    target : (nF, 2, 2) float64
        The target Jacobian per face (row i: gradient of f_i).
    winding : ((nF, 3) int64, (nV,) bool or float64), optional
        The vertex of every corner on the uncut surface and the vertices whose faces must
        wrap once, or the angle each must turn by (:func:`branch_vertices`).
    """

    F: np.ndarray
    n: int
    gx: np.ndarray
    gy: np.ndarray
    target: np.ndarray
    winding: tuple = None

    @property
    def var(self):
        """(nF, 3, 2) int64 the map variables of every corner."""
        return self.F[:, :, None] * self.n + np.arange(2)


def untangle(energy, geometry, x, fixed, margin=0.01, rings=2, max_rings=8, max_iterations=40, progress=None):
    """Fold-free version of a constrained least-squares solution.

    Parameters
    ----------
    energy : FittingEnergy
    geometry : MapGeometry
    x : (m,) float64
        The current solution (the variables past the map's may be anything).
    fixed : (k,) int64
        Variables that must not change.
    margin : float
        The penalty pushes det above ``margin * det(target)``.
    rings, max_rings : int
        Rings of faces around the folds that may move: ``rings`` first, doubled while
        folds are left, up to ``max_rings``.
    max_iterations : int
        Penalty steps per region.
    progress : callable(fraction, text), optional

    Returns
    -------
    x : (m,) float64
    flipped : (nF,) bool
        Faces still folded or around a branch point (all False on success).
    """
    F, n, gx, gy, target, winding = (geometry.F, geometry.n, geometry.gx, geometry.gy, geometry.target,
                                     geometry.winding)
    x = np.array(x, dtype=np.float64)
    nF, m = len(F), len(x)
    target_det = target[:, 0, 0] * target[:, 1, 1] - target[:, 0, 1] * target[:, 1, 0]
    tau = np.maximum(np.abs(target_det), 1e-3 * np.mean(np.abs(target_det)))
    movable = np.ones(m, dtype=bool)
    movable[np.asarray(fixed, dtype=np.int64)] = False
    var = geometry.var
    report = progress or (lambda fraction, text: None)
    energy = FittingEnergy(sp.csr_matrix(energy.A), energy.b, sp.csr_matrix(energy.C), energy.masses)

    reference = np.median(np.abs(jacobian_determinants(gx, gy, x[var])))

    def run(x, ignored):
        """Untangle every folded face but the ignored ones; returns x and the faces left."""
        flipped = not_injective(gx, gy, x[var], winding)
        start = int(flipped.sum())
        size, previous = rings, None
        while (flipped & ~ignored).any():
            region = _grow(surface, flipped & ~ignored, size, surface.max() + 1)
            if previous is not None and np.array_equal(region, previous) or size > max_rings:
                break  # the region has filled the folds' components, or is large enough
            previous = region
            # free: map variables of cut vertices whose faces all lie in the region
            outside = np.zeros(n_vertices, dtype=bool)
            outside[F[~region].ravel()] = True
            free = np.zeros(m, dtype=bool)
            inner_vertices = np.flatnonzero(~outside)
            free[(inner_vertices[:, None] * n + np.arange(n)).ravel()] = True
            free &= movable
            faces = np.flatnonzero(region & ~ignored)
            trial = _solve_region(energy, geometry, x, free, faces, tau, margin, max_iterations,
                                  _region_checks(gx, gy, var, surface, winding, reference, faces))
            left = not_injective(gx, gy, trial[var], winding)
            if (left & ~ignored).sum() < (flipped & ~ignored).sum():
                x, flipped = trial, left
            report(1.0 - flipped.sum() / max(start, 1), f"{int(flipped.sum())} folded faces left")
            size *= 2
        return x, flipped

    n_vertices = F.max() + 1
    # regions grow across the cut (by original vertices): the copies of a cut vertex are
    # tied by the seam conditions, so one copy can move only with the others
    surface = F if winding is None else winding[0]
    untangled, flipped = run(x, np.zeros(nF, dtype=bool))
    if flipped.any():
        # Faces that cannot be unfolded (e.g. all corners pinned by rounded values) would
        # drag their neighbours under an ever stiffer penalty: leave them out and start over.
        second, left = run(x, flipped)
        if left.sum() <= flipped.sum():
            untangled, flipped = second, left
    return untangled, flipped


def _region_checks(gx, gy, var, surface, winding, reference, faces):
    """:func:`not_injective` for the chosen faces ((k,) int64) alone: (y -> (k,) bool not
    injective, y -> (k,) bool within a ring of a branch point). They are computed on the
    faces within two vertex rings of the chosen ones, by the vertices of the uncut
    surface, so that every fan they look at is whole (also across the cut).

    var : (nF, 3, 2) int64 the map variables of every corner; surface : (nF, 3) int64 the
    vertex of every corner on the uncut surface; winding, reference as for
    :func:`not_injective`.
    """
    n_vertices = len(winding[1]) if winding is not None else surface.max() + 1  # loose vertices count too
    chosen = np.zeros(len(surface), dtype=bool)
    chosen[faces] = True
    ring = _grow(surface, chosen, 1, n_vertices)
    near = np.flatnonzero(_grow(surface, ring, 1, n_vertices))
    whole = np.zeros(n_vertices, dtype=bool)  # vertices whose fans lie within ``near``
    whole[surface[ring].ravel()] = True
    surface_near, corners = surface[near], surface[faces]

    def branch_points(y):
        if winding is None:
            return np.zeros(n_vertices, dtype=bool)
        return branch_vertices(surface_near, y[var[near]], winding[1]) & whole

    def bad(y):
        det = jacobian_determinants(gx[faces], gy[faces], y[var[faces]])
        return (det <= 1e-8 * reference) | branch_points(y)[corners].any(axis=1)

    def wrapping(y):
        touched = np.zeros(n_vertices, dtype=bool)
        touched[surface_near[branch_points(y)[surface_near].any(axis=1)].ravel()] = True
        return touched[corners].any(axis=1)

    return bad, wrapping


def _null_space_projector(C):
    """v -> v minus its component in the row space of C: a stiff penalty leaves the KKT
    solve slightly off the constraints, and the seams must stay exact. C C^T may be
    singular (redundant rows): a regularised factorization (made once) with refinement
    gives the projection."""
    if C.shape[0] == 0:
        return lambda v: v
    M = (C @ C.T).tocsc()
    factor = lu(M + regularizer(M) * sp.identity(M.shape[0], format="csc"), permc_spec="MMD_AT_PLUS_A")

    def project(v):
        rhs = C @ v
        y = np.zeros(M.shape[0])
        for _ in range(20):
            r = rhs - M @ y
            if np.abs(r).max() <= 1e-15 * max(np.abs(rhs).max(), 1e-300):
                break
            y += factor.solve(r)
        return v - C.T @ y

    return project


def _grow(F, faces, rings, n_vertices):
    """(nF,) bool: the faces within ``rings`` vertex rings of the chosen faces."""
    region = faces.copy()
    for _ in range(rings):
        touched = np.zeros(n_vertices, dtype=bool)
        touched[F[region].ravel()] = True
        region = touched[F].any(axis=1)
    return region


def _solve_region(energy, geometry, x, free, faces, tau, margin, max_iterations, checks, relax_iterations=8,
                  rho=0.1):
    """Newton-type steps on the free variables ((m,) bool) for the faces ``faces`` (the
    ones that can change and count): growing penalties until the map is locally injective
    there (``bad(y)``, (k,) bool per face, all False), then a few steps with a barrier
    instead, which give back fitting energy while no face folds. The quarter-turn penalty
    holds on the faces that ``wrapping(y)`` ((k,) bool) has marked at any step (around
    branch points). ``checks``: (bad, wrapping) from :func:`_region_checks`; ``tau``
    (nF,) the target determinants' sizes."""
    # One optimizer, long as a whole: its terms, steps and line search below are closures
    # over the region's arrays, which split apart would each take a dozen of them.
    A, b, C, masses = energy.A, energy.b, energy.C, energy.masses
    var, gx, gy, target = geometry.var, geometry.gx, geometry.gy, geometry.target
    bad, wrapping = checks
    z = np.flatnonzero(free)
    if z.size == 0:
        return x
    local = np.full(len(x), -1, dtype=np.int64)
    local[z] = np.arange(z.size)
    Azz = A[z][:, z]
    # the energy as a function of the free variables (A is symmetric): the rest stays put
    held = x.copy()
    held[z] = 0.0
    linear = (A @ held)[z] - b[z]
    rows = np.unique(C[:, z].nonzero()[0])
    Cz = C[rows][:, z]
    onto_constraints = _null_space_projector(Cz)
    face_vars = local[var[faces]].reshape(-1, 6)  # (nR, 6) local ids, -1 when not free
    gxr, gyr = gx[faces], gy[faces]
    eps = margin * tau[faces]
    c = masses[faces] / tau[faces]
    # <T, J> = sum over the corners of (gx t_i,x + gy t_i,y) f_i: constant derivatives
    T = target[faces]
    alignment_grad = (gxr[:, :, None] * T[:, None, :, 0] + gyr[:, :, None] * T[:, None, :, 1]).reshape(-1, 6)
    t2 = np.einsum("fij,fij->f", T, T)
    turning = np.zeros(len(faces), dtype=bool)

    def determinant_terms(y):
        a, bb = _jacobian(gxr, gyr, y[var[faces]])
        det = a[:, 0] * bb[:, 1] - bb[:, 0] * a[:, 1]
        d0 = gxr * bb[:, 1:2] - gyr * a[:, 1:2]  # d det / d f0 at the corners
        d1 = a[:, 0:1] * gyr - bb[:, 0:1] * gxr  # d det / d f1
        return det, np.stack([d0, d1], axis=2).reshape(-1, 6)

    def alignment(y):
        return np.einsum("fk,fk->f", alignment_grad, y[var[faces]].reshape(-1, 6))

    def penalty(y, w):
        """Per face: value, and first and (Gauss-Newton) second derivatives along the
        det and alignment directions: ((value), [(first, second, direction)])."""
        det, det_grad = determinant_terms(y)
        short = np.maximum(eps - det, 0.0)
        turned = np.maximum(rho * t2 - alignment(y), 0.0)
        c_align = np.where(turning, masses[faces] / np.maximum(t2, 1e-300), 0.0)
        value = w * c * short ** 2 + w * c_align * turned ** 2
        return value, [(-2 * w * c * short, 2 * w * c * (short > 0), det_grad),
                       (-2 * w * c_align * turned, 2 * w * c_align * (turned > 0), alignment_grad)]

    def barrier(y, w):
        det, det_grad = determinant_terms(y)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.log(np.where(det > 0, det, np.nan) / eps)
        low = det < eps
        value = np.where(det > 0, np.where(low, w * c * r ** 2, 0.0), np.inf)
        first = np.where(low, 2 * w * c * r / det, 0.0)
        second = np.where(low, 2 * w * c * (1 - r) / det ** 2, 0.0)
        return value, [(np.nan_to_num(first), np.nan_to_num(second), det_grad)]

    def objective(y, term, w):
        yz = y[z]
        return 0.5 * yz @ (Azz @ yz) + linear @ yz + term(y, w)[0].sum()

    def step(y, term, w):
        _, parts = term(y, w)
        g = Azz @ y[z] + linear
        ids = face_vars
        ok = ids >= 0
        ia = np.where(ok, ids, 0)
        H = Azz
        for first, second, grad in parts:
            np.add.at(g, ids[ok], (first[:, None] * grad)[ok])
            ga = np.where(ok, grad, 0.0)
            H_vals = second[:, None, None] * ga[:, :, None] * ga[:, None, :]
            H = H + sp.csr_matrix((H_vals.ravel(), (np.repeat(ia, 6, axis=1).ravel(), np.tile(ia, (1, 6)).ravel())),
                                  shape=(z.size, z.size))
        H = H.tocsr()
        try:  # the solver factorizes at its first solve
            solution = ConstrainedSolver(H, Cz, -g, np.zeros(Cz.shape[0]), regularizer(H)).solve()
        except SingularSystemError:  # no step (see line_search)
            return np.full(len(y), np.nan)
        full = np.zeros(len(y))
        full[z] = onto_constraints(solution)
        return full

    def line_search(y, direction, term, w):
        phi = objective(y, term, w)
        if not np.all(np.isfinite(direction)):
            return y  # a singular system (nothing holds part of the region in place)
        t = 1.0
        with np.errstate(over="ignore", invalid="ignore"):
            while t > 1e-4:
                trial = y + t * direction
                if objective(trial, term, w) <= phi:  # False for overflow (nan)
                    return trial
                t *= 0.5
        return y

    best, fewest = x, int(bad(x).sum())
    for wrapped_phase in (False, True):
        # first unfold; then, where faces wrap twice, turn them back towards their targets
        if wrapped_phase:
            turning |= wrapping(x)
            if not turning.any():
                break
        w = 1.0
        for _ in range(max_iterations):
            if fewest == 0 or not wrapped_phase and np.all(determinant_terms(x)[0] > 0):
                break
            moved = line_search(x, step(x, penalty, w), penalty, w)
            if moved is x and w == _MAX_PENALTY:
                break  # stuck at the stiffest penalty: every further step would be the same
            x, w = moved, min(4.0 * w, _MAX_PENALTY)
            left = int(bad(x).sum())
            if left < fewest:
                best, fewest = x, left
            if wrapped_phase:
                turning |= wrapping(x)
    x = best
    if np.all(determinant_terms(x)[0] > 0):
        for _ in range(relax_iterations):
            x = line_search(x, step(x, barrier, 1.0), barrier, 1.0)
    return x
