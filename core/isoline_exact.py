"""Exact arithmetic for the isoline mesher: the function values of a seamless
integration as exact rationals (equal across the cut by construction), and the exact
predicates on points of the parameter plane that decide the arrangement's topology
(a float filter first, ``Fraction`` where it cannot decide).
"""

from fractions import Fraction
from math import gcd

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .errors import FieldError


def exact_values(integration, mesh, resolution):
    """Exact function values of every cut vertex: ((nVc, n) integer numerators, common denominator).

    The copies of a vertex along the cut are tied by the seam transitions
    f(w_g) = A f(w_f) + A tau (A = Q^-1, integer): every copy is written as R f(root) + t
    through the copy of least index, by rounds over the links (the links in numpy), and
    the root's value is its float snapped to 1 / 2^resolution, except around a cone,
    whose loop of transitions does not close (R f + t = R' f + t' for two paths): there
    it is the loop's exact rational fixed point. Every other vertex is snapped alone."""
    cut = integration.cut
    n = integration.functions.shape[1]
    U = integration.reduction
    U_pinv = np.linalg.pinv(U)
    N = U.shape[0]
    nVc = len(cut.V)
    tau = np.rint(integration.translations).astype(np.int64)
    if np.abs(integration.translations - tau).max(initial=0) > 1e-6:
        raise FieldError("Meshing needs a fully seamless integration (integer translations).")
    matching = np.asarray(integration.cut_matching, dtype=np.int64)
    shifts, which = np.unique(matching, return_inverse=True)
    Qs, As = [], []
    for m in shifts.tolist():
        P = np.zeros((N, N))
        P[np.arange(N), (np.arange(N) + m) % N] = 1.0
        Q = np.rint(U_pinv @ P @ U).astype(np.int64)
        Qs.append(Q)
        As.append(np.rint(np.linalg.inv(Q)).astype(np.int64))
    Q = np.asarray(Qs, dtype=np.int64).reshape(-1, n, n)[which]
    A = np.asarray(As, dtype=np.int64).reshape(-1, n, n)[which]
    edges = np.asarray(integration.cut_edges, dtype=np.int64)
    f_face, g_face = mesh.EF[edges, 0], mesh.EF[edges, 1]
    ends = []
    for end in (0, 1):
        p = mesh.EV[edges, end]
        ends.append((cut.F[f_face, np.argmax(mesh.F[f_face] == p[:, None], axis=1)],
                     cut.F[g_face, np.argmax(mesh.F[g_face] == p[:, None], axis=1)]))
    wf = np.concatenate([ends[0][0], ends[1][0]])
    wg = np.concatenate([ends[0][1], ends[1][1]])
    At = np.einsum("eij,ej->ei", A, tau)
    # directed links x -> y with f(y) = M f(x) + s, both ways across every cut edge end
    M = np.concatenate([A, A, Q, Q])
    shift = np.concatenate([At, At, -np.einsum("eij,ej->ei", Q, At), -np.einsum("eij,ej->ei", Q, At)])
    src, dst = np.concatenate([wf, wg]), np.concatenate([wg, wf])
    apart = src != dst
    M, shift, src, dst = M[apart], shift[apart], src[apart], dst[apart]

    _, group = connected_components(sp.coo_matrix((np.ones(len(src)), (src, dst)), shape=(nVc, nVc)),
                                    directed=False)
    linked = np.zeros(nVc, dtype=bool)
    linked[src] = True
    root = np.full(group.max(initial=-1) + 1, nVc, dtype=np.int64)
    np.minimum.at(root, group[linked], np.flatnonzero(linked))
    R = np.zeros((nVc, n, n), dtype=np.int64)
    t = np.zeros((nVc, n), dtype=np.int64)
    known = ~linked
    roots = root[group[linked]]
    known[roots] = True
    R[roots] = np.eye(n, dtype=np.int64)
    while True:
        step = np.flatnonzero(known[src] & ~known[dst])
        if not len(step):
            break
        _, first = np.unique(dst[step], return_index=True)
        step = step[first]
        x, y = src[step], dst[step]
        R[y] = np.einsum("eij,ejk->eik", M[step], R[x])
        t[y] = np.einsum("eij,ej->ei", M[step], t[x]) + shift[step]
        known[y] = True
    # links that do not close: the loops around cones
    R_path = np.einsum("eij,ejk->eik", M, R[src])
    t_path = np.einsum("eij,ej->ei", M, t[src]) + shift
    open_ = np.flatnonzero(np.any(R_path != R[dst], axis=(1, 2)) | np.any(t_path != t[dst], axis=1))

    scale = 1 << resolution
    snapped = np.rint(integration.functions * scale).astype(np.int64)  # numerators over scale
    values = snapped.copy()
    rooted = np.flatnonzero(linked)
    values[rooted] = np.einsum("vij,vj->vi", R[rooted], snapped[root[group[rooted]]]) + scale * t[rooted]
    exact = [None] * nVc
    for g in np.unique(group[dst[open_]]).tolist():
        w = int(root[g])
        members = np.flatnonzero(group == g)
        transform = {int(y): (R[y], t[y]) for y in members}
        closing = [(int(dst[e]), (R_path[e], t_path[e])) for e in open_[group[dst[open_]] == g]]
        value = _root_value(integration.functions[w], transform, closing, n, scale)
        for y in members.tolist():
            exact[y] = [sum(int(R[y, i, j]) * value[j] for j in range(n)) + int(t[y, i]) for i in range(n)]
    return _common_denominator(exact, values, scale)


def _common_denominator(linked, snapped, scale):
    """Exact values as integer numerators over one denominator D.

    linked : list of n Fractions (or None) per cut vertex; the others are ``snapped``
    ((nVc, n) int64 numerators over ``scale``). Returns ((nVc, n) int64 or object array
    of numerators, D).
    """
    D = scale
    for v in linked:
        if v is not None:
            for x in v:
                D = D * x.denominator // gcd(D, x.denominator)
    numerators = snapped.astype(object) * (D // scale)
    for w, v in enumerate(linked):
        if v is not None:
            numerators[w] = [x.numerator * (D // x.denominator) for x in v]
    if np.abs(numerators).max(initial=0) < 2 ** 52:  # family sums of a few of them stay exact in int64
        numerators = numerators.astype(np.int64)
    return numerators, D


def _root_value(floats, transform, closing, n, scale):
    """Exact value of a root cut vertex: snapped, or for a singular vertex the exact fixed
    point of the transform around it."""
    for y, (R2, t2) in closing:
        R1, t1 = transform[y]
        # R1 r + t1 = R2 r + t2  ->  (R1 - R2) r = t2 - t1
        D = R1 - R2
        if np.any(D):
            rows = [[Fraction(int(D[i, j])) for j in range(n)] + [Fraction(int(t2[i] - t1[i]))] for i in range(n)]
            solution = _solve_exact(rows, n)
            if solution is not None:
                return solution
    return [Fraction(int(round(x * scale)), scale) for x in floats]


def _solve_exact(rows, n):
    """Gauss-Jordan on an augmented n x (n+1) Fraction matrix; None if singular."""
    rows = [r[:] for r in rows]
    for c in range(n):
        pivot = next((r for r in range(c, n) if rows[r][c] != 0), None)
        if pivot is None:
            return None
        rows[c], rows[pivot] = rows[pivot], rows[c]
        p = rows[c][c]
        rows[c] = [x / p for x in rows[c]]
        for r in range(n):
            if r != c and rows[r][c] != 0:
                k = rows[r][c]
                rows[r] = [a - k * b for a, b in zip(rows[r], rows[c])]
    return [rows[i][n] for i in range(n)]


def cross(o, a, b):
    """The z component of (a - o) x (b - o), for 2-vectors (floats or Fractions)."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


FLOAT_FILTER = 1e-12  # far above the rounding error of float products of coordinates in [0, 1]


def _half(o, p, fo, fp):
    """0 for directions o->p in the upper half plane (or along +x), 1 otherwise; exact."""
    fdy = fp[1] - fo[1]
    if abs(fdy) > FLOAT_FILTER:
        return int(fdy < 0)
    if p[1] != o[1]:
        return int(p[1] < o[1])
    return int(not p[0] > o[0])


def angle_cmp(o, a, b, fo, fa, fb):
    """Order directions o->a and o->b counter-clockwise from the positive x axis, exactly.

    A filtered predicate: the float copies (fo, fa, fb) decide where their values are far
    from the decision boundary; otherwise the exact rationals (o, a, b) decide."""
    ha, hb = _half(o, a, fo, fa), _half(o, b, fo, fb)
    if ha != hb:
        return ha - hb
    approx = (fa[0] - fo[0]) * (fb[1] - fo[1]) - (fa[1] - fo[1]) * (fb[0] - fo[0])
    if approx > FLOAT_FILTER:
        return -1
    if approx < -FLOAT_FILTER:
        return 1
    c = (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    return -1 if c > 0 else (1 if c < 0 else 0)


def along(points, P, d):
    """Points of a segment from P in direction d (barycentric Fractions), in order: by
    their float projections, exactly when two of them are too close to tell apart."""
    fd = (float(d[0]), float(d[1]))
    fP = (float(P[1]), float(P[2]))
    keyed = sorted(((float(b[1]) - fP[0]) * fd[0] + (float(b[2]) - fP[1]) * fd[1], b) for b in points)
    if all(k2 - k1 > FLOAT_FILTER for (k1, _), (k2, _) in zip(keyed[:-1], keyed[1:])):
        return [b for _, b in keyed]
    return sorted(points, key=lambda b: (b[1] - P[1]) * d[0] + (b[2] - P[2]) * d[1])


def crossing(g1, c1, g2, c2):
    """Barycentric point where g1 = c1 and g2 = c2 (linear in the triangle), or None.

    g1, g2 : 3 Python ints (corner values); c1, c2 : ints on the same scale. Cramer's rule
    in integers."""
    # b0 + b1 + b2 = 1; sum b_k g1_k = c1; sum b_k g2_k = c2
    m = [[1, 1, 1], list(g1), list(g2)]
    rhs = [1, c1, c2]
    det = _det3(m)
    if det == 0:
        return None
    out = []
    for k in range(3):
        mk = [row[:] for row in m]
        for r in range(3):
            mk[r][k] = rhs[r]
        out.append(Fraction(_det3(mk), det))
    return tuple(out)


def _det3(m):
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
