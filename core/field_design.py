"""Field-design recipes: a field of a chosen method aligned to its sources (boundary, sharp
or marked edges, guide strokes, principal curvature, a mirror plane), as the Design Field
operator and the quad remesher make them.

The solvers (:func:`power_field`, :func:`polyvector_field`, ...) take constraints in
their own forms; the recipes here turn alignment sources into those, one way for every
caller: directions along edges by :func:`edge_constraints`, strokes overriding edges on
the faces they share, curvature as soft constraints everywhere else, a mirror plane found
within a thousandth of the diagonal.

Example: on a strip of two triangles, a 4-field follows the edge it is given, in both

>>> import numpy as np
>>> from core import FaceTangentBundle, TriMesh
>>> from core.field_design import alignment_constraints, design_field
>>> mesh = TriMesh(np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0.0]]), np.array([[0, 1, 2], [0, 2, 3]]))
>>> bundle = FaceTangentBundle(mesh)
>>> bottom = np.all(np.sort(mesh.EV, axis=1) == [0, 1], axis=1)
>>> faces, directions = alignment_constraints(mesh, bottom)
>>> designed = design_field(bundle, "power", 4, faces, directions)
>>> vectors = bundle.to_extrinsic(np.arange(2), designed.field.raw)
>>> bool(np.allclose(np.abs(vectors[:, :, 0]).max(axis=1), 1) and np.allclose(vectors[:, :, 2], 0))
True
"""

from dataclasses import dataclass

import numpy as np

from .alignment import edge_constraints
from .conjugate import conjugate_field
from .curl_reduction import reduce_curl
from .curvature import principal_curvature
from .errors import SettingsError
from .field import CartesianField
from .frame_field import frame_field
from .index_prescription import index_prescription
from .matching import principal_matching
from .miq import mixed_integer_field
from .polyvector import polyvector_field
from .power_field import power_field, unit_power_field
from .representations import power_to_raw
from .symmetry import mirror_symmetry, symmetric_power_field

METHODS = ("power", "polyvector", "curl_reduced", "conjugate", "frame", "mixed_integer", "index_prescription")
CURVATURE_FLOOR = 1e-6  # weight of curvature alignment where the curvature says nothing (isotropic spots)
MIRROR_TOLERANCE = 1e-3  # of the bounding-box diagonal: how far a face's mirror image may lie from a face
POLYVECTOR_CONFIDENCE = 0.3  # anisotropy from which PolyVector fields follow principal curvature
FRAME_CONFIDENCE = 0.5  # anisotropy from which frame fields follow principal curvature
FRAME_SCALE = 0.1  # of the diagonal: the curvature radius at which a frame is shortened by half


@dataclass(frozen=True)
class DesignedField:
    """A field made by :func:`design_field`.

    Attributes
    ----------
    field : CartesianField
        On the bundle it was designed on (power fields as such, the others raw), with the
        method's own vector lengths.
    note : str
        What the method reports about its result (e.g. ", mirror-symmetric" or
        "; max PolyCurl 0.3 -> 0.01"), for a status line; empty if nothing.
    """

    field: CartesianField
    note: str = ""


def _empty_constraints():
    return np.zeros(0, dtype=np.int64), np.zeros((0, 3))


def merge_constraints(faces, directions, override_faces, override_directions):
    """Two sets of constraints in one; on the faces both name, the second set's.

    Parameters
    ----------
    faces : (k,) int64
    directions : (k, 3) float64
    override_faces : (m,) int64
    override_directions : (m, 3) float64

    Returns
    -------
    ((k', ) int64, (k', 3) float64)
        The first set's constraints on faces the second does not name, then the second's.
    """
    faces, override_faces = np.asarray(faces, dtype=np.int64), np.asarray(override_faces, dtype=np.int64)
    keep = ~np.isin(faces, override_faces)
    return (np.r_[faces[keep], override_faces],
            np.r_[np.asarray(directions, dtype=np.float64).reshape(-1, 3)[keep],
                  np.asarray(override_directions, dtype=np.float64).reshape(-1, 3)])


def alignment_constraints(mesh, edges, stroke_faces=None, stroke_directions=None):
    """Faces and unit directions that align a field to chosen edges and guide strokes.

    Parameters
    ----------
    mesh : TriMesh
    edges : (nE,) bool
        The edges to follow (see :func:`edge_constraints`).
    stroke_faces, stroke_directions : (m,) int64 and (m, 3) float64, optional
        Directions from guide strokes (:func:`stroke_constraints`); they override the
        edges' on the faces both name.

    Returns
    -------
    ((k,) int64 faces, (k, 3) float64 extrinsic unit directions)
    """
    edges = np.asarray(edges, dtype=bool)
    faces, directions = edge_constraints(mesh, edges) if edges.any() else _empty_constraints()
    if stroke_faces is not None and len(stroke_faces):
        faces, directions = merge_constraints(faces, directions, stroke_faces, stroke_directions)
    return faces, directions


def curvature_constraints(bundle, faces, directions, weights, curvature_weight):
    """Soft constraints on every face: the given directions where given, the direction of
    largest principal curvature elsewhere, weighted by its confidence.

    Parameters
    ----------
    bundle : FaceTangentBundle
    faces : (k,) int64
    directions : (k,) complex128
        Intrinsic directions on ``faces``.
    weights : (k,) float64
        Their weights.
    curvature_weight : float
        Weight of the curvature directions, times their confidence (plus
        ``CURVATURE_FLOOR``).

    Returns
    -------
    ((nF,) int64 faces, (nF,) complex128 intrinsic directions, (nF,) float64 weights)
    """
    pc = principal_curvature(bundle)
    all_directions = pc.d_max.copy()
    all_weights = curvature_weight * pc.confidence + CURVATURE_FLOOR
    all_directions[faces] = directions
    all_weights[faces] = weights
    return np.arange(bundle.n_spaces), all_directions, all_weights


def mirror_plane(bundle, normal, point=(0.0, 0.0, 0.0), groups=None):
    """The mirror symmetry of a mesh about a plane, faces matched within
    ``MIRROR_TOLERANCE`` of its diagonal (see :func:`mirror_symmetry`).

    Parameters
    ----------
    bundle : FaceTangentBundle
    normal : (3,) float
    point : (3,) float
        A point of the plane.
    groups : PolygonGroups, optional

    Returns
    -------
    MirrorSymmetry
    """
    return mirror_symmetry(bundle, np.asarray(point, dtype=np.float64), np.asarray(normal, dtype=np.float64),
                           groups=groups, tolerance=MIRROR_TOLERANCE * bundle.mesh.bounding_box_diagonal)


def design_field(bundle, method, N=4, faces=(), directions=None, hard=True, weight=1.0, curvature_weight=0.0,
                 symmetry=None, rosy_weight=0.0, iterations=50, singularities=None, groups=None, progress=None):
    """A field of one design method, aligned to constraints, curvature and a mirror plane.

    Parameters
    ----------
    bundle : FaceTangentBundle
    method : str
        One of ``METHODS``: "power" (smoothest N-RoSy), "polyvector", "curl_reduced" (a
        power field made integrable), "conjugate" (N = 4), "frame" (N = 4), "mixed_integer"
        or "index_prescription" (the singularities given, by trivial connection).
    N : int
    faces : (k,) int64
        Faces with a prescribed direction (see :func:`alignment_constraints`).
    directions : (k, 3) float64
        Extrinsic directions on ``faces``.
    hard : bool
        Follow them exactly; otherwise softly, with ``weight``.
    weight : float
        Weight of soft constraints against smoothness.
    curvature_weight : float
        Soft alignment to principal curvature elsewhere (0: off); power, curl-reduced,
        PolyVector and frame fields.
    symmetry : (3,) float, optional
        The normal of a mirror plane through the origin: the field is made
        mirror-symmetric (power fields with exact constraints and no curvature).
    rosy_weight : float
        PolyVector: pull towards an evenly spread N-RoSy.
    iterations : int
        Curl-reduced and conjugate fields: iterations of their optimization.
    singularities : ((s,) int64, (s,) int64), optional
        Index prescription: the singular vertices and their index numerators.
    groups : PolygonGroups, optional
        One direction per polygon (power and PolyVector fields, index prescription).
    progress : callable(fraction, text), optional
        Called by the iterative methods.

    Returns
    -------
    DesignedField

    Raises
    ------
    SettingsError
        A method unknown, or settings the method does not take.
    """
    faces = np.asarray(faces, dtype=np.int64)
    directions = np.zeros((0, 3)) if directions is None else np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    report = progress or (lambda fraction, text="": None)
    weights = np.full(len(faces), float(weight))
    if method not in METHODS:
        raise SettingsError(f"Unknown design method {method!r}: choose one of {', '.join(METHODS)}.")
    if method in ("conjugate", "frame") and N != 4:
        raise SettingsError(f"{method.title()} fields are 2^2 fields: set N to 4.")
    if symmetry is not None:
        if method != "power":
            raise SettingsError("Mirror symmetry is available with the Power Field method.")
        if curvature_weight > 0 or (len(faces) and not hard):
            raise SettingsError("Mirror symmetry works with exact constraints and no curvature alignment.")
        mirror = mirror_plane(bundle, symmetry, groups=groups)
        return DesignedField(symmetric_power_field(bundle, N, mirror, faces, directions), ", mirror-symmetric")
    if method == "index_prescription":
        vertices, indices = singularities if singularities is not None else (np.zeros(0, np.int64), np.zeros(0))
        result = index_prescription(bundle, N, vertices, indices, groups=groups)
        unit = CartesianField.from_raw(bundle, result.field.raw / np.abs(result.field.raw))
        return DesignedField(unit, f" with {len(vertices)} prescribed singularities (constraint error "
                                   f"{result.error:.1e})")
    if method in ("power", "curl_reduced"):
        if curvature_weight > 0:
            # curvature alignment is soft, so every constraint is: the given ones first, curvature elsewhere
            soft = curvature_constraints(bundle, faces, bundle.to_intrinsic(faces, directions), weights,
                                         curvature_weight)
            field = power_field(bundle, N, *soft[:2], hard=False, weights=soft[2], groups=groups)
        elif len(faces):
            field = power_field(bundle, N, faces, directions, hard=hard, weights=weights, groups=groups)
        else:
            field = power_field(bundle, N, groups=groups)
        if method == "power":
            return DesignedField(field)
        start = CartesianField.from_raw(bundle, power_to_raw(field.data, N, normalize=True))
        keep = hard and curvature_weight <= 0 and len(faces)
        reduced = reduce_curl(start, iterations=iterations, hard_spaces=faces if keep else (),
                              hard_vectors=directions if keep else None, progress=report)
        curl = reduced.max_polycurl
        return DesignedField(reduced.field, f"; max PolyCurl {curl[0]:.2g} -> {curl[-1]:.2g}")
    if method == "polyvector":
        return DesignedField(_polyvector(bundle, N, faces, directions, hard, weights, curvature_weight, rosy_weight,
                                         groups))
    if method == "conjugate":
        result = conjugate_field(bundle, faces, directions, iterations=iterations, progress=report)
        return DesignedField(result.field, f"; conjugacy error {result.errors[0]:.2g} -> {result.errors[-1]:.2g}")
    if method == "mixed_integer":
        result = mixed_integer_field(bundle, N, faces, directions, progress=report)
        return DesignedField(result.field, f"; angle energy {result.energy:.3g}")
    return DesignedField(_frame_field(bundle, faces, directions, curvature_weight))


def _polyvector(bundle, N, faces, directions, hard, weights, curvature_weight, rosy_weight, groups):
    """CartesianField: the PolyVector field of :func:`design_field`, the constraints hard or
    soft, and soft along confident principal curvature directions."""
    if len(faces) == 0 and curvature_weight <= 0:
        return polyvector_field(bundle, N, groups=groups)
    soft_faces, soft_dirs, soft_weights = (faces, directions, weights) if not hard else ((), None, None)
    hard_faces, hard_dirs = (faces, directions) if hard else ((), None)
    if curvature_weight > 0:
        pc = principal_curvature(bundle)
        confident = np.flatnonzero(pc.confidence > POLYVECTOR_CONFIDENCE)
        extra = bundle.to_extrinsic(confident, pc.d_max[confident])
        soft_faces = np.r_[np.asarray(soft_faces, dtype=np.int64), confident]
        soft_dirs = np.r_[np.zeros((0, 3)) if soft_dirs is None else soft_dirs, extra]
        soft_weights = np.r_[np.zeros(0) if soft_weights is None else soft_weights,
                             curvature_weight * pc.confidence[confident]]
    return polyvector_field(bundle, N, hard_faces, hard_dirs, soft_faces, soft_dirs, soft_weights, rosy=rosy_weight,
                            sign_symmetric=N % 2 == 0, groups=groups)


def _frame_field(bundle, faces, directions, curvature_weight):
    """CartesianField: a frame field whose constraints give square frames along the
    edges, and principal curvature (where clearly anisotropic, with ``curvature_weight``
    or without constraints) frames shortened across the stronger curvature."""
    mesh = bundle.mesh
    frame_faces = [faces]
    u = bundle.to_intrinsic(faces, directions) if len(faces) else np.zeros(0, complex)
    frames = [np.stack([u, 1j * u], axis=1)]
    if curvature_weight > 0 or len(faces) == 0:
        pc = principal_curvature(bundle)
        scale = FRAME_SCALE * mesh.bounding_box_diagonal
        chosen = np.setdiff1d(np.flatnonzero(pc.confidence > FRAME_CONFIDENCE), faces)
        if chosen.size:
            along_max = pc.d_max[chosen] / (1 + np.abs(pc.k_max[chosen]) * scale)
            along_min = pc.d_min[chosen] / (1 + np.abs(pc.k_min[chosen]) * scale)
            frame_faces.append(chosen)
            frames.append(np.stack([along_max, along_min], axis=1))
    frame_faces = np.concatenate(frame_faces)
    if frame_faces.size == 0:
        raise SettingsError("A frame field needs edges to align to, or clearly anisotropic curvature: turn on an "
                            "alignment source.")
    return frame_field(bundle, frame_faces, np.concatenate(frames)).field


FEATURE_SMOOTHING = 2  # rounds of averaging along detected sharp features (see edge_constraints)
FEATURE_WEIGHT = 1.0  # soft alignment to detected sharp features, against the field's smoothness
FIRM = 1e3  # alignment weight that stands for "exactly" among soft ones
UNIT_FLOW = 3.0  # squared grid spacings of heat flow per step towards a unit field (unit_power_field)
RELAX_ROUNDS = 20  # heat-flow steps that relax a field following features
MAX_TURN = float(np.radians(20))  # across one edge, beyond which soft feature alignment is dropped


def remesh_fields(bundle, spacing, exact, detected, guide_faces=None, guide_directions=None, curvature_weight=0.0,
                  relax=False, max_turn=MAX_TURN):
    """The 4-fields a quad remesh integrates, in order of preference.

    Parameters
    ----------
    bundle : FaceTangentBundle
    spacing : float
        The grid spacing the field is integrated at (sets how far relaxing spreads).
    exact : (nE,) bool
        Edges followed exactly (the boundary, marked edges).
    detected : (nE,) bool
        Sharp edges followed softly, along their smoothed course (``FEATURE_WEIGHT``).
    guide_faces, guide_directions : (k,) int64 and (k, 3) float64, optional
        Directions followed exactly, overriding the edges' on the faces both name.
    curvature_weight : float
        Soft alignment to principal curvature elsewhere (0: off).
    relax : bool
        Relax the fields towards unit length with their constraints kept
        (:func:`unit_power_field`); those as first designed follow as fallbacks.
        Fields without any constraint are relaxed always.
    max_turn : float
        Where soft features make the field turn by more than this (radians) across one
        edge (creases that disagree at a corner, which quads cannot follow), the faces
        around are left free first; the field as designed follows as a fallback.

    Returns
    -------
    list of CartesianField
    """
    mesh = bundle.mesh
    f_e, d_e = alignment_constraints(mesh, exact, guide_faces, guide_directions)
    firm = len(f_e)  # the first constraints are followed exactly, the rest (sharp features) softly
    sharp = detected & ~exact
    if sharp.any():
        # detected features zig-zag on coarse meshes: follow their smoothed direction
        f_s, d_s = edge_constraints(mesh, sharp, smoothing=FEATURE_SMOOTHING)
        keep = ~np.isin(f_s, f_e)
        f_e, d_e = np.r_[f_e, f_s[keep]], np.r_[d_e, d_s[keep]]
    strength = np.r_[np.full(firm, FIRM), np.full(len(f_e) - firm, FEATURE_WEIGHT)]
    if not len(f_e) and curvature_weight <= 0:
        return [unit_power_field(power_field(bundle, 4), UNIT_FLOW * spacing ** 2)]

    def designed(spaces, directions, weights, hard=False):
        """(the field to integrate, the field as designed if that was relaxed, else None)"""
        field = power_field(bundle, 4, spaces, directions, hard=hard, weights=None if hard else weights)
        if not relax:
            return field, None
        return unit_power_field(field, UNIT_FLOW * spacing ** 2, RELAX_ROUNDS, spaces, directions, weights), field

    directions = bundle.to_intrinsic(f_e, d_e)
    if curvature_weight > 0:
        designs = [designed(*curvature_constraints(bundle, f_e, directions, strength, curvature_weight))]
    elif firm < len(f_e):
        first = designed(f_e, directions, strength)
        designs = [first]
        # Where soft features disagree (creases meeting at a corner) the field may turn by
        # tens of degrees across one edge, which quads cannot follow: the map collapses
        # there. The faces around such edges are left free; the field as designed stays
        # the second choice, should the freed one not round onto the grid.
        soft_ones = np.arange(len(f_e)) >= firm
        turning = np.abs(principal_matching(first[0].to_raw()).effort) / 4 > max_turn
        free = soft_ones & np.isin(f_e, bundle.adjacency[turning].ravel())
        if free.any():
            keep = ~free
            designs = [designed(f_e[keep], directions[keep], strength[keep]), first]
    else:
        designs = [designed(f_e, directions, strength, hard=True)]
    return [field for field, _ in designs] + [original for _, original in designs if original is not None]
