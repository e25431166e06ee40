"""Polygonal meshes from the integer isolines of a seamless N-function.

Every triangle holds straight pieces of the integer isolines of each line family
(the functions ``c . f``, one per pair of opposite rows of the reduction). Their
arrangement is computed in exact rational arithmetic (Python ``Fraction``): function
values are exact rationals, equal across the cut by construction (integer
permutations and translations), so no floating-point predicate decides topology.
Points are identified globally by canonical keys (a mesh vertex; a parameter on a
mesh edge; a point inside one triangle). The arrangement's cells are merged across
triangle edges into the polygons of the output mesh, whose vertices are the points
where isolines of different families cross (and where isolines meet the boundary).
"""

from dataclasses import dataclass
from fractions import Fraction
from functools import cmp_to_key
from math import gcd

import numpy as np

from .errors import FieldError
from .injectivity import angle_sums


@dataclass(frozen=True, eq=False)
class IsolineMesh:
    """A polygon mesh.

    Attributes
    ----------
    V : (nV, 3) float64
    faces : list of (k,) int64 arrays, counter-clockwise seen from outside.
    vertex_face : (nV,) int64        input triangle each output vertex lies in (or on).
    vertex_barycentric : (nV, 3) float64 its barycentric coordinates there.
    n_open_regions : int             regions that did not close into a single polygon.
    """

    V: np.ndarray
    faces: list
    vertex_face: np.ndarray
    vertex_barycentric: np.ndarray
    n_open_regions: int

    @property
    def face_degrees(self):
        return np.array([len(f) for f in self.faces], dtype=np.int64)


def line_families(reduction):
    """(L, n) int64 coefficient rows of the distinct line families (rows of the reduction
    up to sign)."""
    U = np.asarray(reduction, dtype=float)
    rows = []
    for r in np.rint(U).astype(np.int64):
        if not np.any(r):
            continue
        if not any(np.array_equal(r, q) or np.array_equal(r, -q) for q in rows):
            rows.append(r)
    if not np.allclose(U, np.rint(U)):
        raise FieldError("Meshing needs an integer linear reduction.")
    return np.array(rows, dtype=np.int64)


def _exact_values(integration, mesh, singular_vertices, resolution):
    """Exact function values of every cut vertex: ((nVc, n) integer numerators, common denominator)."""
    cut = integration.cut
    n = integration.functions.shape[1]
    U = integration.reduction
    U_pinv = np.linalg.pinv(U)
    N = U.shape[0]
    tau = np.rint(integration.translations).astype(np.int64)
    if np.abs(integration.translations - tau).max(initial=0) > 1e-6:
        raise FieldError("Meshing needs a fully seamless integration (integer translations).")
    # links between cut vertices across every cut edge: f(w_g) = A f(w_f) + A tau, A = Q^-1
    links = {}
    combed_shift = integration.cut_matching
    for i, e in enumerate(integration.cut_edges):
        m = int(combed_shift[i])
        P = np.zeros((N, N))
        P[np.arange(N), (np.arange(N) + m) % N] = 1.0
        Q = np.rint(U_pinv @ P @ U).astype(np.int64)
        A = np.rint(np.linalg.inv(Q)).astype(np.int64)
        t = A @ tau[i]
        f_face, g_face = mesh.EF[e]
        for p in mesh.EV[e]:
            wf = cut.F[f_face, list(mesh.F[f_face]).index(p)]
            wg = cut.F[g_face, list(mesh.F[g_face]).index(p)]
            if wf == wg:
                continue
            Ainv = Q  # the inverse of A = Q^-1
            links.setdefault(wf, []).append((wg, A, t))
            links.setdefault(wg, []).append((wf, Ainv, -(Ainv @ t)))
    scale = 1 << resolution
    values = [None] * len(cut.V)
    singular = set(int(v) for v in singular_vertices)
    for w in range(len(cut.V)):
        if values[w] is not None or w not in links:
            continue
        # transforms of every cut vertex of this original vertex from the root w
        transform = {w: (np.eye(n, dtype=np.int64), np.zeros(n, dtype=np.int64))}
        stack, closing = [w], []
        while stack:
            x = stack.pop()
            R, t = transform[x]
            for y, A, s in links[x]:
                candidate = (A @ R, A @ t + s)
                if y not in transform:
                    transform[y] = candidate
                    stack.append(y)
                else:
                    closing.append((y, candidate))
        root = _root_value(integration.functions[w], transform, closing, n, scale,
                           int(cut.to_original[w]) in singular)
        for y, (R, t) in transform.items():
            values[y] = [sum(int(R[i, j]) * root[j] for j in range(n)) + int(t[i]) for i in range(n)]
    return _common_denominator(values, integration.functions, scale)


def _common_denominator(linked, floats, scale):
    """Exact values as integer numerators over one denominator D.

    linked : list of n Fractions (or None) per cut vertex; the others are the floats
    snapped to ``1 / scale``. Returns ((nVc, n) int64 or object array of numerators, D).
    """
    D = scale
    for v in linked:
        if v is not None:
            for x in v:
                D = D * x.denominator // gcd(D, x.denominator)
    numerators = np.rint(floats * scale).astype(np.int64).astype(object) * (D // scale)
    for w, v in enumerate(linked):
        if v is not None:
            numerators[w] = [x.numerator * (D // x.denominator) for x in v]
    if np.abs(numerators).max(initial=0) < 2 ** 52:  # family sums of a few of them stay exact in int64
        numerators = numerators.astype(np.int64)
    return numerators, D


def _root_value(floats, transform, closing, n, scale, singular):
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


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def mesh_isolines(integration, mesh, singular_vertices=()):
    """Polygon mesh of the integer isolines of a fully seamless integration.

    Parameters
    ----------
    integration : SeamlessIntegration (integral)
    mesh : TriMesh, the integrated (uncut) mesh.
    singular_vertices : (k,) int64, the field's singular vertices.

    Returns
    -------
    IsolineMesh
    """
    families = line_families(integration.reduction)
    numerators, D = _exact_values(integration, mesh, singular_vertices, resolution=24)
    cut = integration.cut
    F, Fo = cut.F, mesh.F
    EV = mesh.EV
    edge_of = {(min(a, b), max(a, b)): e for e, (a, b) in enumerate(EV)}

    keys = {}            # canonical key -> output point id
    point_face, point_bary = [], []

    def point_id(t, bary):
        # keys hold numerators and denominators (Fractions are kept in lowest terms):
        # hashing a Fraction costs a modular inverse
        zeros = [k for k in range(3) if not bary[k]]
        if len(zeros) == 2:
            k = 3 - sum(zeros)
            key = ("v", int(Fo[t, k]))
        elif len(zeros) == 1:
            k0 = (zeros[0] + 1) % 3
            k1 = (zeros[0] + 2) % 3
            a, b = int(Fo[t, k0]), int(Fo[t, k1])
            s = bary[k1] if a < b else bary[k0]
            key = ("e", edge_of[(min(a, b), max(a, b))], s.numerator, s.denominator)
        else:
            key = ("f", t, bary[0].numerator, bary[0].denominator, bary[1].numerator, bary[1].denominator)
        pid = keys.get(key)
        if pid is None:
            pid = len(point_face)
            keys[key] = pid
            point_face.append(t)
            point_bary.append([float(b) for b in bary])
        return pid, key

    # per triangle: cells of the arrangement, as cycles of (point id) with the kind of each edge
    piece_owner = {}     # undirected non-isoline piece on a mesh edge -> list of cell ids
    cells = []           # list of lists of (from point, to point, is_isoline, piece key)
    iso_pieces = set()   # undirected isoline pieces, over the whole mesh
    one, zero = Fraction(1), Fraction(0)
    corners = [(one, zero, zero), (zero, one, zero), (zero, zero, one)]
    # Triangles whose (float) values span no integer, with a margin far above the snapping
    # error, hold no isoline: their single cell is the triangle itself.
    g_float = np.einsum("lj,tkj->tlk", families.astype(float), integration.functions[F])
    levels = np.maximum(np.floor(g_float.max(axis=2) + 1e-6) - np.ceil(g_float.min(axis=2) - 1e-6) + 1, 0)
    crossed = levels.sum(axis=1) > 0
    # Triangles crossed by one isoline that passes no corner (far from it against the
    # snapping error) are cut in two cells directly; the general arrangement does the rest.
    single = levels.sum(axis=1) == 1
    single_family = np.argmax(levels, axis=1)
    single_level = np.ceil(g_float[np.arange(len(F)), single_family].min(axis=1) - 1e-6)
    clear = np.abs(g_float[np.arange(len(F)), single_family] - single_level[:, None]).min(axis=1) > 1e-6
    single &= clear
    for t in np.flatnonzero(~crossed):
        ids = [point_id(t, corners[k])[0] for k in range(3)]
        record = []
        cell = len(cells)
        for k in range(3):
            a, b = int(Fo[t, k]), int(Fo[t, (k + 1) % 3])
            u, v = ids[k], ids[(k + 1) % 3]
            piece = (edge_of[(min(a, b), max(a, b))], min(u, v), max(u, v))
            record.append((u, v, False, piece))
            piece_owner.setdefault(piece, []).append((cell, u, v))
        cells.append(record)
    # exact family values at the corners: integers over the common denominator D
    g_exact = np.einsum("lj,tkj->tlk", families.astype(numerators.dtype), numerators[F])
    for t in np.flatnonzero(single):
        gl = [int(x) for x in g_exact[t, single_family[t]]]
        level = int(single_level[t]) * D
        above = [x > level for x in gl]
        k0 = next(k for k in range(3) if above[k] != above[(k + 1) % 3] and above[k] != above[(k + 2) % 3])
        k1, k2 = (k0 + 1) % 3, (k0 + 2) % 3
        s_p = Fraction(level - gl[k0], gl[k1] - gl[k0])  # along k0 -> k1
        s_q = Fraction(level - gl[k2], gl[k0] - gl[k2])  # along k2 -> k0
        bp, bq = [zero, zero, zero], [zero, zero, zero]
        bp[k0], bp[k1] = 1 - s_p, s_p
        bq[k2], bq[k0] = 1 - s_q, s_q
        P, Q = point_id(t, tuple(bp))[0], point_id(t, tuple(bq))[0]
        v0, v1, v2 = (point_id(t, corners[k])[0] for k in (k0, k1, k2))
        e01, e12, e20 = (edge_of[(min(a, b), max(a, b))] for a, b in
                         ((Fo[t, k0], Fo[t, k1]), (Fo[t, k1], Fo[t, k2]), (Fo[t, k2], Fo[t, k0])))
        for loop in (((v0, P, e01), (P, Q, None), (Q, v0, e20)),
                     ((P, v1, e01), (v1, v2, e12), (v2, Q, e20), (Q, P, None))):
            cell = len(cells)
            record = []
            for x, y, e in loop:
                piece = None if e is None else (e, min(x, y), max(x, y))
                record.append((x, y, e is None, piece))
                if piece is not None:
                    piece_owner.setdefault(piece, []).append((cell, x, y))
            cells.append(record)
        iso_pieces.add((min(P, Q), max(P, Q)))
    for t in np.flatnonzero(crossed & ~single):
        g = [[int(x) for x in row] for row in g_exact[t]]  # exact values times D
        segments = []  # (family, level, P, Q) barycentric endpoints
        for l, gl in enumerate(g):
            lo, hi = min(gl), max(gl)
            if lo == hi:
                continue
            for c in range(-((-lo) // D), hi // D + 1):
                cD = c * D
                pts = []
                for k in range(3):
                    a, b = gl[k], gl[(k + 1) % 3]
                    if a == b:
                        continue
                    if (a - cD) * (b - cD) <= 0:
                        s = Fraction(cD - a, b - a)
                        bary = [zero, zero, zero]
                        bary[k] = 1 - s
                        bary[(k + 1) % 3] = s
                        bary = tuple(bary)
                        if bary not in pts:
                            pts.append(bary)
                if len(pts) == 2:
                    segments.append((l, c, pts[0], pts[1]))
        # points on every segment: end points and crossings with other families
        on_segment = [[s[2], s[3]] for s in segments]
        for i in range(len(segments)):
            for j in range(i + 1, len(segments)):
                li, ci = segments[i][0], segments[i][1]
                lj, cj = segments[j][0], segments[j][1]
                if li == lj:
                    continue
                p = _crossing(g[li], ci * D, g[lj], cj * D)
                if p is None or min(p) < 0:
                    continue
                if p not in on_segment[i]:
                    on_segment[i].append(p)
                if p not in on_segment[j]:
                    on_segment[j].append(p)
        # planar graph of the triangle in reference coordinates (x, y) = (b1, b2)
        edges = {}  # (u, v) point ids -> is_isoline
        pieces = {}  # (u, v) -> (mesh edge, min, max) for pieces of the triangle's boundary
        coord = {}
        for i, s in enumerate(segments):
            P, Q = s[2], s[3]
            d = (Q[1] - P[1], Q[2] - P[2])
            pts = _along(on_segment[i], P, d)
            ids = []
            for b in pts:
                pid, _ = point_id(t, b)
                coord[pid] = (b[1], b[2])
                ids.append(pid)
            for u, v in zip(ids[:-1], ids[1:]):
                if u != v:
                    edges[(u, v)] = True
                    edges[(v, u)] = True
        # the triangle's boundary, split at every point on it
        boundary_points = {k: [] for k in range(3)}
        for pid, (x, y) in list(coord.items()):
            b = (1 - x - y, x, y)
            for k in range(3):
                if b[(k + 2) % 3] == 0:
                    boundary_points[k].append((b[(k + 1) % 3], pid))
        for k in range(3):
            pid, _ = point_id(t, corners[k])
            coord[pid] = (corners[k][1], corners[k][2])
            boundary_points[k].append((zero, pid))
            boundary_points[(k + 2) % 3].append((one, pid))
        for k in range(3):
            chain = [pid for _, pid in sorted(set(boundary_points[k]))]
            a, b = int(Fo[t, k]), int(Fo[t, (k + 1) % 3])
            e = edge_of[(min(a, b), max(a, b))]
            for u, v in zip(chain[:-1], chain[1:]):
                if u == v:
                    continue
                if (u, v) not in edges:
                    edges[(u, v)] = False
                    edges[(v, u)] = False
                pieces[(u, v)] = pieces[(v, u)] = (e, min(u, v), max(u, v))
        # cells: faces of the planar graph, walked counter-clockwise
        out = {}
        for (u, v) in edges:
            out.setdefault(u, []).append(v)
        fcoord = {p: (float(x), float(y)) for p, (x, y) in coord.items()}
        for u, nbrs in out.items():
            o, fo = coord[u], fcoord[u]
            nbrs.sort(key=cmp_to_key(lambda a, b: _angle_cmp(o, coord[a], coord[b], fo, fcoord[a], fcoord[b])))
        used = set()
        for (u, v) in edges:
            if (u, v) in used:
                continue
            cycle = []
            a, b = u, v
            while (a, b) not in used:
                used.add((a, b))
                cycle.append((a, b))
                nbrs = out[b]
                i = nbrs.index(a)
                a, b = b, nbrs[(i - 1) % len(nbrs)]
            area = sum(_cross((0, 0), fcoord[x], fcoord[y]) for x, y in cycle)
            if abs(area) < _FILTER:  # only the sign matters: decide it exactly when in doubt
                area = sum(_cross((0, 0), coord[x], coord[y]) for x, y in cycle)
            if area <= 0:
                continue  # the outside of the triangle
            cell = len(cells)
            record = []
            for x, y in cycle:
                iso = edges[(x, y)]
                piece = None if iso else pieces.get((x, y))
                record.append((x, y, iso, piece))
                if piece is not None:
                    piece_owner.setdefault(piece, []).append((cell, x, y))
            cells.append(record)
        for (u, v), iso in edges.items():
            if iso and u < v:
                iso_pieces.add((u, v))
    corners = {keys[("v", int(v))] for v in _parameter_corners(integration, mesh) if ("v", int(v)) in keys}
    return _assemble(cells, piece_owner, iso_pieces, mesh, point_face, point_bary, corners)


def _parameter_corners(integration, mesh):
    """(k,) int64 boundary vertices where the map (f0, f1) turns by less than 3/4 pi: the
    corners of the parameter domain (none for a single function)."""
    values = integration.functions
    if values.shape[1] < 2:
        return np.zeros(0, dtype=np.int64)
    angle = angle_sums(mesh.F, values[integration.cut.F][:, :, :2], mesh.n_vertices)
    return np.flatnonzero(mesh.is_boundary_vertex & (angle < 0.75 * np.pi))


_FILTER = 1e-12  # far above the rounding error of float products of coordinates in [0, 1]


def _half(o, p, fo, fp):
    """0 for directions o->p in the upper half plane (or along +x), 1 otherwise; exact."""
    fdy = fp[1] - fo[1]
    if abs(fdy) > _FILTER:
        return int(fdy < 0)
    if p[1] != o[1]:
        return int(p[1] < o[1])
    return int(not p[0] > o[0])


def _angle_cmp(o, a, b, fo, fa, fb):
    """Order directions o->a and o->b counter-clockwise from the positive x axis, exactly.

    A filtered predicate: the float copies (fo, fa, fb) decide where their values are far
    from the decision boundary; otherwise the exact rationals (o, a, b) decide."""
    ha, hb = _half(o, a, fo, fa), _half(o, b, fo, fb)
    if ha != hb:
        return ha - hb
    approx = (fa[0] - fo[0]) * (fb[1] - fo[1]) - (fa[1] - fo[1]) * (fb[0] - fo[0])
    if approx > _FILTER:
        return -1
    if approx < -_FILTER:
        return 1
    c = (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    return -1 if c > 0 else (1 if c < 0 else 0)


def _along(points, P, d):
    """Points of a segment from P in direction d (barycentric Fractions), in order: by
    their float projections, exactly when two of them are too close to tell apart."""
    fd = (float(d[0]), float(d[1]))
    fP = (float(P[1]), float(P[2]))
    keyed = sorted(((float(b[1]) - fP[0]) * fd[0] + (float(b[2]) - fP[1]) * fd[1], b) for b in points)
    if all(k2 - k1 > _FILTER for (k1, _), (k2, _) in zip(keyed[:-1], keyed[1:])):
        return [b for _, b in keyed]
    return sorted(points, key=lambda b: (b[1] - P[1]) * d[0] + (b[2] - P[2]) * d[1])


def _crossing(g1, c1, g2, c2):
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


def _assemble(cells, piece_owner, iso_pieces, mesh, point_face, point_bary, corners=frozenset()):
    """Merge cells across non-isoline pieces inside the surface; read off polygons.

    iso_pieces : set of undirected isoline pieces (u, v); corners : point ids of corners
    of the parameter domain on the boundary."""
    parent = list(range(len(cells)))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    boundary_piece = set()
    for piece, owners in piece_owner.items():
        if len(owners) == 2:
            a, b = find(owners[0][0]), find(owners[1][0])
            if a != b:
                parent[a] = b
        else:
            boundary_piece.add(piece)
    # directed boundary edges of every region: isoline edges and mesh-boundary pieces
    region_edges = {}
    for c, record in enumerate(cells):
        r = find(c)
        for x, y, iso, piece in record:
            if iso or piece in boundary_piece:
                region_edges.setdefault(r, {})[x] = y
    # vertices that stay: isoline crossings, isoline ends on the boundary, and corners of
    # the parameter domain where two isolines running along the boundary meet
    degree = {}
    for u, v in iso_pieces:
        degree[u] = degree.get(u, 0) + 1
        degree[v] = degree.get(v, 0) + 1
    for piece in boundary_piece:
        _, u, v = piece
        degree[u] = degree.get(u, 0) + 1
        degree[v] = degree.get(v, 0) + 1
    keep = {p for p, d in degree.items() if d >= 3 or d == 2 and p in corners}
    faces, open_regions = [], 0
    new_id = {}
    for r, succ in region_edges.items():
        start = next(iter(succ))
        loop, x = [start], succ[start]
        while x != start and x in succ and len(loop) <= len(succ):
            loop.append(x)
            x = succ[x]
        if x != start or len(loop) != len(succ):
            open_regions += 1
            continue
        corners = [p for p in loop if p in keep]
        if len(corners) < 3:
            open_regions += 1
            continue
        faces.append(corners)
    used = sorted({p for f in faces for p in f})
    for i, p in enumerate(used):
        new_id[p] = i
    face = np.array([point_face[p] for p in used], dtype=np.int64)
    bary = np.array([point_bary[p] for p in used], dtype=np.float64).reshape(-1, 3)
    V = np.einsum("ik,ikj->ij", bary, mesh.V[mesh.F[face]])
    return IsolineMesh(
        V=V,
        faces=[np.array([new_id[p] for p in f], dtype=np.int64) for f in faces],
        vertex_face=face,
        vertex_barycentric=bary,
        n_open_regions=open_regions,
    )
