"""Where the vertices of a remeshed surface go: onto the input's spike tips and knife
edges, squared up along the surface, straightened where bent over a spike, and fitted a
little off the surface so that the polygons stray from it no more in their middles than at
their corners.

Example: the inner vertices of a jittered grid of squares come back to right angles, the
boundary stays

>>> import numpy as np
>>> from core import TriMesh, mesh_quality
>>> from core.vertex_placement import place_vertices
>>> x, y = np.meshgrid(np.arange(11.0), np.arange(11.0), indexing="ij")
>>> V = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
>>> i, j = np.meshgrid(np.arange(10), np.arange(10), indexing="ij")
>>> a = (i * 11 + j).ravel()
>>> quads = list(np.c_[a, a + 11, a + 12, a + 1])
>>> plane = TriMesh(V, np.r_[np.c_[a, a + 11, a + 12], np.c_[a, a + 12, a + 1]])
>>> inner = (x.ravel() % 10 > 0) & (y.ravel() % 10 > 0)
>>> jittered = V.copy()
>>> jittered[inner, :2] += np.random.default_rng(0).uniform(-0.25, 0.25, (inner.sum(), 2))
>>> none = np.zeros(plane.n_edges, dtype=bool)
>>> placed = place_vertices(plane, jittered, quads, 1.0, none, none)
>>> before, after = (mesh_quality(P, quads, plane, samples=1000).mean_angle_deviation for P in (jittered, placed))
>>> bool(after < 0.5 * before), bool(np.array_equal(placed[~inner], V[~inner]))
(True, True)
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .alignment import sharp_edges
from .quality import corner_angles, flipped_polygons, polygon_fans, polygons_by_degree
from .surface_search import closest_faces_and_points, closest_on_edges, closest_points


@dataclass(frozen=True)
class VertexPlacement:
    """The tuned settings of :func:`place_vertices`; lengths in grid spacings, angles in
    radians.

    Attributes
    ----------
    hold_near_sharp : float
        Squaring leaves vertices this near creases alone.
    tip_defect : float
        Angle defect of the input within a grid spacing that makes a tip squaring keeps.
    smooth_reach : float
        Distance from creases within which the later squaring rounds hold vertices.
    smooth_defect : float
        Angle defect within a grid spacing that the later rounds keep.
    smooth_rounds : int
        Later squaring rounds, away from creases and curved spots, in whole steps.
    project_every : int
        Squaring rounds per projection onto the input surface (the moves between go
        along its tangent plane).
    snap_defect : float
        Input vertices this sharp (angle defect) keep an output vertex on them.
    snap_reach : float
        How far an output vertex may move to reach such a tip.
    snap_crease : float
        Creases whose dihedral angle exceeds this (knife edges) keep output vertices on
        them. A vertex moved onto a crease distorts the quads around it, which pays only
        where quads across the crease would cut off most of it.
    crease_reach : float
        How far an output vertex may move to reach such a crease.
    fit_to_input_vertices : bool
        Fitting measures the polygons' sag at the input vertices beneath them as well as
        at their centroids (where the input is as coarse as the output, its vertices are
        where it strays farthest).
    """

    hold_near_sharp: float = 0.1
    tip_defect: float = 0.5
    smooth_reach: float = 0.5
    smooth_defect: float = 0.4
    smooth_rounds: int = 16
    project_every: int = 4
    snap_defect: float = 1.0
    snap_reach: float = 0.75
    snap_crease: float = float(np.radians(110))
    crease_reach: float = 0.5
    fit_to_input_vertices: bool = True


def place_vertices(mesh, V, faces, spacing, exact, detected, fit_surface=True, placement=VertexPlacement(),
                   progress=None):
    """The vertices of polygons on a mesh, placed to follow it.

    Output vertices move onto the input's spike tips and knife edges near them, the quads
    are squared up on the surface (vertices on the output's boundary and near creases and
    tips stay; away from those squaring goes on for longer, holding the irregular
    vertices and their neighbours), those bent over spikes straightened, and, with
    ``fit_surface``, the vertices fitted a little off the surface.

    Parameters
    ----------
    mesh : TriMesh
        The input surface.
    V : (n, 3) float64
        The polygons' vertices, on the surface.
    faces : list of (k,) int64
        The polygons, oriented as the input.
    spacing : float
        The polygons' typical side: the lengths of ``placement`` are in these units.
    exact, detected : (nE,) bool
        Input edges the polygons follow exactly (the boundary among them) and sharp
        edges they follow softly; the creases among both hold vertices near them.
    fit_surface : bool
        Fit the vertices off the surface (see :func:`_fit_to_surface`); False leaves
        every vertex on it.
    placement : VertexPlacement
    progress : callable(fraction, text), optional
        Called before every step; an exception it raises stops the placing.

    Returns
    -------
    (n, 3) float64
    """
    p = placement
    report = progress or (lambda fraction, text: None)
    V = np.array(V, dtype=np.float64)
    if not len(faces):
        return V
    report(0.0, "placing the vertices")
    creases = (exact & ~mesh.is_boundary_edge) | detected
    edges, outer, on_boundary = _polygon_edges(len(V), faces)
    V = _snap_to_tips(mesh, V, faces, on_boundary, p.snap_reach * spacing, p.snap_defect)
    keen = (exact & ~mesh.is_boundary_edge) | sharp_edges(mesh, p.snap_crease)
    V = _snap_to_creases(mesh, V, faces, edges, ~on_boundary & ~_on_tips(mesh, V, p.snap_defect), keen,
                         p.crease_reach * spacing)
    report(0.2, "squaring up the quads")
    held = _held_vertices(mesh, V, on_boundary, creases, p.hold_near_sharp * spacing, spacing, p.tip_defect)
    V = square_up(mesh, V, faces, held, project_every=p.project_every)
    report(0.4, "squaring up the quads")
    # away from creases and curved spots squaring goes on (smooth parts take longer),
    held = _held_vertices(mesh, V, on_boundary, creases, p.smooth_reach * spacing, spacing, p.smooth_defect)
    # and so do the irregular vertices and their neighbours, whose corners are not right
    irregular = (np.bincount(edges.ravel(), minlength=len(V)) != 4) & ~on_boundary
    held |= irregular
    held[edges[irregular[edges[:, 0]], 1]] = held[edges[irregular[edges[:, 1]], 0]] = True
    V = square_up(mesh, V, faces, held, rounds=p.smooth_rounds, step=1.0, project_every=p.project_every)
    report(0.6, "straightening bent quads")
    V = _unbend(mesh, V, faces, edges, on_boundary)
    if fit_surface:
        report(0.7, "fitting the vertices to the surface")
        kept = _on_tips(mesh, V, p.snap_defect)  # and the vertices on keen creases
        if keen.any():
            kept |= np.linalg.norm(closest_on_edges(mesh, keen, V) - V, axis=1) < 1e-12 * mesh.bounding_box_diagonal
        V = _fit_to_surface(mesh, V, faces, kept, edges[outer], p.fit_to_input_vertices,
                            lambda: report(0.7, "fitting the vertices to the surface"))
    return V


def _polygon_edges(n_vertices, faces):
    """((k, 2) int64 the undirected edges of polygons, (k,) bool those only one polygon
    uses, (n_vertices,) bool the vertices on them)."""
    ends = [np.zeros((0, 2), np.int64)]
    for _, corners in polygons_by_degree(faces):
        ends.append(np.stack([corners, np.roll(corners, -1, axis=1)], axis=2).reshape(-1, 2))
    edges, uses = np.unique(np.sort(np.concatenate(ends), axis=1), axis=0, return_counts=True)
    on_boundary = np.zeros(n_vertices, dtype=bool)
    on_boundary[edges[uses == 1].ravel()] = True
    return edges, uses == 1, on_boundary


def _snap_to_creases(mesh, V, faces, edges, movable, creases, reach):
    """(n, 3) float64 vertices with knife edges kept: every ``movable`` output vertex
    within ``reach`` of a crease ((nE,) bool input edges) moves onto its nearest point,
    unless a neighbour along an output edge ((k, 2) int64) that also moves would come
    within half their distance of it (two rows of the grid on either side of a crease
    would collapse onto it): then only the nearer of the two moves. Moves that turn a
    polygon over or squeeze it are taken back (:func:`_moved_unless_spoilt`). Quads
    across a crease otherwise cut it off."""
    V = np.array(V, dtype=np.float64)
    candidates = np.flatnonzero(movable)
    if not creases.any() or not len(candidates):
        return V
    feet = closest_on_edges(mesh, creases, V[candidates])
    distance = np.linalg.norm(feet - V[candidates], axis=1)
    near = distance < reach
    candidates, feet, distance = candidates[near], feet[near], distance[near]
    target = np.full((len(V), 3), np.nan)
    target[candidates] = feet
    gap = np.full(len(V), np.inf)
    gap[candidates] = distance
    both = np.flatnonzero(np.isfinite(gap[edges[:, 0]]) & np.isfinite(gap[edges[:, 1]]))
    u, w = edges[both, 0], edges[both, 1]
    collapsing = (np.linalg.norm(target[u] - target[w], axis=1) < 0.5 * np.linalg.norm(V[u] - V[w], axis=1))
    farther = np.where(gap[u[collapsing]] > gap[w[collapsing]], u[collapsing], w[collapsing])
    moving = np.zeros(len(V), dtype=bool)
    moving[candidates] = True
    moving[farther] = False
    return _moved_unless_spoilt(mesh, V, faces, target, moving)


def _moved_unless_spoilt(mesh, V, faces, target, moving, rounds=4):
    """(n, 3) float64 V with the ``moving`` vertices ((n,) bool) at ``target`` ((n, 3)),
    except around polygons the moves turn over or squeeze onto a line (see
    :func:`_squeezed`): each round takes the moves of their corners back."""
    moving = moving.copy()
    moved = V.copy()
    moved[moving] = target[moving]
    for _ in range(rounds):
        back = np.zeros(len(V), dtype=bool)
        for _, corners in polygons_by_degree(faces):
            touched = corners[moving[corners].any(axis=1)]
            if not len(touched):
                continue
            bad = _squeezed(V[touched], moved[touched])
            bad |= flipped_polygons(moved, list(touched), mesh) & ~flipped_polygons(V, list(touched), mesh)
            back[touched[bad].ravel()] = True
        back &= moving
        if not back.any():
            break
        moved[back], moving[back] = V[back], False
    return moved


def _squeezed(before, after, ratio=0.3):
    """(k,) bool polygons ((k, d, 3) corners before and after a move) one of whose
    corners' triangles (with the corners either side) shrank below ``ratio`` times its
    area before: corners moved onto one point or one line."""

    def corner_areas(P):
        return np.linalg.norm(np.cross(np.roll(P, -1, axis=1) - P, np.roll(P, 1, axis=1) - P), axis=2)

    return np.any(corner_areas(after) < ratio * corner_areas(before), axis=1)


def _unbend(mesh, V, faces, edges, on_boundary, rounds=8, step=0.25):
    """(n, 3) float64 vertices with the polygons bent over a spike straightened: the
    vertices of polygons whose normal points against the input's at their corners move a
    quarter of the way to the centroid of their neighbours and back onto the input
    surface, up to ``rounds`` times. ``edges``, ``on_boundary``: from
    :func:`_polygon_edges`; boundary vertices stay."""
    if not len(faces):
        return V
    count = np.bincount(edges.ravel(), minlength=len(V))
    V = np.array(V, dtype=np.float64)
    for _ in range(rounds):
        bad = flipped_polygons(V, faces, mesh)
        if not bad.any():
            break
        moving = np.unique(np.concatenate([faces[i] for i in np.flatnonzero(bad)]))
        moving = moving[~on_boundary[moving]]
        total = np.zeros_like(V)
        np.add.at(total, edges[:, 0], V[edges[:, 1]])
        np.add.at(total, edges[:, 1], V[edges[:, 0]])
        centroid = total[moving] / count[moving, None]
        V[moving] = closest_points(mesh, V[moving] + step * (centroid - V[moving]))
    return V


def square_up(mesh, V, faces, held, rounds=4, step=0.5, project_every=4):
    """Vertices moved towards right-angled quads, along the surface.

    Every quad corner aims at the nearest point, in the quad's plane, of the circle over
    the diagonal between its neighbours (where its angle is right, Thales); each vertex
    goes ``step`` of the way to the mean of its corners' aims, ``rounds`` times, and keeps
    the move only if it brings the corners of its quads closer to right angles (the sum
    of their deviations; all vertices move at once, so this is a rule, not a guarantee),
    so that later rounds do not undo earlier ones. The vertices go back onto the input
    surface every ``project_every`` rounds and at the end, and move along its tangent
    plane beneath them in between.

    Parameters
    ----------
    mesh : TriMesh
        The input surface.
    V : (n, 3) float64
    faces : list of (k,) int64
        Polygons; only the quads are squared.
    held : (n,) bool
        Vertices that stay.
    rounds : int
    step : float
    project_every : int

    Returns
    -------
    (n, 3) float64
    """
    by_degree = {corners.shape[1]: corners for _, corners in polygons_by_degree(faces)}
    quads = by_degree.get(4, np.zeros((0, 4), dtype=np.int64))
    V = np.array(V, dtype=np.float64)
    if not len(quads):
        return V
    count = np.bincount(quads.ravel(), minlength=len(V))
    moving = (count > 0) & ~held
    tangent = np.zeros_like(V)  # the input's normal beneath every vertex, for moves along it
    for r in range(rounds):
        P = V[quads]
        normal = np.cross(P[:, 2] - P[:, 0], P[:, 3] - P[:, 1])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
        aims = np.empty_like(P)
        for i in range(4):
            a, c = P[:, (i - 1) % 4], P[:, (i + 1) % 4]
            middle = (a + c) / 2
            out = P[:, i] - middle
            out -= np.einsum("ij,ij->i", out, normal)[:, None] * normal
            length = np.linalg.norm(out, axis=1, keepdims=True)
            radius = np.linalg.norm(c - a, axis=1, keepdims=True) / 2
            aims[:, i] = np.where(length > 0, middle + out * radius / np.maximum(length, 1e-300), P[:, i])
        aim = np.stack([np.bincount(quads.ravel(), aims[..., x].ravel(), minlength=len(V)) for x in range(3)], axis=1)
        shift = step * (aim[moving] / count[moving, None] - V[moving])
        moved = V.copy()
        if r % project_every == 0:
            face, moved[moving] = closest_faces_and_points(mesh, V[moving] + shift)
            tangent[moving] = mesh.face_normals[face]
        else:  # along the input's tangent plane: off it by the square of the (short) move
            n = tangent[moving]
            moved[moving] = V[moving] + shift - np.einsum("ij,ij->i", shift, n)[:, None] * n
        better = moving & _squarer(V, moved, quads)
        V[better] = moved[better]
    V[moving] = closest_points(mesh, V[moving])  # the moves along tangent planes, back onto the surface
    return V


def _squarer(before, after, quads):
    """(n,) bool vertices (before and after (n, 3) float64) whose quads ((q, 4) int64)
    have their corners closer to right angles after than before, in sum."""
    def deviations(P):
        return np.abs(corner_angles(P) - np.pi / 2).sum(axis=1)

    gain = deviations(before[quads]) - deviations(after[quads])
    return np.bincount(quads.ravel(), np.repeat(gain, 4), minlength=len(before)) > 0


def _held_vertices(mesh, V, on_boundary, sharp, reach, tip_reach, tip_defect):
    """(n,) bool output vertices that squaring must not move: on the output's boundary
    (``on_boundary``), within ``reach`` of a crease (``sharp`` (nE,) bool input edges), or
    where the input's inner vertices within ``tip_reach`` hold more than ``tip_defect``
    radians of angle defect together (a tip or a saddle curved tightly against the
    grid)."""
    held = on_boundary.copy()
    inner = np.flatnonzero(~mesh.is_boundary_vertex)
    pairs = cKDTree(V).sparse_distance_matrix(cKDTree(mesh.V[inner]), tip_reach, output_type="coo_matrix")
    curvature = np.bincount(pairs.row, mesh.angle_defects[inner[pairs.col]], minlength=len(V))
    held |= np.abs(curvature) > tip_defect
    if sharp.any():
        a, b = mesh.V[mesh.EV[sharp, 0]], mesh.V[mesh.EV[sharp, 1]]
        samples = np.ceil(np.linalg.norm(b - a, axis=1) / (0.2 * reach)).astype(np.int64) + 1
        first = np.repeat(np.cumsum(samples) - samples, samples)
        t = (np.arange(samples.sum()) - first) / np.repeat(samples - 1, samples)
        points = np.repeat(a, samples, axis=0) * (1 - t[:, None]) + np.repeat(b, samples, axis=0) * t[:, None]
        held |= cKDTree(points).query(V)[0] < reach
    return held


def _on_tips(mesh, V, defect):
    """(n,) bool output vertices that lie on a spike tip (see :func:`_spike_tips`)."""
    tips = mesh.V[_spike_tips(mesh, defect)]
    return cKDTree(tips).query(V)[0] == 0 if len(tips) else np.zeros(len(V), dtype=bool)


def _spike_tips(mesh, defect):
    """(k,) int64 inner input vertices with more than ``defect`` radians of angle defect."""
    return np.flatnonzero((mesh.angle_defects > defect) & ~mesh.is_boundary_vertex)


def _snap_to_tips(mesh, V, faces, on_boundary, reach, defect):
    """(n, 3) float64 vertices with spike tips kept: for every inner input vertex whose
    angle defect exceeds ``defect`` radians (sharpest first), the nearest output vertex off the
    output's boundary (``on_boundary``) within ``reach`` not yet taken moves onto it
    (quads around a spike otherwise cut its tip), unless that turns a polygon over or
    squeezes it (:func:`_moved_unless_spoilt`)."""
    V = np.array(V, dtype=np.float64)
    tips = _spike_tips(mesh, defect)
    inner = np.flatnonzero(~on_boundary)
    if not len(tips) or not len(inner):
        return V
    tips = tips[np.argsort(-mesh.angle_defects[tips], kind="stable")]
    distance, nearest = cKDTree(V[inner]).query(mesh.V[tips])
    taken = np.zeros(len(inner), dtype=bool)
    target = V.copy()
    for tip, d, k in zip(tips, distance, nearest):  # a few tips per mesh
        if d < reach and not taken[k]:
            taken[k] = True
            target[inner[k]] = mesh.V[tip]
    moving = np.zeros(len(V), dtype=bool)
    moving[inner[taken]] = True
    return _moved_unless_spoilt(mesh, V, faces, target, moving)


def _polygon_sags(mesh, V, faces, centroid_sag, checkpoint=lambda: None):
    """(p, 3) float64 the sag of every polygon (V (n, 3), faces) under the input surface:
    the signed offsets along its normal from the surface of its corners (0: they lie on
    it), of its centroid (``centroid_sag`` (p, 3), centroid minus nearest input point)
    and of the input vertices nearest to it (polygon minus vertex; those whose normal is
    within 60 degrees of its own) span [lo, hi]; the sag is (lo + hi) along its normal.
    Where the input is as coarse as the output its vertices, not the centroids, are
    where it strays farthest from the polygons. ``checkpoint()`` is called between
    batches of ``_SEARCH_BATCH`` input vertices."""
    fans, owner = polygon_fans(V, faces)
    P = V[fans.F]
    normals = np.zeros((len(faces), 3))
    np.add.at(normals, owner, np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]))
    normals /= np.maximum(np.linalg.norm(normals, axis=1), 1e-300)[:, None]
    used = mesh.is_referenced
    points = mesh.V[used]
    triangle, foot = np.zeros(len(points), dtype=np.int64), np.zeros_like(points)
    for start in range(0, len(points), _SEARCH_BATCH):
        batch = slice(start, start + _SEARCH_BATCH)
        triangle[batch], foot[batch] = closest_faces_and_points(fans, points[batch])
        checkpoint()
    polygon = owner[triangle]
    facing = np.einsum("ij,ij->i", mesh.vertex_normals[used], normals[polygon]) > 0.5
    polygon = polygon[facing]
    offset = np.einsum("ij,ij->i", foot[facing] - mesh.V[used][facing], normals[polygon])
    middle = np.einsum("ij,ij->i", centroid_sag, normals)
    hi, lo = np.maximum(middle, 0.0), np.minimum(middle, 0.0)
    np.maximum.at(hi, polygon, offset)
    np.minimum.at(lo, polygon, offset)
    return (hi + lo)[:, None] * normals


_SEARCH_BATCH = 100_000  # input vertices looked up at a time, the progress called in between


def _fit_to_surface(mesh, V, faces, held, boundary_edges, to_input_vertices=True, checkpoint=lambda: None):
    """(n, 3) float64 vertices moved off the input surface so that the polygons follow it
    as closely in their middles as at their corners: every vertex moves against half the
    mean sag of the polygons around it (:func:`_polygon_sags`; of their centroids
    alone without ``to_input_vertices``). A polygon's middle sags
    below a convex surface by its bend when its corners lie on it; fitted, the corners
    lie above by half as much and the middle below by the other half, the least largest
    distance where the surface bends alike around. The vertices of the output's
    boundary edges ((b, 2) int64) do the same with the input's boundary: they move against
    half the mean offset of their edges' midpoints from it, so that the edges straddle a
    curved boundary instead of cutting inside it. ``held`` (n,) bool vertices stay; moves
    that turn a polygon over are taken back. ``checkpoint()`` is called between the
    steps."""
    if not len(faces):
        return V
    ids = np.concatenate([np.asarray(f, dtype=np.int64) for f in faces])
    owner = np.repeat(np.arange(len(faces)), [len(f) for f in faces])
    centroids = np.zeros((len(faces), 3))
    np.add.at(centroids, owner, V[ids])
    centroids /= np.bincount(owner, minlength=len(faces))[:, None]
    sag = centroids - closest_points(mesh, centroids)
    if to_input_vertices:
        sag = _polygon_sags(mesh, V, faces, sag, checkpoint)
    offset = np.zeros_like(V)
    np.add.at(offset, ids, sag[owner])
    fitted = V - 0.5 * offset / np.maximum(np.bincount(ids, minlength=len(V)), 1)[:, None]
    if len(boundary_edges) and mesh.is_boundary_edge.any():
        middles = V[boundary_edges].mean(axis=1)
        sag = middles - closest_on_edges(mesh, mesh.is_boundary_edge, middles)
        ends = boundary_edges.ravel()
        offset = np.stack([np.bincount(ends, np.repeat(sag[:, x], 2), minlength=len(V)) for x in range(3)], axis=1)
        count = np.bincount(ends, minlength=len(V))
        fitted[count > 0] = V[count > 0] - 0.5 * offset[count > 0] / count[count > 0, None]
    fitted[held] = V[held]
    for _ in range(4):  # each round takes back the moves around the polygons turned over
        turned = np.flatnonzero(flipped_polygons(fitted, faces, mesh))
        if not len(turned):
            break
        back = np.unique(np.concatenate([faces[i] for i in turned]))
        fitted[back] = V[back]
    return fitted


