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

Most triangles of a fine mesh hold no isoline or one or two that pass no corner: those
are cut directly, in numpy, from the exact ends of the isolines on their edges (whether
two of them cross follows from the order of their ends around the triangle). The
others go through the general arrangement, isoline by isoline.

Example: the torus' integer isolines as a quad mesh

>>> import numpy as np
>>> import core
>>> torus = core.read_mesh("../shared/data/torus.obj")
>>> mesh = core.TriMesh(torus.V, torus.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> field = core.split_cones(core.principal_matching(core.power_field(bundle, 4).to_raw()))
>>> uv = core.seamless_integration(field, scale=0.25 / np.sqrt(mesh.face_areas.mean()), round_singularities=True)
>>> quads = core.mesh_isolines(uv, mesh)
>>> bool(np.all(quads.face_degrees == 4)), quads.n_open_regions
(True, 0)
"""

from dataclasses import dataclass, field
from fractions import Fraction
from functools import cmp_to_key

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .errors import FieldError, _examples
from .injectivity import angle_sums
from .isoline_exact import FLOAT_FILTER, along, angle_cmp, cross, crossing, exact_values
from .validity import surface_problems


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
    problems : list of str           how the polygons fail to be a valid surface of the
                                     input's shape (see :func:`surface_problems`), and
                                     open regions; empty when ``valid``.
    """

    V: np.ndarray
    faces: list
    vertex_face: np.ndarray
    vertex_barycentric: np.ndarray
    n_open_regions: int
    problems: list = field(default_factory=list)

    @property
    def valid(self):
        """Whether the polygons are a valid surface of the input's shape, every region closed."""
        return not self.problems

    @property
    def face_degrees(self):
        return np.array([len(f) for f in self.faces], dtype=np.int64)


def line_families(reduction):
    """The distinct line families of a reduction: its rows up to sign.

    Parameters
    ----------
    reduction : (N, n) float64

    Returns
    -------
    (L, n) int64
        Coefficient rows.
    """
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


def mesh_isolines(integration, mesh, keep_high_cones=False):
    """Polygon mesh of the integer isolines of a fully seamless integration.

    Parameters
    ----------
    integration : SeamlessIntegration (integral)
    mesh : TriMesh, the integrated (uncut) mesh.
    keep_high_cones : bool
        Mesh cones of an index too high for a polygon mesh (+2/4 and above for N = 4,
        +4/6 and above for N = 6: fewer than three polygons would meet there) as they
        come, as triangles, doublets and folded polygons, instead of refusing them.

    Returns
    -------
    IsolineMesh

    Raises
    ------
    FieldError
        For an integration not rounded to integers, with fewer than two families of
        isolines (an N = 1 field): their isolines bound no polygons; or with cones of
        too high an index (see ``keep_high_cones``), which :func:`split_cones` splits.
    """
    if not integration.integral:
        raise FieldError("Meshing needs an integration rounded to integers (integral=True): the isolines of "
                         "fractional translations do not meet across the seams.")
    families = line_families(integration.reduction)
    if len(families) < 2:
        raise FieldError(f"Meshing needs at least two families of isolines; this integration has {len(families)} "
                         f"(an N = {integration.reduction.shape[0]} field): design a field with N = 4 (quads), "
                         "3 or 6 (triangles and hexagons).")
    N = integration.reduction.shape[0]
    if not keep_high_cones and N in (4, 6) and integration.cones is not None:
        high = integration.cone_indices >= N - 2  # a vertex of valence N - k at a cone of index k/N
        if high.any():
            raise FieldError(f"{int(high.sum())} cones have an index of +{N - 2}/{N} or more (at vertices "
                             f"{_examples(integration.cones[high])}): fewer than three polygons can meet there, so "
                             "they mesh to triangles, doublets or folded polygons. Split them first with "
                             "core.split_cones (quad_remesh does).")
    numerators, D = exact_values(integration, mesh, resolution=24)
    F = integration.cut.F
    points = _Points(mesh)
    cells = _CellEdges()
    g_float = np.einsum("lj,tkj->tlk", families.astype(float), integration.functions[F])
    g_exact = np.einsum("lj,tkj->tlk", families.astype(numerators.dtype), numerators[F])  # values times D
    # Every level within the snapping error (far below 1e-6) of the float range is counted.
    levels = np.maximum(np.floor(g_float.max(axis=2) + 1e-6) - np.ceil(g_float.min(axis=2) - 1e-6) + 1, 0)
    count = levels.sum(axis=1)
    _plain_cells(mesh, np.flatnonzero(count == 0), cells)
    general = np.flatnonzero(count > 0)
    if numerators.dtype == np.int64:
        general = _chord_cells(mesh, general[count[general] <= 2], g_float, g_exact, levels, D, points, cells)
        general = np.union1d(general, np.flatnonzero(count > 2))
    _general_cells(mesh, general, g_exact, D, points, cells)
    corners = _parameter_corners(integration, mesh)
    return _assemble(cells, points, mesh, corners)


class _Points:
    """Output point candidates: every mesh vertex (id = its index), points on mesh edges
    and points inside triangles, each with the triangle it lies in and its barycentric
    coordinates there. Points on an edge are identified by (edge, s): s the exact
    parameter from the edge's lower-numbered vertex, in lowest terms."""

    def __init__(self, mesh):
        self.mesh = mesh
        nV, nF = len(mesh.V), mesh.n_faces
        face = np.zeros(nV, dtype=np.int64)
        corner = np.zeros(nV, dtype=np.int64)
        face[mesh.F.ravel()] = np.repeat(np.arange(nF), 3)
        corner[mesh.F.ravel()] = np.tile(np.arange(3), nF)
        self.faces = [face]
        self.barys = [np.eye(3)[corner]]
        self.count = nV
        self.keys = {}  # (edge, num, den) or (face, n0, d0, n1, d1) -> id, for the general path
        self._new_face, self._new_bary = [], []
        self._edge_points = None  # (unique (edge, num, den) rows, their ids)

    def add_edge_points(self, edge, num, den, face, bary):
        """Ids of points on mesh edges, (k,) int64 edge, (k,) int64 num / den (den > 0, lowest
        terms), found in (k,) int64 faces at (k, 3) float64 barycentric coordinates."""
        rows = np.c_[edge, num, den]
        unique, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
        ids = self.count + np.arange(len(unique))
        self.count += len(unique)
        self.faces.append(face[first])
        self.barys.append(bary[first])
        self._edge_points = (unique, ids)
        return ids[inverse.ravel()]

    def share_edge_points(self, edges):
        """Make the edge points on the given mesh edges known to :meth:`point_id`."""
        if self._edge_points is None:
            return
        unique, ids = self._edge_points
        keep = np.isin(unique[:, 0], edges)
        self.keys.update(zip(map(tuple, unique[keep].tolist()), ids[keep].tolist()))

    def add_inner_points(self, face, bary):
        """Ids of new points inside (k,) int64 triangles at (k, 3) float64 barycentric
        coordinates (before any :meth:`new_point`, whose points come last)."""
        ids = self.count + np.arange(len(face))
        self.count += len(face)
        self.faces.append(np.asarray(face, dtype=np.int64))
        self.barys.append(np.asarray(bary, dtype=np.float64))
        return ids

    def new_point(self, t, bary):
        """Id of a new point inside triangle t at float barycentric coordinates."""
        self._new_face.append(t)
        self._new_bary.append(bary)
        self.count += 1
        return self.count - 1

    def point_id(self, t, bary):
        """Id of the point at exact barycentric coordinates (3 Fractions) of triangle t."""
        zeros = [k for k in range(3) if not bary[k]]
        if len(zeros) == 2:
            return int(self.mesh.F[t, 3 - sum(zeros)])
        if len(zeros) == 1:
            k0 = (zeros[0] + 1) % 3
            a, b = int(self.mesh.F[t, k0]), int(self.mesh.F[t, (k0 + 1) % 3])
            s = bary[(k0 + 1) % 3] if a < b else bary[k0]
            # numerators and denominators: hashing a Fraction costs a modular inverse
            key = (int(self.mesh.FE[t, k0]), s.numerator, s.denominator)
        else:
            key = (t, bary[0].numerator, bary[0].denominator, bary[1].numerator, bary[1].denominator)
        pid = self.keys.get(key)
        if pid is None:
            pid = self.keys[key] = self.new_point(t, [float(b) for b in bary])
        return pid

    def locations(self):
        """(nP,) int64 triangles and (nP, 3) float64 barycentric coordinates of every point."""
        faces = np.concatenate(self.faces + [np.asarray(self._new_face, dtype=np.int64)])
        barys = np.concatenate(self.barys + [np.asarray(self._new_bary, dtype=np.float64).reshape(-1, 3)])
        return faces, barys


class _CellEdges:
    """The cells of every triangle's arrangement as directed edges (cell, from point, to
    point, whether it runs along an isoline), cells counter-clockwise; edges that are not
    isolines lie on the triangle's boundary."""

    def __init__(self):
        self.blocks = []  # (cell, u, v, iso) arrays
        self.cell, self.u, self.v, self.iso = [], [], [], []
        self.count = 0

    def add_arrays(self, cell, u, v, iso):
        self.blocks.append((cell.ravel(), u.ravel(), v.ravel(), iso.ravel()))

    def add_cell(self, loop):
        """One cell: a list of (from, to, is_isoline)."""
        c = self.count
        self.count += 1
        for x, y, iso in loop:
            self.cell.append(c)
            self.u.append(x)
            self.v.append(y)
            self.iso.append(iso)

    def arrays(self):
        """(cell, u, v) (k,) int64 and iso (k,) bool over every cell edge recorded."""
        cells = (np.asarray(self.cell, dtype=np.int64), np.asarray(self.u, dtype=np.int64),
                 np.asarray(self.v, dtype=np.int64), np.asarray(self.iso, dtype=bool))
        return tuple(np.concatenate(parts) for parts in zip(*self.blocks, cells))


def _plain_cells(mesh, triangles, cells):
    """Triangles that hold no isoline: one cell each, the triangle."""
    cell = cells.count + np.arange(len(triangles))
    cells.count += len(triangles)
    corners = mesh.F[triangles]
    cells.add_arrays(np.repeat(cell, 3), corners, corners[:, [1, 2, 0]], np.zeros(3 * len(triangles), dtype=bool))


_CLEAR = 1e-6  # float distance of every corner from a chord's level: far above the snapping error
_APART = 1e-9  # float distance of two chord ends on one edge: far above float error


def _chord_cells(mesh, triangles, g_float, g_exact, levels, D, points, cells):
    """Cells of the triangles crossed by one or two isolines ("chords") that pass no corner
    and do not meet on an edge; returns the others (for the general arrangement).

    The chords' ends on the edges are exact rationals in int64; whether two chords cross
    follows from the order of their ends around the triangle, which floats decide exactly
    where the ends lie further apart than ``_APART`` (closer ones go to the general path).
    """
    L = levels.shape[1]
    per_family = levels[triangles].astype(np.int64)  # (m, L)
    reps = per_family.ravel()
    local = np.repeat(np.arange(len(triangles)), L)
    line_tri = np.repeat(local, reps)
    line_family = np.repeat(np.tile(np.arange(L), len(triangles)), reps)
    starts = np.cumsum(reps) - reps
    lowest = np.ceil(g_float[triangles].min(axis=2) - 1e-6).astype(np.int64).ravel()
    line_level = np.repeat(lowest, reps) + np.arange(reps.sum()) - np.repeat(starts, reps)
    t = triangles[line_tri]
    gf = g_float[t, line_family]
    unclear = np.abs(gf - line_level[:, None]).min(axis=1) <= _CLEAR
    bad = np.zeros(len(triangles), dtype=bool)
    bad[line_tri[unclear]] = True

    g = g_exact[t, line_family]  # (lines, 3) exact values times D
    level = line_level * D
    above = g > level[:, None]
    alone = above != (above.sum(axis=1) >= 2)[:, None]
    k = np.argmax(alone, axis=1)  # the corner the chord cuts off
    k1, k2 = (k + 1) % 3, (k + 2) % 3
    rows = np.arange(len(t))
    gk, gk1, gk2 = g[rows, k], g[rows, k1], g[rows, k2]
    # P on the edge k -> k1 at weight (level - g_k) / (g_k1 - g_k) of corner k1; Q on the
    # edge k2 -> k at weight (level - g_k2) / (g_k - g_k2) of corner k
    ends = []
    for a, b, num, den in ((k, k1, level - gk, gk1 - gk), (k2, k, level - gk2, gk - gk2)):
        sign = np.where(den < 0, -1, 1)
        num, den = num * sign, np.where(den == 0, 1, den * sign)  # 0: a corner on the chord (unclear)
        weight = num / den
        va, vb = mesh.F[t, a], mesh.F[t, b]
        s_num = np.where(va < vb, num, den - num)
        common = np.gcd(s_num, den)
        bary = np.zeros((len(t), 3))
        bary[rows, a] = 1 - weight
        bary[rows, b] = weight
        ends.append((mesh.FE[t, a], s_num // common, den // common, bary, a + weight))
    (eP, nP, dP, bP, posP), (eQ, nQ, dQ, bQ, posQ) = ends

    # two chords: ends on one edge too close to order go to the general arrangement
    two = np.flatnonzero(np.diff(line_tri) == 0)  # first chord of every pair
    pos = np.c_[posP, posQ]
    for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)):
        a, b = pos[two, i], pos[two + 1, j]
        close = (np.floor(a) == np.floor(b)) & (np.abs(a - b) < _APART)
        bad[line_tri[two[close]]] = True
    keep_line = ~bad[line_tri]
    both = np.r_[keep_line, keep_line]
    ids = points.add_edge_points(np.r_[eP, eQ][both], np.r_[nP, nQ][both], np.r_[dP, dQ][both],
                                 np.r_[t, t][both], np.r_[bP, bQ][both])
    P = np.full(len(t), -1, dtype=np.int64)
    Q = np.full(len(t), -1, dtype=np.int64)
    P[keep_line], Q[keep_line] = np.split(ids, 2)

    single = keep_line & (per_family.sum(axis=1)[line_tri] == 1)
    _single_chord_cells(mesh, t[single], k[single], P[single], Q[single], cells)
    first = two[keep_line[two]]
    pair = np.c_[first, first + 1]
    _two_chord_cells(mesh, t[first], P[pair], Q[pair], posP[pair], posQ[pair], g[pair], level[pair], points, cells)
    return triangles[bad]


def _single_chord_cells(mesh, t, k, P, Q, cells):
    """A chord from P (on edge k -> k+1) to Q (on edge k+2 -> k) cuts triangle t in two:
    the corner k and the rest."""
    v0, v1, v2 = (mesh.F[t, (k + j) % 3] for j in range(3))
    m = len(t)
    first = cells.count + 2 * np.arange(m)
    cells.count += 2 * m
    cell = np.c_[first, first, first, first + 1, first + 1, first + 1, first + 1]
    u = np.c_[v0, P, Q, P, v1, v2, Q]
    v = np.c_[P, Q, v0, v1, v2, Q, P]
    iso = np.zeros((m, 7), dtype=bool)
    iso[:, [1, 6]] = True
    cells.add_arrays(cell, u, v, iso)


def _two_chord_cells(mesh, t, P, Q, pos_p, pos_q, g, level, points, cells):
    """Cells of triangles cut by two chords each, which cross where their ends interleave
    around the triangle: three cells, or four around the crossing.

    t : (m,) int64 triangles. P, Q : (m, 2) int64 the chords' end points, on the edges
    their perimeter positions pos_p, pos_q ((m, 2) float64) name: position k + w lies on
    the edge from corner k to k + 1, at weight w of corner k + 1. g : (m, 2, 3) int64 the
    chords' families' exact corner values, level : (m, 2) int64 their exact levels.

    Every triangle is a little planar map: its nodes are the corners (0-2), the chord ends
    Pa, Qa, Pb, Qb (3-6) and the crossing (7); its darts the 7 perimeter edges (counter-
    clockwise, in perimeter order) and the chord pieces both ways. Each dart's successor
    keeps the cell on its left; the cells are the successor's cycles.
    """
    m = len(t)
    if not m:
        return
    rows = np.arange(m)[:, None]
    pos = np.c_[np.tile([0.0, 1.0, 2.0], (m, 1)), pos_p[:, 0], pos_q[:, 0], pos_p[:, 1], pos_q[:, 1]]
    order = np.argsort(pos, axis=1, kind="stable")  # (m, 7) nodes along the perimeter
    index = np.empty_like(order)
    index[rows, order] = np.arange(7)
    pa, qa, pb, qb = pos[:, 3], pos[:, 4], pos[:, 5], pos[:, 6]

    def on_arc(x, start, end):  # x strictly inside the counter-clockwise arc start -> end
        return (0 < (x - start) % 3) & ((x - start) % 3 < (end - start) % 3)

    cross = on_arc(pb, pa, qa) != on_arc(qb, pa, qa)
    node_point = np.c_[mesh.F[t], P[:, 0], Q[:, 0], P[:, 1], Q[:, 1], np.full(m, -1)]
    if cross.any():
        c = np.flatnonzero(cross)
        M = np.stack([np.ones((len(c), 3)), g[c, 0].astype(float), g[c, 1].astype(float)], axis=1)
        rhs = np.c_[np.ones(len(c)), level[c].astype(float)]
        node_point[c, 7] = points.add_inner_points(t[c], np.linalg.solve(M, rhs[:, :, None])[:, :, 0])
    # darts: 0-6 perimeter order[i] -> order[i + 1]; 7 + e - 3 the chord piece leaving end
    # e (towards its partner, or the crossing); 11 + e - 3 the piece from the crossing to e
    tail = np.empty((m, 15), dtype=np.int64)
    head = np.empty((m, 15), dtype=np.int64)
    tail[:, :7], head[:, :7] = order, np.roll(order, -1, axis=1)
    ends = np.arange(3, 7)
    tail[:, 7:11] = ends
    head[:, 7:11] = np.where(cross[:, None], 7, [4, 3, 6, 5])
    tail[:, 11:], head[:, 11:] = 7, ends
    valid = np.ones((m, 15), dtype=bool)
    valid[:, 11:] = cross[:, None]
    # counter-clockwise around the crossing: Qa, the end of b on the left of Pa -> Qa, Pa, the other
    left_is_qb = on_arc(qb, qa, pa)
    around = np.c_[np.full(m, 4), np.where(left_is_qb, 6, 5), np.full(m, 3), np.where(left_is_qb, 5, 6)]
    place = np.zeros((m, 8), dtype=np.int64)
    place[rows, around] = np.arange(4)
    is_end = (head >= 3) & (head <= 6)
    onto_chord = (np.arange(15) < 7) & is_end  # from the perimeter onto the chord at its end
    successor = np.where(onto_chord, 7 + head - 3, np.take_along_axis(index, np.minimum(head, 6), axis=1))
    turn = np.take_along_axis(around, (np.take_along_axis(place, tail, axis=1) - 1) % 4, axis=1)
    successor = np.where(head == 7, 11 + turn - 3, successor)
    successor[~valid] = np.nonzero(~valid)[1]
    # every dart's cell: the least dart on its cycle (cycles are at most 15 long)
    label = np.where(valid, np.arange(15), 15)
    step = successor.copy()
    for _ in range(4):
        label = np.minimum(label, np.take_along_axis(label, step, axis=1))
        step = np.take_along_axis(step, step, axis=1)
    key = (rows * 16 + label)[valid]
    unique, cell = np.unique(key, return_inverse=True)
    cells.add_arrays(cells.count + cell.ravel(), np.take_along_axis(node_point, tail, axis=1)[valid],
                     np.take_along_axis(node_point, head, axis=1)[valid], np.broadcast_to(np.arange(15) >= 7, (m, 15))[valid])
    cells.count += len(unique)


def _general_cells(mesh, triangles, g_exact, D, points, cells):
    """Cells of the exact arrangement of every isoline in each of the given triangles."""
    points.share_edge_points(mesh.FE[triangles].ravel())
    one, zero = Fraction(1), Fraction(0)
    corners = [(one, zero, zero), (zero, one, zero), (zero, zero, one)]
    for t in triangles.tolist():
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
                p = crossing(g[li], ci * D, g[lj], cj * D)
                if p is None or min(p) < 0:
                    continue
                if p not in on_segment[i]:
                    on_segment[i].append(p)
                if p not in on_segment[j]:
                    on_segment[j].append(p)
        # planar graph of the triangle in reference coordinates (x, y) = (b1, b2)
        edges = {}  # (u, v) point ids -> is_isoline
        coord = {}
        for i, s in enumerate(segments):
            P, Q = s[2], s[3]
            d = (Q[1] - P[1], Q[2] - P[2])
            ids = []
            for b in along(on_segment[i], P, d):
                pid = points.point_id(t, b)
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
            pid = points.point_id(t, corners[k])
            coord[pid] = (corners[k][1], corners[k][2])
            boundary_points[k].append((zero, pid))
            boundary_points[(k + 2) % 3].append((one, pid))
        for k in range(3):
            chain = [pid for _, pid in sorted(set(boundary_points[k]))]
            for u, v in zip(chain[:-1], chain[1:]):
                if u != v and (u, v) not in edges:
                    edges[(u, v)] = False
                    edges[(v, u)] = False
        # cells: faces of the planar graph, walked counter-clockwise
        out = {}
        for (u, v) in edges:
            out.setdefault(u, []).append(v)
        fcoord = {p: (float(x), float(y)) for p, (x, y) in coord.items()}
        for u, nbrs in out.items():
            o, fo = coord[u], fcoord[u]
            nbrs.sort(key=cmp_to_key(lambda a, b: angle_cmp(o, coord[a], coord[b], fo, fcoord[a], fcoord[b])))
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
            area = sum(cross((0, 0), fcoord[x], fcoord[y]) for x, y in cycle)
            if abs(area) < FLOAT_FILTER:  # only the sign matters: decide it exactly when in doubt
                area = sum(cross((0, 0), coord[x], coord[y]) for x, y in cycle)
            if area > 0:  # else the outside of the triangle
                cells.add_cell([(x, y, edges[(x, y)]) for x, y in cycle])


def _parameter_corners(integration, mesh):
    """(k,) int64 boundary vertices where the map (f0, f1) turns by less than 3/4 pi: the
    corners of the parameter domain (none for a single function)."""
    values = integration.functions
    if values.shape[1] < 2:
        return np.zeros(0, dtype=np.int64)
    angle = angle_sums(mesh.F, values[integration.cut.F][:, :, :2], len(mesh.V))
    return np.flatnonzero(mesh.is_boundary_vertex & (angle < 0.75 * np.pi))


def _assemble(cells, points, mesh, corners):
    """Merge cells across the pieces of mesh edges inside the surface; read off polygons.

    corners : (k,) int64 mesh vertices that are corners of the parameter domain on the
    boundary (where two isolines running along the boundary meet)."""
    cell, u, v, iso = cells.arrays()
    n_points = points.count
    lo, hi = np.minimum(u, v), np.maximum(u, v)
    piece = lo * n_points + hi
    # pieces of mesh edges shared by two cells join them; the others are on the boundary
    inner = np.flatnonzero(~iso)
    order = inner[np.argsort(piece[inner], kind="stable")]
    key = piece[order]
    first = np.r_[True, key[1:] != key[:-1]]
    group = np.cumsum(first) - 1
    size = np.bincount(group)
    pairs = np.flatnonzero(first & (size[group] == 2))
    graph = sp.coo_matrix((np.ones(len(pairs)), (cell[order[pairs]], cell[order[pairs + 1]])),
                          shape=(cells.count, cells.count))
    region = connected_components(graph, directed=False)[1]
    on_boundary = np.zeros(len(cell), dtype=bool)
    on_boundary[order] = size[group] != 2
    # vertices that stay: isoline crossings, isoline ends on the boundary, and corners of
    # the parameter domain where two isolines running along the boundary meet
    kept_edges = iso | on_boundary
    undirected = np.unique(piece[kept_edges])
    degree = np.bincount(np.r_[undirected // n_points, undirected % n_points], minlength=n_points)
    is_corner = np.zeros(n_points, dtype=bool)
    is_corner[corners] = True
    keep = (degree >= 3) | (degree == 2) & is_corner
    # every region's boundary: its directed isoline and boundary edges, chained
    r, x, y = region[cell[kept_edges]], u[kept_edges], v[kept_edges]
    start_key = r * n_points + x
    by_start = np.argsort(start_key, kind="stable")
    start_key = start_key[by_start]
    r, x, y = r[by_start], x[by_start], y[by_start]
    successor = np.searchsorted(start_key, r * n_points + y)
    successor[successor == len(r)] = 0
    chained = (start_key[successor] == r * n_points + y) & np.r_[start_key[1:] != start_key[:-1], True] \
        & np.r_[True, start_key[1:] != start_key[:-1]]
    bounds = np.flatnonzero(np.r_[True, r[1:] != r[:-1], True])
    faces, open_regions = [], 0
    successor, chained, keep_point, x = successor.tolist(), chained.tolist(), keep.tolist(), x.tolist()
    for s, e in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
        loop, i = [], s
        while len(loop) < e - s and chained[i]:
            loop.append(x[i])
            i = successor[i]
            if i == s:
                break
        if i != s or len(loop) != e - s:
            open_regions += 1
            continue
        polygon = [p for p in loop if keep_point[p]]
        if len(polygon) < 3:
            open_regions += 1
            continue
        faces.append(polygon)
    used, inverse = np.unique(np.concatenate(faces) if faces else np.zeros(0, dtype=np.int64), return_inverse=True)
    point_face, point_bary = points.locations()
    face, bary = point_face[used], point_bary[used]
    V = np.einsum("ik,ikj->ij", bary, mesh.V[mesh.F[face]])
    sizes = np.cumsum([len(f) for f in faces])[:-1]
    polygons = np.split(inverse.ravel().astype(np.int64), sizes) if faces else []
    problems = surface_problems(mesh, V, polygons, vertex_face=face)
    if open_regions:
        problems.append(f"{open_regions} regions between isolines did not close into one polygon")
    return IsolineMesh(V=V, faces=polygons, vertex_face=face, vertex_barycentric=bary, n_open_regions=open_regions,
                       problems=problems)
