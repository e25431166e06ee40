"""Mirror-symmetric fields: a field that commutes with a reflection of the mesh.

The reflection ``R x = x - 2 ((x - p) . n) n`` maps every tangent space (or polygon) to
its mirror image. It reverses orientation, so in the local bases it is anti-linear: a
vector z of space f becomes ``alpha_f conj(z)`` in the mirror space, and an N-RoSy's
power ``y = z^N`` becomes ``alpha_f^N conj(y)``. A symmetric power field has one complex
unknown per pair of mirror spaces, and on a space that is its own mirror (it straddles
the plane) one real unknown: its power lies on the line ``e^(i arg(alpha^N) / 2) R``.
The smoothness energy is minimised over that real subspace.

Example: bumpy is mirror-symmetric in x: every face has its mirror image

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> mirror = core.mirror_symmetry(bundle, [0, 0, 0], [1, 0, 0])
>>> bool(np.array_equal(mirror.mirror[mirror.mirror], np.arange(bundle.n_spaces)))
True
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .errors import FieldError
from .field import CartesianField, constraint_vectors
from .linear_solvers import factorize
from .power_field import _smallest_eigenvector, connection_laplacian


@dataclass(frozen=True, eq=False)
class MirrorSymmetry:
    """The reflection's action on the units of a field (tangent spaces or polygons).

    Attributes
    ----------
    point, normal : (3,) float64, the mirror plane (unit normal).
    mirror : (nU,) int64, the mirror unit of every unit (an involution).
    factor : (nU,) complex128, alpha: ``z -> alpha conj(z)`` from a unit's basis to its mirror's.
    groups : PolygonGroups or None; units are polygons when given, tangent spaces otherwise.
    """

    point: np.ndarray
    normal: np.ndarray
    mirror: np.ndarray
    factor: np.ndarray
    groups: object = None

    def reflect_points(self, X):
        X = np.asarray(X, dtype=np.float64)
        return X - 2.0 * ((X - self.point) @ self.normal)[..., None] * self.normal

    def reflect_vectors(self, X):
        X = np.asarray(X, dtype=np.float64)
        return X - 2.0 * (X @ self.normal)[..., None] * self.normal


def mirror_symmetry(bundle, point, normal, groups=None, tolerance=None):
    """Match every tangent space (or polygon of ``groups``) with its mirror image.

    Parameters
    ----------
    bundle : TangentBundle
    point, normal : (3,) float
        A point of the mirror plane and its normal.
    groups : PolygonGroups, optional
        Match polygons (by area-weighted centroid).
    tolerance : float, optional
        Largest distance between a reflected unit and its match (default 1e-4 of the
        bounding-box diagonal).

    Returns
    -------
    MirrorSymmetry

    Raises
    ------
    FieldError
        The mesh is not symmetric about the plane.
    """
    normal = np.asarray(normal, dtype=np.float64).ravel()
    point = np.asarray(point, dtype=np.float64).ravel()
    if normal.shape != (3,) or point.shape != (3,) or not np.isfinite(normal).all() or np.linalg.norm(normal) == 0:
        raise FieldError("The mirror plane needs a finite point and a non-zero normal.")
    normal = normal / np.linalg.norm(normal)
    tolerance = 1e-4 * bundle.mesh.bounding_box_diagonal if tolerance is None else float(tolerance)
    if groups is None:
        centers, reference = bundle.sources, np.arange(bundle.n_spaces)
    else:
        w = bundle.masses
        tp = groups.triangle_polygon
        centers = np.stack([np.bincount(tp, weights=w * bundle.sources[:, k]) for k in range(3)], 1)
        centers /= np.bincount(tp, weights=w)[:, None]
        reference = groups.reference
    sym = MirrorSymmetry(point, normal, np.zeros(0, np.int64), np.zeros(0, complex), groups)
    distance, mirror = cKDTree(centers).query(sym.reflect_points(centers))
    far = distance > tolerance
    if np.any(far) or np.any(mirror[mirror] != np.arange(len(mirror))):
        raise FieldError(
            f"The mesh is not mirror-symmetric about the plane through {np.round(point, 6).tolist()} "
            f"with normal {np.round(normal, 6).tolist()}: {int(np.count_nonzero(far)) or 'some'} "
            f"{'polygons' if groups is not None else 'elements'} have no mirror image."
        )
    ref = reference
    # the space the reference's mirror image lands in; with polygons, the triangle that is
    # the mirror of the reference triangle when the triangulation is symmetric, else the
    # mirror polygon's reference (then alpha is exact only for planar polygons)
    landing, transport = reference[mirror], np.ones(len(mirror), dtype=np.complex128)
    if groups is not None:
        d, tri = cKDTree(bundle.sources).query(sym.reflect_points(bundle.sources[ref]))
        if np.all(d <= tolerance) and np.all(groups.triangle_polygon[tri] == mirror):
            landing, transport = tri, np.conj(groups.transport[tri])
    if np.any(np.einsum("ij,ij->i", sym.reflect_vectors(bundle.normals[ref]), bundle.normals[landing]) < 0.9):
        raise FieldError("Mirror images of faces point the other way: the mesh is not mirror-symmetric.")
    alpha = bundle.to_intrinsic(landing, sym.reflect_vectors(bundle.basis_x[ref]))
    alpha = transport * alpha / np.abs(alpha)
    return MirrorSymmetry(point, normal, mirror.astype(np.int64), alpha, groups)


def _realify(L):
    """Complex (n, n) Hermitian -> real (2n, 2n) symmetric on ``[Re y_0, Im y_0, Re y_1, ...]``."""
    L = L.tocoo()
    a, b, i, j = L.data.real, L.data.imag, 2 * L.row, 2 * L.col
    return sp.coo_matrix(
        (np.r_[a, -b, b, a], (np.r_[i, i, i + 1, i + 1], np.r_[j, j + 1, j, j + 1])),
        shape=(2 * L.shape[0], 2 * L.shape[1]),
    ).tocsr()


def symmetric_power_field(bundle, N, symmetry, spaces=(), vectors=None):
    """Smoothest N-RoSy (power field) that commutes with the mirror ``symmetry``.

    Without constraints each symmetric component gets its globally optimal symmetric
    field (smallest eigenvector).

    Parameters
    ----------
    bundle : TangentBundle
    N : int
    symmetry : MirrorSymmetry
        From :func:`mirror_symmetry` (with the same groups).
    spaces : (k,) int64
    vectors : (k,) complex128 or (k, 3) float64
        Hard constraints as in :func:`power_field`; their mirror images are implied. A
        constraint on a unit that is its own mirror must itself be symmetric (along or
        across the plane). Where a unit and its mirror image are both constrained, the
        constraint of the one with the smaller index is kept.

    Returns
    -------
    CartesianField
        A power field on the triangles.
    """
    N = int(N)
    groups = symmetry.groups
    L = connection_laplacian(bundle, N)
    masses = bundle.masses
    unit_of_space = np.arange(bundle.n_spaces)
    phase_of_space = np.ones(bundle.n_spaces, dtype=np.complex128)
    if groups is not None:
        E = groups.expansion(N)
        L = (E.conj().T @ L @ E).tocsr()
        masses = np.bincount(groups.triangle_polygon, weights=masses, minlength=groups.n_polygons)
        unit_of_space = groups.triangle_polygon
        phase_of_space = np.conj(groups.transport ** N)
    nU = L.shape[0]
    mirror, beta = symmetry.mirror, symmetry.factor ** N
    if mirror.shape != (nU,):
        raise FieldError("The symmetry was matched on other units (use the same polygon groups).")

    # reduction: y (complex, nU) = P x (x real)
    unit = np.arange(nU)
    rep = np.minimum(unit, mirror)
    is_self = mirror == unit
    reps = np.unique(rep)
    n_real = np.where(is_self[reps], 1, 2)
    start = np.r_[0, np.cumsum(n_real)[:-1]]
    col = np.full(nU, -1, dtype=np.int64)
    col[reps] = start
    c = col[rep]
    rows, cols, vals = [], [], []
    primary = (unit == rep) & ~is_self
    secondary = unit != rep
    # primary: y = x0 + i x1
    p = np.flatnonzero(primary)
    rows += [2 * p, 2 * p + 1]
    cols += [c[p], c[p] + 1]
    vals += [np.ones(p.size), np.ones(p.size)]
    # secondary: y = beta_rep conj(x0 + i x1)
    s = np.flatnonzero(secondary)
    b = beta[mirror[s]]
    rows += [2 * s, 2 * s, 2 * s + 1, 2 * s + 1]
    cols += [c[s], c[s] + 1, c[s], c[s] + 1]
    vals += [b.real, b.imag, b.imag, -b.real]
    # self-mirror: y = e^(i phi) t
    q = np.flatnonzero(is_self)
    line = np.exp(0.5j * np.angle(beta[q]))
    rows += [2 * q, 2 * q + 1]
    cols += [c[q], c[q]]
    vals += [line.real, line.imag]
    n_x = int(n_real.sum())
    P = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(2 * nU, n_x)).tocsr()
    Q = (P.T @ _realify(L) @ P).tocsr()
    mass_x = P.multiply(P).T @ np.repeat(masses, 2)  # diagonal of P^T M P (P's columns are orthogonal)

    # constraints, on the reduced unknowns
    x = np.zeros(n_x)
    known = np.zeros(n_x, dtype=bool)
    spaces, vectors = constraint_vectors(bundle, spaces, vectors)
    if spaces.size:
        target = (vectors / np.abs(vectors)) ** N * phase_of_space[spaces]
        u = unit_of_space[spaces]
        _, first = np.unique(u, return_index=True)  # a polygon takes its first constraint
        first = np.sort(first)
        spaces, target, u = spaces[first], target[first], u[first]
        r = rep[u]
        # every target seen from its representative, then the mean over a mirror pair
        at_rep = np.where(u == r, target, np.conj(target) * beta[r])
        line = np.exp(0.5j * np.angle(beta[r]))
        along = at_rep * np.conj(line)
        off_plane = is_self[r] & (np.abs(along.imag) > 1e-3)
        if np.any(off_plane):
            raise FieldError(
                f"The constraint on element {spaces[off_plane][0]} lies on the mirror plane but is not "
                "mirror-symmetric: it must run along or across the plane."
            )
        # where a unit and its mirror are both constrained, the representative's own wins
        order = np.lexsort((u != r, r))
        reps_used, first = np.unique(r[order], return_index=True)
        mean = at_rep[order][first]
        selfish = is_self[reps_used]
        cc = col[reps_used]
        value = np.where(selfish, (mean * np.conj(np.exp(0.5j * np.angle(beta[reps_used])))).real, mean.real)
        x[cc], known[cc] = value, True
        x[cc[~selfish] + 1], known[cc[~selfish] + 1] = mean.imag[~selfish], True

    # components of the reduced problem
    n_comp, label = connected_components(Q, directed=False)
    constrained = np.zeros(n_comp, dtype=bool)
    constrained[label[known]] = True
    free = np.flatnonzero(~known & constrained[label])
    if free.size:
        kn = np.flatnonzero(known)
        x[free] = factorize(Q[free][:, free]).solve(-(Q[free][:, kn] @ x[kn]))
    for comp in np.flatnonzero(~constrained):
        ids = np.flatnonzero(label == comp)
        x[ids] = _smallest_eigenvector(Q[ids][:, ids].tocsc(), mass_x[ids])
    yr = P @ x
    y = yr[0::2] + 1j * yr[1::2]
    if groups is not None:
        y = groups.expansion(N) @ y
    return CartesianField(bundle, N, "power", y)
