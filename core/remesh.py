"""Field-aligned quad remeshing: field design, seamless integration, isoline meshing."""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
import time

import numpy as np
from scipy.spatial import cKDTree

from .alignment import edge_constraints, sharp_edges
from .cone_splitting import split_cones
from .curvature import principal_curvature
from .errors import DirectionalError, FieldError
from .index_prescription import IndexPrescriptionSolver
from .isoline_mesh import mesh_isolines
from .matching import principal_matching
from .power_field import power_field, unit_power_field
from .quality import (closest_faces_and_points, closest_points, corner_angles, flipped_polygons, polygon_fans,
                      polygons_by_degree)
from .seamless import seamless_integration
from .symmetry import mirror_symmetry, symmetric_power_field
from .tangent_bundle import FaceTangentBundle


_FEATURE_SMOOTHING = 2  # rounds of averaging along detected sharp features (rocker arm at
# 3,000 faces: 45 singularities instead of 59; see edge_constraints)
_FEATURE_WEIGHT = 1.0  # soft alignment to detected sharp features, against the field's smoothness
_CANCEL = 0.5  # grid spacings
_FIRM = 1e3  # alignment weight that stands for "exactly" among soft ones
_HOLD_NEAR_SHARP = 0.1  # grid spacings: squaring leaves vertices this near sharp edges alone
_TIP_DEFECT = 0.5  # radians of angle defect within a grid spacing that make a tip squaring keeps
_SMOOTH_REACH = 0.5  # grid spacings from creases within which the later squaring rounds hold vertices
_SMOOTH_DEFECT = 0.4  # radians of angle defect within a grid spacing that the later rounds keep
_SMOOTH_ROUNDS = 16  # later squaring rounds, away from creases and curved spots, whole steps
_PROJECT_EVERY = 4  # squaring rounds per projection onto the input surface (moves between go along its tangent plane)
_SNAP_DEFECT = 1.0  # radians: input vertices this sharp keep an output vertex on them
_SNAP_REACH = 0.75  # grid spacings an output vertex may move to reach a tip
# Creases this sharp (knife edges) keep output vertices on them. A vertex moved onto a
# crease distorts the quads around it, which pays only where quads across the crease
# would cut off most of it (decimated knight at 3,000 quads: from 60 degrees the mean
# angle deviation grows by 0.9 degrees, from 110 by 0.08, for the same -0.33% Hausdorff).
_SNAP_CREASE = np.radians(110)
_CREASE_REACH = 0.5  # grid spacings an output vertex may move to reach such a crease
_MAX_TURN = np.radians(20)  # across one edge, beyond which soft feature alignment is dropped
_UNIT_FLOW = 3.0  # squared grid spacings of heat flow per step towards a unit field (unit_power_field)
_RELAX_ROUNDS = 20  # heat-flow steps that relax a field following features (relax_field)


@dataclass(frozen=True, eq=False)
class QuadRemesh:
    """Result of :func:`quad_remesh`.

    V : (n, 3) float64; faces : list of (k,) int64 polygons (all quads when ``pure_quad``).
    pure_quad : bool, whether every singularity landed on a grid point.
    message : str, what happened, for the user.
    singularities : int; times : dict of seconds per stage.
    """

    V: np.ndarray
    faces: list
    pure_quad: bool
    message: str
    singularities: int
    times: dict


def merge_triangle_pairs(faces):
    """Faces with every pair of triangles that share an edge merged into one quad.

    A +1/2 cone of a cross field is a grid point where only two isolines meet; the mesher
    keeps no vertex there, and the two quads around it come out as two triangles sharing
    the edge across the cone. faces : list of (k,) int64 polygons, consistently oriented.
    """
    triangles = [i for i, f in enumerate(faces) if len(f) == 3]
    if len(triangles) < 2:
        return faces
    owner = {}  # directed edge (a, b) of a triangle -> the triangle
    for i in triangles:
        f = faces[i]
        for k in range(3):
            owner[(int(f[k]), int(f[(k + 1) % 3]))] = i
    merged, quads = set(), {}  # first triangle of a pair -> the quad in its place
    for i in triangles:
        if i in merged:
            continue
        f = faces[i]
        for k in range(3):
            p, q, r = int(f[k]), int(f[(k + 1) % 3]), int(f[(k + 2) % 3])
            j = owner.get((p, r))  # the triangle across the edge r -> p
            if j is not None and j != i and j not in merged:
                s = next(int(v) for v in faces[j] if v != p and v != r)
                if s not in (p, q, r):
                    quads[i] = np.array([p, q, r, s], dtype=np.int64)
                    merged.update((i, j))
                    break
    return [quads.get(i, f) for i, f in enumerate(faces) if i in quads or i not in merged]


def _on_boundary(mesh, polygons):
    """(nV,) bool: output vertices on the input's boundary (a zero barycentric coordinate
    opposite a boundary edge)."""
    face, bary = polygons.vertex_face, polygons.vertex_barycentric
    on = np.zeros(len(face), dtype=bool)
    for k in range(3):
        on |= (bary[:, k] == 0) & mesh.is_boundary_edge[mesh.FE[face, (k + 1) % 3]]
    return on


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


def _closest_on_edges(mesh, chosen, points, candidates=8):
    """(k, 3) float64 the point of the chosen input edges ((nE,) bool) nearest to every
    point (k, 3), among the ``candidates`` chosen edges with the nearest midpoints."""
    ends = mesh.EV[chosen]
    a, b = mesh.V[ends[:, 0]], mesh.V[ends[:, 1]]
    k = min(candidates, len(ends))
    near = cKDTree(0.5 * (a + b)).query(points, k=k)[1].reshape(len(points), k)
    d = b[near] - a[near]  # (k_points, k, 3)
    t = np.einsum("pkx,pkx->pk", points[:, None, :] - a[near], d) / np.maximum(np.einsum("pkx,pkx->pk", d, d), 1e-300)
    feet = a[near] + np.clip(t, 0.0, 1.0)[..., None] * d
    best = np.argmin(np.linalg.norm(feet - points[:, None, :], axis=2), axis=1)
    return feet[np.arange(len(points)), best]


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
    feet = _closest_on_edges(mesh, creases, V[candidates])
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


def _square_up(mesh, V, faces, held, rounds=4, step=0.5):
    """(n, 3) float64 vertices moved towards right-angled quads: every quad corner aims at
    the nearest point, in the quad's plane, of the circle over the diagonal between its
    neighbours (where its angle is right, Thales), each vertex goes ``step`` of the way to
    the mean of its corners' aims, ``rounds`` times, and keeps the move if it brings the
    corners of its quads closer to right angles (the sum of their deviations; all
    vertices move at once, so this is a rule, not a guarantee). Moves that would not are
    left out, so that rounds do not undo what earlier ones did (at 3,000 faces, 16 whole
    steps: the UV sphere 4.0 -> 3.0 degrees mean deviation, the knight 8.9 -> 8.4;
    without the rule the knight gets worse after 16 half steps). The vertices go back
    onto the input surface every ``_PROJECT_EVERY`` rounds and at the end, and along its
    tangent plane beneath them in between (half the time on Suzanne-63k, the same
    quads). ``held`` (n,) bool vertices stay."""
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
        if r % _PROJECT_EVERY == 0:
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


def _on_tips(mesh, V):
    """(n,) bool output vertices that lie on a spike tip."""
    tips = mesh.V[_spike_tips(mesh)]
    return cKDTree(tips).query(V)[0] == 0 if len(tips) else np.zeros(len(V), dtype=bool)


def _spike_tips(mesh):
    """(k,) int64 inner input vertices with more than 1 rad of angle defect."""
    return np.flatnonzero((mesh.angle_defects > _SNAP_DEFECT) & ~mesh.is_boundary_vertex)


def _snap_to_tips(mesh, V, faces, on_boundary, reach):
    """(n, 3) float64 vertices with spike tips kept: for every inner input vertex whose
    angle defect exceeds 1 rad (sharpest first), the nearest output vertex off the
    output's boundary (``on_boundary``) within ``reach`` not yet taken moves onto it
    (quads around a spike otherwise cut its tip), unless that turns a polygon over or
    squeezes it (:func:`_moved_unless_spoilt`)."""
    V = np.array(V, dtype=np.float64)
    tips = _spike_tips(mesh)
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


def _smoothed(bundle, values, rounds):
    """(nF,) float64 per-face values averaged with their neighbours ``rounds`` times."""
    adj = bundle.adjacency
    counts = 1 + np.bincount(adj.ravel(), minlength=bundle.n_spaces)
    for _ in range(rounds):
        total = values.copy()
        np.add.at(total, adj[:, 0], values[adj[:, 1]])
        np.add.at(total, adj[:, 1], values[adj[:, 0]])
        values = total / counts
    return values


def _keeping_the_count(mesh, density):
    """The density scaled so that ``sum(A d^2) = sum(A)``: the quad count stays."""
    area = mesh.face_areas
    return density / np.sqrt(np.sum(area * density ** 2) / area.sum())


def curvature_density(mesh, bundle, adaptive, smoothing=10):
    """(nF,) float64 per-face density multiplier for adaptive quads.

    The curvature magnitude ``sqrt(k1^2 + k2^2)`` per face, smoothed by ``smoothing``
    rounds of averaging with the neighbours, gives ``d = (c / mean c) ** adaptive``
    (clipped to [1/4, 4]), scaled so that ``sum(A d^2) = sum(A)``: the quad count stays.
    """
    if not 0 <= adaptive <= 1:
        raise FieldError("The adaptive density must be between 0 and 1.")
    pc = principal_curvature(bundle)
    c = _smoothed(bundle, np.sqrt(pc.k_max ** 2 + pc.k_min ** 2), smoothing)
    area = mesh.face_areas
    mean = np.sum(area * c) / area.sum()
    return _keeping_the_count(mesh, np.clip((np.maximum(c, 1e-12 * mean) / mean) ** adaptive, 0.25, 4.0))


def chord_density(bundle, spacing, tolerance, smoothing=10):
    """(nF,) float64 density multiplier (1 or more, unnormalized) that keeps quads within
    ``tolerance`` (a length) of a curved surface, or None where none need to be denser.

    A quad of side s across a curvature k (the larger principal curvature, smoothed by
    ``smoothing`` rounds of averaging with the neighbours) strays from the surface by
    about k s^2 / 4 (its diagonal, s sqrt 2, as a chord of a circle of radius 1 / k);
    where that exceeds the tolerance its side shrinks to ``sqrt(4 tolerance / k)``, at
    most by a third (more makes a grid that rounds less readily onto the integers). Only
    triangles smaller than half a quad count: larger ones are flat pieces of the surface,
    which their estimated curvature is not.
    """
    pc = principal_curvature(bundle)
    k = _smoothed(bundle, np.maximum(np.abs(pc.k_max), np.abs(pc.k_min)), smoothing)
    density = np.clip(np.sqrt(k * spacing ** 2 / (4 * tolerance)), 1.0, 1.5)
    side = np.sqrt(4 * bundle.mesh.face_areas / np.sqrt(3))  # of an equilateral triangle of that area
    density[side > spacing / 2] = 1.0
    return density if np.any(density > 1) else None


def _integrate(field, spacing, align_boundary, density, injective, progress):
    """(SeamlessIntegration or None, pure): the field integrated with its cones on grid
    points (pure when they all are, and the boundary on isolines where asked), else with
    real singular values, else with the boundary off the isolines.

    Where batch rounding leaves cones or boundary vertices off the grid, or folds, the
    cones are rounded again one at a time (greedy, slower) and the better result kept:
    rounding is discrete, and another order often succeeds where one fails (Suzanne-63k
    with its triangles in a random order: folds and quad-dominant, pure with greedy).
    Rounding again next to folds (``reround``) stays off: on the knight at 1,000 faces it
    removed the one fold left but took 80% longer (10 -> 18 s), and on Suzanne once from
    loop triangles more than twice as long (7.7 -> 17 s) for the same mesh."""
    def faults(integration):
        return (integration.unrounded_singularities + integration.unrounded_boundary, integration.flipped)

    def attempt(round_singularities, on_isolines, rounding):
        try:
            return seamless_integration(field, scale=1.0 / spacing, round_singularities=round_singularities,
                                        rounding=rounding, density=density, injective=injective,
                                        boundary_isolines=on_isolines, reround=False, progress=progress)
        except DirectionalError:
            return None

    for round_singularities, on_isolines in ((True, align_boundary), (False, align_boundary), (False, False)):
        integration = attempt(round_singularities, on_isolines, "batch")
        if round_singularities and (integration is None or faults(integration) != (0, 0)):
            again = attempt(round_singularities, on_isolines, "greedy")
            if again is not None and (integration is None or faults(again) < faults(integration)):
                integration = again
        if integration is not None:
            return integration, bool(round_singularities and faults(integration)[0] == 0)
    return None, False


def _polygon_sags(mesh, V, faces, centroid_sag):
    """(p, 3) float64 the sag of every polygon (V (n, 3), faces) under the input surface:
    the signed offsets along its normal from the surface of its corners (0: they lie on
    it), of its centroid (``centroid_sag`` (p, 3), centroid minus nearest input point)
    and of the input vertices nearest to it (polygon minus vertex; those whose normal is
    within 60 degrees of its own) span [lo, hi]; the sag is (lo + hi) along its normal.
    Where the input is as coarse as the output its vertices, not the centroids, are
    where it strays farthest from the polygons."""
    fans, owner = polygon_fans(V, faces)
    P = V[fans.F]
    normals = np.zeros((len(faces), 3))
    np.add.at(normals, owner, np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]))
    normals /= np.maximum(np.linalg.norm(normals, axis=1), 1e-300)[:, None]
    used = mesh.is_referenced
    triangle, foot = closest_faces_and_points(fans, mesh.V[used])
    polygon = owner[triangle]
    facing = np.einsum("ij,ij->i", mesh.vertex_normals[used], normals[polygon]) > 0.5
    polygon = polygon[facing]
    offset = np.einsum("ij,ij->i", foot[facing] - mesh.V[used][facing], normals[polygon])
    middle = np.einsum("ij,ij->i", centroid_sag, normals)
    hi, lo = np.maximum(middle, 0.0), np.minimum(middle, 0.0)
    np.maximum.at(hi, polygon, offset)
    np.minimum.at(lo, polygon, offset)
    return (hi + lo)[:, None] * normals


def _fit_to_surface(mesh, V, faces, held, boundary_edges):
    """(n, 3) float64 vertices moved off the input surface so that the polygons follow it
    as closely in their middles as at their corners: every vertex moves against half the
    mean sag of the polygons around it (:func:`_polygon_sags`). A polygon's middle sags
    below a convex surface by its bend when its corners lie on it; fitted, the corners
    lie above by half as much and the middle below by the other half, the least largest
    distance where the surface bends alike around. The vertices of the output's
    boundary edges ((b, 2) int64) do the same with the input's boundary: they move against
    half the mean offset of their edges' midpoints from it, so that the edges straddle a
    curved boundary instead of cutting inside it. ``held`` (n,) bool vertices stay; moves
    that turn a polygon over are taken back."""
    if not len(faces):
        return V
    ids = np.concatenate([np.asarray(f, dtype=np.int64) for f in faces])
    owner = np.repeat(np.arange(len(faces)), [len(f) for f in faces])
    centroids = np.zeros((len(faces), 3))
    np.add.at(centroids, owner, V[ids])
    centroids /= np.bincount(owner, minlength=len(faces))[:, None]
    sag = _polygon_sags(mesh, V, faces, centroids - closest_points(mesh, centroids))
    offset = np.zeros_like(V)
    np.add.at(offset, ids, sag[owner])
    fitted = V - 0.5 * offset / np.maximum(np.bincount(ids, minlength=len(V)), 1)[:, None]
    if len(boundary_edges) and mesh.is_boundary_edge.any():
        middles = V[boundary_edges].mean(axis=1)
        sag = middles - _closest_on_edges(mesh, mesh.is_boundary_edge, middles)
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


def _designs(mesh, bundle, spacing, exact, detected, guide_faces, guide_directions, curvature_weight, symmetry,
             relax=False):
    """The 4-fields to integrate, in order of preference: following the ``exact`` edges
    ((nE,) bool) and the guides exactly, the ``detected`` sharp ones ((nE,) bool) softly
    (see :func:`quad_remesh`). With ``relax`` the fields are relaxed towards unit length
    with their constraints kept (:func:`unit_power_field`), and those as first designed
    follow as fallbacks."""
    f_e, d_e = edge_constraints(mesh, exact) if exact.any() else (np.zeros(0, np.int64), np.zeros((0, 3)))
    if guide_faces is not None and len(guide_faces):
        guide_faces = np.asarray(guide_faces, dtype=np.int64)
        keep = ~np.isin(f_e, guide_faces)
        f_e = np.r_[f_e[keep], guide_faces]
        d_e = np.r_[d_e[keep], np.asarray(guide_directions, dtype=np.float64).reshape(-1, 3)]
    firm = len(f_e)  # the first firm constraints are followed exactly, the rest (sharp features) softly
    sharp = detected & ~exact
    if sharp.any():
        # detected features zig-zag on coarse meshes: follow their smoothed direction
        f_s, d_s = edge_constraints(mesh, sharp, smoothing=_FEATURE_SMOOTHING)
        keep = ~np.isin(f_s, f_e)
        f_e, d_e = np.r_[f_e, f_s[keep]], np.r_[d_e, d_s[keep]]
    strength = np.r_[np.full(firm, _FIRM), np.full(len(f_e) - firm, _FEATURE_WEIGHT)]
    if symmetry is not None:
        if curvature_weight > 0:
            raise FieldError("Symmetric remeshing does not take curvature alignment.")
        mirror = mirror_symmetry(bundle, symmetry[0], symmetry[1], tolerance=1e-3 * mesh.bounding_box_diagonal)
        return [symmetric_power_field(bundle, 4, mirror, f_e, d_e)]  # relaxing would break the symmetry
    if not len(f_e) and curvature_weight <= 0:
        return [unit_power_field(power_field(bundle, 4), _UNIT_FLOW * spacing ** 2)]
    designed = {}  # id of each relaxed field: the field as designed

    def soft(spaces, directions, weights, hard=False):
        field = power_field(bundle, 4, spaces, directions, hard=hard, weights=None if hard else weights)
        if not relax:
            return field
        relaxed = unit_power_field(field, _UNIT_FLOW * spacing ** 2, _RELAX_ROUNDS, spaces, directions, weights)
        designed[id(relaxed)] = field
        return relaxed

    directions = bundle.to_intrinsic(f_e, d_e)
    designs = None
    if curvature_weight > 0:
        pc = principal_curvature(bundle)
        faces = np.arange(bundle.n_spaces)
        all_directions, weights = pc.d_max.copy(), curvature_weight * pc.confidence + 1e-6
        all_directions[f_e] = directions
        weights[f_e] = strength
        field = soft(faces, all_directions, weights)
    elif firm < len(f_e):
        field = soft(f_e, directions, strength)
        # Where soft features disagree (creases meeting at a corner) the field may turn by
        # tens of degrees across one edge, which quads cannot follow: the map collapses
        # there. The faces around such edges are left free; the field as designed stays
        # the second choice, should the freed one not round onto the grid.
        soft_ones = np.arange(len(f_e)) >= firm
        turning = np.abs(principal_matching(field.to_raw()).effort) / 4 > _MAX_TURN
        free = soft_ones & np.isin(f_e, bundle.adjacency[turning].ravel())
        if free.any():
            keep = ~free
            designs = [soft(f_e[keep], directions[keep], strength[keep]), field]
    else:
        field = soft(f_e, directions, strength, hard=True)
    designs = designs or [field]
    return designs + [designed[id(f)] for f in designs if id(f) in designed]


def _density(mesh, bundle, spacing, adaptive, chord_tolerance):
    """(nF,) float64 density multiplier of the quads (None: uniform), from the adaptive
    density and the chord tolerance (see :func:`quad_remesh`)."""
    density = curvature_density(mesh, bundle, adaptive) if adaptive > 0 else None
    denser = chord_density(bundle, spacing, chord_tolerance * mesh.bounding_box_diagonal) if chord_tolerance else None
    if denser is not None:
        density = _keeping_the_count(mesh, denser * (1.0 if density is None else density))
    return density


def quad_remesh(mesh, target_faces, sharp_angle=np.radians(40), align_boundary=True, curvature_weight=0.0,
                feature_edges=None, guide_faces=None, guide_directions=None, symmetry=None, adaptive=0.0,
                chord_tolerance=0.008, fit_surface=True, injective=True, relax_field=False, progress=None):
    """Quad mesh of about ``target_faces`` faces, aligned to features, on a TriMesh.

    A 4-field is designed and its cones split, integrated seamlessly with the cones on
    grid points and meshed along the integer isolines. Then output vertices move onto the
    input's spike tips near them, the quads are squared up on the surface (vertices on the
    boundary and near creases and tips stay), those bent over spikes straightened, and
    the vertices fitted to the surface (``fit_surface``).

    Parameters
    ----------
    mesh : TriMesh
    target_faces : int
    sharp_angle : float or None
        Edges whose dihedral angle exceeds it are followed softly (the field may turn away
        where following them would cost singularities; exactly with a ``symmetry`` plane),
        along the chains' smoothed direction (None: none).
    align_boundary : bool
        Follow the boundary exactly, with it on integer isolines (the polygons along it
        become quads; see ``seamless_integration(boundary_isolines=True)``).
    curvature_weight : float
        Soft alignment to principal curvature directions (0: off).
    feature_edges : (nE,) bool, optional
        More edges to follow exactly (e.g. the user's marked edges).
    guide_faces, guide_directions : (k,) int64 and (k, 3) float, optional
        More directions to follow exactly, e.g. from :func:`stroke_constraints`.
    symmetry : (point, normal), optional
        A mirror plane of the mesh: the field is made mirror-symmetric (the quads follow
        it; the integer grid itself is not forced to be symmetric). Not combined with
        curvature alignment.
    adaptive : float in [0, 1]
        How much the quad size follows curvature: 0 uniform, 1 quads shrink in
        proportion to the (smoothed) curvature, at the same total count.
    chord_tolerance : float or None
        Quads shrink where, at the target size, they would stray from a curved surface
        by more than this fraction of the bounding-box diagonal (at most to two thirds of
        their size; the others grow a little to keep the count; None: off). See
        :func:`chord_density`.
    fit_surface : bool
        Place the vertices slightly off the input surface, on its convex side, so that
        the quads' middles, and the input's vertices beneath them, stray from it no more
        than their corners (about half the distance of quads with their corners on it
        where it is curved), and the boundary vertices likewise off a curved boundary, on
        its outer side; spike tips stay where they are (see :func:`_fit_to_surface`).
        False: every vertex on the surface, the boundary's on the input's boundary.
    injective : bool
        Remove fold-overs from the parameterization before meshing (see
        :func:`seamless_integration`); folds make overlapping, non-manifold quads.
    relax_field : bool
        Relax a field that follows features, boundaries or guides towards unit length,
        with them kept as soft constraints (:func:`unit_power_field`): where they
        disagree its magnitude no longer fades, so its cones spread out instead of
        gathering there. On organic shapes the quads come closer to squares (at 3,000
        faces, mean angle deviation: Suzanne-63k 6.3 -> 4.1 degrees, Suzanne-15.7k
        4.9 -> 3.6, the knight 8.4 -> 7.3); on CAD parts and along boundaries, where the
        cones belong at the corners, it can do worse (vase 1.9 -> 2.2), and relaxing and
        rounding the spread cones take longer (Suzanne-63k: about 1.3 s more). The fields as
        designed remain the fallbacks. Fields on meshes without features are relaxed
        always.
    progress : callable(fraction, text), optional
        Called before every stage; an exception it raises stops the remeshing.

    Returns
    -------
    QuadRemesh. When the singularities cannot all be placed on grid points the result is
    quad-dominant (a few other polygons) and ``message`` says so; no exception is raised
    for that.
    """
    if int(target_faces) < 4:
        raise FieldError("Ask for at least 4 faces.")
    report = progress or (lambda fraction, text: None)
    times = {}
    t = time.perf_counter()
    report(0.0, "designing the field")
    bundle = FaceTangentBundle(mesh)
    spacing = np.sqrt(mesh.face_areas.sum() / int(target_faces))
    exact = np.zeros(mesh.n_edges, dtype=bool)  # followed edge by edge
    if align_boundary:
        exact |= mesh.is_boundary_edge
    if feature_edges is not None:
        exact |= np.asarray(feature_edges, dtype=bool)
    detected = sharp_edges(mesh, sharp_angle) if sharp_angle is not None else np.zeros(mesh.n_edges, dtype=bool)
    with ThreadPoolExecutor(max_workers=1) as pool:
        # the field's factorization releases the GIL: the quad density is found, the cone
        # splitting's system factorized and the input's closest-point search built meanwhile
        density = pool.submit(_density, mesh, bundle, spacing, adaptive, chord_tolerance)
        prescription = pool.submit(lambda: IndexPrescriptionSolver(bundle, 4).prepare_rotations())
        search = pool.submit(lambda: (mesh.face_cover.levels, mesh.edge_frames))
        designs = _designs(mesh, bundle, spacing, exact, detected, guide_faces, guide_directions, curvature_weight,
                           symmetry, relax_field)
        density, prescription = density.result(), prescription.result()
        search.result()
    times["field"] = time.perf_counter() - t

    t = time.perf_counter()
    report(0.2, "integrating")
    integration, pure = None, False
    for design in designs:
        # +2/4 cones make doublets, +3/4 ones a quad folded onto itself; opposite cones
        # much closer than a quad fold the quads between them
        candidate = split_cones(principal_matching(design.to_raw()), cancel_within=_CANCEL * spacing,
                                prescription=prescription)
        result, rounded = _integrate(candidate, spacing, align_boundary, density, injective,
                                     lambda fraction, text: report(0.5 + 0.2 * fraction, text))
        # cones on the grid first, then fewer folds (a fold leaves regions open)
        if result is not None and (integration is None
                                   or (rounded, -result.flipped) > (pure, -integration.flipped)):
            integration, pure, field = result, rounded, candidate
        if pure and integration.flipped == 0:
            break
    if integration is None:
        raise FieldError("The field could not be integrated seamlessly.")
    times["integration"] = time.perf_counter() - t

    t = time.perf_counter()
    report(0.7, "meshing the isolines")
    polygons = mesh_isolines(integration, mesh)
    polygons = replace(polygons, faces=merge_triangle_pairs(polygons.faces))
    creases = (exact & ~mesh.is_boundary_edge) | detected
    edges, outer, on_boundary = _polygon_edges(len(polygons.V), polygons.faces)
    V = _snap_to_tips(mesh, polygons.V, polygons.faces, on_boundary, _SNAP_REACH * spacing)
    keen = (exact & ~mesh.is_boundary_edge) | sharp_edges(mesh, _SNAP_CREASE)
    V = _snap_to_creases(mesh, V, polygons.faces, edges, ~on_boundary & ~_on_tips(mesh, V), keen,
                         _CREASE_REACH * spacing)
    held = _held_vertices(mesh, V, on_boundary, creases, _HOLD_NEAR_SHARP * spacing, spacing, _TIP_DEFECT)
    V = _square_up(mesh, V, polygons.faces, held)
    # away from creases and curved spots squaring goes on (smooth parts take longer),
    held = _held_vertices(mesh, V, on_boundary, creases, _SMOOTH_REACH * spacing, spacing, _SMOOTH_DEFECT)
    # and so do the irregular vertices and their neighbours, whose corners are not right
    irregular = (np.bincount(edges.ravel(), minlength=len(V)) != 4) & ~on_boundary
    held |= irregular
    held[edges[irregular[edges[:, 0]], 1]] = held[edges[irregular[edges[:, 1]], 0]] = True
    V = _square_up(mesh, V, polygons.faces, held, rounds=_SMOOTH_ROUNDS, step=1.0)
    V = _unbend(mesh, V, polygons.faces, edges, on_boundary)
    if fit_surface:
        kept = _on_tips(mesh, V)  # and the vertices on keen creases
        if keen.any():
            kept |= np.linalg.norm(_closest_on_edges(mesh, keen, V) - V, axis=1) < 1e-12 * mesh.bounding_box_diagonal
        V = _fit_to_surface(mesh, V, polygons.faces, kept, edges[outer])
    times["meshing"] = time.perf_counter() - t
    degrees = polygons.face_degrees
    quads = float(np.mean(degrees == 4)) if len(degrees) else 0.0
    pure_quad = bool(pure and quads == 1.0 and polygons.n_open_regions == 0)
    if pure_quad:
        message = f"{len(degrees)} quads."
    else:
        on_boundary = _on_boundary(mesh, polygons)
        along = sum(1 for f, d in zip(polygons.faces, degrees) if d != 4 and on_boundary[f].any())
        message = (f"Quad-dominant: {100 * quads:.1f}% of {len(degrees)} faces are quads"
                   + (f"; {along} of the other polygons lie along the boundary" if along else "")
                   + ("" if pure else "; some singularities could not be placed on grid points")
                   + (f"; {polygons.n_open_regions} regions did not close" if polygons.n_open_regions else "")
                   + ".")
    if integration.flipped:
        message += f" The parameterization folds over {integration.flipped} triangles."
    return QuadRemesh(V, polygons.faces, pure_quad, message, int(len(field.sing_indices)), times)
