"""Field-aligned quad remeshing: field design, seamless integration, isoline meshing.

Example: the torus remeshed to about 500 pure quads

>>> import numpy as np
>>> import core
>>> torus = core.read_mesh("../shared/data/torus.obj")
>>> mesh = core.TriMesh(torus.V, torus.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> result = core.quad_remesh(mesh, 500)
>>> result.pure_quad, bool(400 < len(result.faces) < 600)
(True, True)
"""

from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass, replace
import time

import numpy as np

from .alignment import sharp_edges
from .cone_splitting import split_cones
from .decimation import decimate
from .errors import DirectionalError, FieldError, MeshError, SettingsError
from .field_design import MAX_TURN, mirror_plane, remesh_fields
from .index_prescription import IndexPrescriptionSolver
from .isoline_mesh import mesh_isolines
from .matching import principal_matching
from .mirroring import half_at_plane, mirror_welded
from .quad_density import quad_density
from .quality import polygon_boundary_edges
from .robust_integration import robust_seamless_integration
from .validity import check_surface
from .surface_search import closest_faces_and_points, closest_on_edges, closest_points
from .tangent_bundle import FaceTangentBundle
from .trimesh import TriMesh
from .vertex_placement import VertexPlacement, place_vertices


@dataclass(frozen=True)
class RemeshTuning:
    """Tuned settings of :func:`quad_remesh` that a user rarely changes.

    Attributes
    ----------
    cancel_within : float
        Grid spacings within which opposite cones cancel (:func:`split_cones`): closer
        than a quad, they fold the quads between them.
    max_turn : float
        Radians across one edge beyond which soft feature alignment is dropped (see
        :func:`remesh_fields`).
    placement : VertexPlacement
        Where the vertices go after meshing (see :func:`place_vertices`).
    proxy_faces_per_quad, proxy_min_faces : int
        The coarse proxy the field is designed, integrated and meshed on has this many
        triangles per target quad, and at least the minimum; it is used for inputs of
        more than twice as many (see :func:`decimate`), and the quads are then placed on
        the input.
    """

    cancel_within: float = 0.5
    max_turn: float = MAX_TURN
    placement: VertexPlacement = VertexPlacement()
    proxy_faces_per_quad: int = 8
    proxy_min_faces: int = 20_000


@dataclass(frozen=True, eq=False)
class QuadRemesh:
    """Result of :func:`quad_remesh`.

    Attributes
    ----------
    V : (n, 3) float64
        Vertex positions.
    faces : list of (k,) int64
        Polygons, oriented as the input (all quads when ``pure_quad``).
    pure_quad : bool
        Whether every singularity landed on a grid point, every face is a quad and the
        result is ``valid``.
    valid : bool
        Whether the polygons make a manifold, oriented surface of the input's shape: for
        every part of the input one part of the same Euler characteristic and boundary
        loops, no vertex far off the input (see :func:`surface_problems`; ``message``
        says how they differ otherwise).
    message : str
        What happened, for the user.
    singularities : int
        Singularities of the field that was meshed.
    times : dict
        Seconds per stage ("simplification" on dense inputs, "field", "integration",
        "meshing").
    """

    V: np.ndarray
    faces: list
    pure_quad: bool
    valid: bool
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


def _integrate(field, spacing, align_boundary, density, injective, progress):
    """(SeamlessIntegration, pure): the field integrated with its cones on grid points
    (pure when they all are, and the boundary on isolines where asked), with the
    fallbacks of :func:`robust_seamless_integration`; DirectionalError where none works.
    Rounding again next to folds (``reround``) stays off: it removes a fold left here and
    there for much longer runs."""
    found = robust_seamless_integration(field, scale=1.0 / spacing, round_singularities=True,
                                        boundary_isolines=align_boundary, injective=injective, density=density,
                                        reround=False, progress=progress)
    integration = found.integration
    off_grid = integration.unrounded_singularities + integration.unrounded_boundary
    return integration, bool(found.round_singularities and off_grid == 0)


def _proxy(mesh, n_faces, exact, detected, align_boundary, guide_faces, progress):
    """(proxy TriMesh of about n_faces, its exact and detected edges, its guide faces):
    the input simplified with its exactly followed edges and its sharp edges as feature
    chains (see :func:`decimate`), the guide faces moved to the proxy faces nearest them."""
    simplified = decimate(mesh, n_faces // 2, np.where(exact, 1, np.where(detected, 2, 0)), progress)
    proxy = simplified.mesh
    proxy_exact = (simplified.features == 1) | (proxy.is_boundary_edge & align_boundary)
    if guide_faces is not None:
        guide_faces = closest_faces_and_points(proxy, mesh.barycenters[np.asarray(guide_faces)])[0]
    return proxy, proxy_exact, simplified.features == 2, guide_faces


def _onto_input(mesh, proxy, polygons):
    """(n, 3) float64: the polygons' vertices moved from the proxy onto the input, those
    on the proxy's boundary onto the input's boundary."""
    V = closest_points(mesh, polygons.V)
    on_boundary = _on_boundary(proxy, polygons)
    if on_boundary.any():
        V[on_boundary] = closest_on_edges(mesh, mesh.is_boundary_edge, polygons.V[on_boundary])
    return V


def quad_remesh(mesh, target_faces, sharp_angle=np.radians(40), align_boundary=True, curvature_weight=0.0,
                feature_edges=None, guide_faces=None, guide_directions=None, symmetry=None, adaptive=0.0,
                chord_tolerance=0.008, fit_surface=True, injective=True, relax_field=False, progress=None,
                tuning=RemeshTuning()):
    """Quad mesh of about ``target_faces`` faces, aligned to features, on a TriMesh.

    A 4-field is designed and its cones split, integrated seamlessly with the cones on
    grid points and meshed along the integer isolines. Then output vertices move onto the
    input's spike tips near them, the quads are squared up on the surface (vertices on the
    boundary and near creases and tips stay), those bent over spikes straightened, and
    the vertices fitted to the surface (``fit_surface``). On inputs much denser than the
    target all but the placing runs on a coarse proxy of the input (see
    :func:`~core.decimation.decimate` and ``RemeshTuning.proxy_faces_per_quad``), so
    that its cost is set by the target; the vertices are placed on the input itself.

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
        A mirror plane of the mesh (a FieldError if the mesh is not symmetric about it):
        the half on the normal's side is remeshed, with the plane as a boundary followed
        exactly, and mirrored, its vertices on the plane shared by both halves. The
        result is symmetric to rounding error. The input's own boundaries are then
        followed exactly whatever ``align_boundary`` says.
    adaptive : float in [0, 1]
        How much the quad size follows curvature: 0 uniform, 1 quads shrink in
        proportion to the (smoothed) curvature, at the same total count.
    chord_tolerance : float or None
        Quads shrink where, at the target size, they would stray from a curved surface
        by more than this fraction of the bounding-box diagonal (at most to two thirds of
        their size; the others grow a little to keep the count; None: off). See
        :func:`~core.quad_density.chord_density`.
    fit_surface : bool
        Place the vertices slightly off the input surface, on its convex side, so that
        the quads' middles, and the input's vertices beneath them, stray from it no more
        than their corners (about half the distance of quads with their corners on it
        where it is curved), and the boundary vertices likewise off a curved boundary, on
        its outer side; spike tips stay where they are (see :func:`~core.vertex_placement.place_vertices`).
        False: every vertex on the surface, the boundary's on the input's boundary.
    injective : bool
        Remove fold-overs from the parameterization before meshing (see
        :func:`seamless_integration`); folds make overlapping, non-manifold quads.
    relax_field : bool
        Relax a field that follows features, boundaries or guides towards unit length,
        with them kept as soft constraints (:func:`unit_power_field`): where they
        disagree its magnitude no longer fades, so its cones spread out instead of
        gathering there. On organic shapes the quads come closer to squares; on CAD parts
        and along boundaries, where the cones belong at the corners, it can do worse, and
        relaxing and rounding the spread cones take longer (``make bench-remesh`` measures
        both, as its "even" rows). The fields as designed remain the fallbacks. Fields on
        meshes without features are relaxed always.
    progress : callable(fraction, text), optional
        Called before every stage and within the long ones (simplifying, integrating,
        placing the vertices); an exception it raises stops the remeshing.
    tuning : RemeshTuning
        Tuned constants (cone cancelling, feature turning, vertex placement).

    Returns
    -------
    QuadRemesh. When the singularities cannot all be placed on grid points the result is
    quad-dominant (a few other polygons) and ``message`` says so; no exception is raised
    for that.
    """
    try:
        target = float(target_faces)
    except (TypeError, ValueError):
        raise SettingsError(f"The target face count must be a number, not {target_faces!r}.") from None
    if not np.isfinite(target) or target < 4:
        raise SettingsError(f"Ask for at least 4 faces (got {target_faces!r}).")
    target_faces = int(target)
    feature_edges, guide_faces, guide_directions = _checked_guides(mesh, feature_edges, guide_faces,
                                                                   guide_directions)
    if symmetry is not None:
        return _mirrored_remesh(mesh, target_faces, symmetry, dict(
            sharp_angle=sharp_angle, curvature_weight=curvature_weight, adaptive=adaptive,
            chord_tolerance=chord_tolerance, fit_surface=fit_surface, injective=injective, relax_field=relax_field,
            progress=progress and _never_back(progress), tuning=tuning), feature_edges, guide_faces, guide_directions)
    whole = _never_back(progress) if progress is not None else (lambda fraction, text: None)
    proxy_faces = max(tuning.proxy_faces_per_quad * target_faces, tuning.proxy_min_faces)
    simplify = mesh.n_faces > 2 * proxy_faces
    report = whole  # the stages on the surface meshed
    if simplify:  # simplifying takes most of the time: half the bar, the other stages the rest
        whole(0.0, "simplifying the mesh")
        report = lambda fraction, text: whole(0.5 + 0.5 * fraction, text)
    times = {}
    spacing = np.sqrt(mesh.face_areas.sum() / int(target_faces))
    exact = np.zeros(mesh.n_edges, dtype=bool)  # followed edge by edge
    if align_boundary:
        exact |= mesh.is_boundary_edge
    if feature_edges is not None:
        exact |= np.asarray(feature_edges, dtype=bool)
    detected = sharp_edges(mesh, sharp_angle) if sharp_angle is not None else np.zeros(mesh.n_edges, dtype=bool)
    # where the field is designed, integrated and meshed, and the edges it follows there
    surface, surface_exact, surface_detected, surface_guides = mesh, exact, detected, guide_faces
    unsimplified = ""  # why a dense input was meshed at full resolution
    if simplify:
        t = time.perf_counter()
        try:
            surface, surface_exact, surface_detected, surface_guides = _proxy(
                mesh, proxy_faces, exact, detected, align_boundary, guide_faces,
                lambda fraction, text: whole(0.5 * fraction, text))
        except MeshError as error:  # a proxy that is not a valid surface: the input itself, slower
            unsimplified = f" Simplifying the input failed ({error}); it was remeshed at full resolution."
        times["simplification"] = time.perf_counter() - t
    t = time.perf_counter()
    report(0.0, "designing the field")
    bundle = FaceTangentBundle(surface)
    pool = ThreadPoolExecutor(max_workers=1)
    try:
        # the field's factorization releases the GIL: the quad density is found, the cone
        # splitting's system factorized and the input's closest-point search built meanwhile
        density = pool.submit(quad_density, surface, bundle, spacing, adaptive, chord_tolerance)
        prescription = pool.submit(lambda: IndexPrescriptionSolver(bundle, 4).prepare_rotations())
        search = pool.submit(lambda: (mesh.face_cover.levels, mesh.edge_frames))
        designs = remesh_fields(bundle, spacing, surface_exact, surface_detected, surface_guides, guide_directions,
                                curvature_weight, relax_field, tuning.max_turn)
        while wait([density, prescription, search], timeout=0.25).not_done:
            report(0.2, "designing the field")  # the search of a dense input takes seconds
        density, prescription = density.result(), prescription.result()
        search.result()
    finally:  # a cancel does not wait for the search
        pool.shutdown(wait=False, cancel_futures=True)
    times["field"] = time.perf_counter() - t

    t = time.perf_counter()
    report(0.2, "integrating")
    integration, pure = None, False
    for design in designs:
        # +2/4 cones make doublets, +3/4 ones a quad folded onto itself; opposite cones
        # much closer than a quad fold the quads between them
        candidate = split_cones(principal_matching(design.to_raw()), cancel_within=tuning.cancel_within * spacing,
                                prescription=prescription)
        try:
            result, rounded = _integrate(candidate, spacing, align_boundary, density, injective,
                                         lambda fraction, text: report(0.5 + 0.2 * fraction, text))
        except DirectionalError as error:  # the next design may integrate
            failure = error
            continue
        # cones on the grid first, then fewer folds (a fold leaves regions open)
        if integration is None or (rounded, -result.flipped) > (pure, -integration.flipped):
            integration, pure, field = result, rounded, candidate
        if pure and integration.flipped == 0:
            break
    if integration is None:
        raise FieldError(f"The field could not be integrated seamlessly: {failure}")
    times["integration"] = time.perf_counter() - t

    t = time.perf_counter()
    report(0.7, "meshing the isolines")
    polygons = mesh_isolines(integration, surface, keep_high_cones=True)  # split where they could be
    polygons = replace(polygons, faces=merge_triangle_pairs(polygons.faces))
    V = polygons.V if surface is mesh else _onto_input(mesh, surface, polygons)
    V = place_vertices(mesh, V, polygons.faces, spacing, exact, detected, fit_surface, tuning.placement,
                       lambda fraction, text: report(0.8 + 0.2 * fraction, text))
    times["meshing"] = time.perf_counter() - t
    degrees = polygons.face_degrees
    quads = float(np.mean(degrees == 4)) if len(degrees) else 0.0
    pure_quad = bool(pure and quads == 1.0 and polygons.n_open_regions == 0)
    if pure_quad:
        message = f"{len(degrees)} quads."
    else:
        on_boundary = _on_boundary(surface, polygons)
        along = sum(1 for f, d in zip(polygons.faces, degrees) if d != 4 and on_boundary[f].any())
        message = (f"Quad-dominant: {100 * quads:.1f}% of {len(degrees)} faces are quads"
                   + (f"; {along} of the other polygons lie along the boundary" if along else "")
                   + ("" if pure else "; some singularities could not be placed on grid points")
                   + (f"; {polygons.n_open_regions} regions did not close" if polygons.n_open_regions else "")
                   + ".")
    if integration.flipped:
        message += f" The parameterization folds over {integration.flipped} triangles."
    message += unsimplified
    faces = polygons.faces
    report(1.0, "checking the result")
    check = check_surface(mesh, V, faces)
    if len(check.bad_parts) and mesh.n_components > 1 and np.all(check.polygon_part >= 0):
        # a part too small for quads of this size, or meshed wrongly at it: on its own
        options = dict(sharp_angle=sharp_angle, align_boundary=align_boundary, curvature_weight=curvature_weight,
                       adaptive=adaptive, chord_tolerance=chord_tolerance, fit_surface=fit_surface,
                       injective=injective, relax_field=relax_field, tuning=tuning)
        V, faces, parts_pure, notes = _remesh_parts_alone(mesh, V, faces, check, spacing, feature_edges, options)
        quads = float(np.mean([len(f) == 4 for f in faces]))
        redone_all = len(check.bad_parts) == mesh.n_components  # nothing is left of the first remesh
        if redone_all:
            message = (f"{len(faces)} quads." if quads == 1.0 else
                       f"Quad-dominant: {100 * quads:.1f}% of {len(faces)} faces are quads.") + unsimplified
        pure_quad = (pure_quad or redone_all) and parts_pure and quads == 1.0
        message += " " + " ".join(notes)
        check = check_surface(mesh, V, faces)
    if check.problems:
        message += " The result is not a valid surface of the input's shape: " + "; ".join(check.problems) + "."
    return QuadRemesh(V, faces, pure_quad and check.valid, check.valid, message, int(len(field.sing_indices)), times)


def _checked_guides(mesh, feature_edges, guide_faces, guide_directions):
    """``feature_edges`` as (nE,) bool, ``guide_faces`` as (k,) int64 and
    ``guide_directions`` as (k, 3) float64 (None where not given), or a SettingsError
    saying which does not fit the mesh."""
    if feature_edges is not None:
        feature_edges = np.asarray(feature_edges)
        if feature_edges.shape != (mesh.n_edges,):
            raise SettingsError(f"feature_edges must mark each of the mesh's {mesh.n_edges} edges, "
                                f"got shape {feature_edges.shape}.")
        feature_edges = feature_edges.astype(bool)
    if guide_faces is None:
        return feature_edges, None, None
    faces = np.asarray(guide_faces)
    directions = np.asarray(guide_directions if guide_directions is not None else [], dtype=np.float64)
    if faces.ndim != 1 or (faces.size and not np.issubdtype(faces.dtype, np.integer)):
        raise SettingsError(f"guide_faces must be a list of face indices, got {faces.dtype} of shape {faces.shape}.")
    outside = faces[(faces < 0) | (faces >= mesh.n_faces)]
    if outside.size:
        raise SettingsError(f"guide_faces {outside[:5].tolist()} are not faces of this mesh of {mesh.n_faces}.")
    if directions.shape != (faces.size, 3) or not np.isfinite(directions).all():
        raise SettingsError(f"guide_directions must be one finite 3D direction per guide face ({faces.size}, 3), "
                            f"got shape {directions.shape}.")
    return feature_edges, faces.astype(np.int64), directions


def _never_back(progress):
    """``progress`` (callable(fraction, text)) passed a fraction that never falls below the
    last one (a stage that starts again, such as a second integration, holds the bar)."""
    last = 0.0

    def report(fraction, text):
        nonlocal last
        last = max(last, fraction)
        progress(last, text)

    return report


def _mirrored_remesh(mesh, target_faces, symmetry, options, feature_edges, guide_faces, guide_directions):
    """:func:`quad_remesh` with ``symmetry``: the half on the plane normal's side,
    remeshed and mirrored (``options``: the other settings)."""
    point, normal = (np.asarray(v, dtype=np.float64) for v in symmetry)
    mirror_plane(FaceTangentBundle(mesh), normal, point)  # refuses a mesh that is not symmetric
    half = half_at_plane(mesh, point, normal)
    features = None if feature_edges is None else half.edges_of(mesh, feature_edges)
    guides = directions = None
    if guide_faces is not None:
        # every piece of a guided face keeps its direction
        direction_of = np.full(mesh.n_faces, -1, dtype=np.int64)
        direction_of[np.asarray(guide_faces, dtype=np.int64)] = np.arange(len(guide_faces))
        taken = direction_of[half.face_origin]
        guides = np.flatnonzero(taken >= 0)
        directions = np.asarray(guide_directions, dtype=np.float64)[taken[guides]]
    result = None
    for scale in _MIRROR_TRIES:  # a half that is not pure quads: a slightly other size may be
        trial = quad_remesh(half.mesh, max(4, round(scale * target_faces / 2)), align_boundary=True,
                            feature_edges=features, guide_faces=guides, guide_directions=directions, **options)
        result = trial if result is None or (trial.pure_quad and not result.pure_quad) else result
        if result.pure_quad:
            break
    spacing = np.sqrt(half.mesh.face_areas.sum() / max(4, target_faces // 2))
    # the vertices on the plane: at the ends of the result's boundary edges that lie in it
    boundary = polygon_boundary_edges(result.faces)
    near = np.abs((result.V - point) @ (normal / np.linalg.norm(normal))) < _WELD * spacing
    on_plane = np.zeros(len(result.V), dtype=bool)
    on_plane[boundary[near[boundary].all(axis=1)].ravel()] = True
    V, faces = mirror_welded(result.V, result.faces, point, normal, on_plane)
    check = check_surface(mesh, V, faces)
    quads = float(np.mean([len(f) == 4 for f in faces]))
    pure = result.pure_quad and quads == 1.0 and check.valid
    message = (f"{len(faces)} quads, mirror-symmetric." if pure else
               f"Quad-dominant: {100 * quads:.1f}% of {len(faces)} faces are quads (the half remeshed: "
               f"{result.message})")
    if check.problems:
        message += " The result is not a valid surface of the input's shape: " + "; ".join(check.problems) + "."
    return QuadRemesh(V, faces, pure, check.valid, message, 2 * result.singularities, result.times)


_WELD = 0.05  # result vertices nearer the mirror plane than this fraction of the quad size are on it
_MIRROR_TRIES = (1.0, 1.08, 0.93, 1.16, 0.86)  # the half's quad counts tried, as fractions of half the target


def _remesh_part(part, used, mesh, spacing, feature_edges, options):
    """A valid quad_remesh of one part of the input (a TriMesh of the input vertices
    ``used``) with quads of ``spacing`` or, at each of two more tries, 4x more of them;
    None where none is valid."""
    features = None
    if feature_edges is not None:
        key = lambda EV: np.minimum(*EV.T) * mesh.n_vertices + np.maximum(*EV.T)  # noqa: E731
        features = np.isin(key(used[part.EV]), key(mesh.EV[np.asarray(feature_edges, dtype=bool)]))
    quads = max(int(round(part.face_areas.sum() / spacing ** 2)), 12 * (1 + part.genus))
    for _ in range(3):
        try:
            result = quad_remesh(part, quads, feature_edges=features, **options)
        except DirectionalError:  # too small or thin for any quads
            return None
        if result.valid:
            return result
        quads *= 4
    return None


_MOST_PARTS_ALONE = 16


def _remesh_parts_alone(mesh, V, faces, check, spacing, feature_edges, options):
    """Replace the polygons of the input's parts that ``check`` found wanting by a remesh
    of each part alone, with quads small enough for it (4x more at each of three tries),
    or by its own triangles where none is valid (the largest 16 parts; the others keep
    their triangles).

    Returns
    -------
    V : (n', 3) float64
    faces : list of (k,) int64
    pure : bool
        Whether every part remeshed alone is pure quads.
    notes : list of str
        What was done to each part, for the message.
    """
    polygons = [f for f, part in zip(faces, check.polygon_part) if part not in check.bad_parts]
    pieces, pure, notes = [V], True, []
    count = len(V)
    area = np.bincount(mesh.face_component, mesh.face_areas, mesh.n_components)
    bad = check.bad_parts[np.argsort(-area[check.bad_parts], kind="stable")]
    for rank, c in enumerate(bad):
        faces_c = np.flatnonzero(mesh.face_component == c)
        used = np.unique(mesh.F[faces_c])
        index = np.full(mesh.n_vertices, -1, dtype=np.int64)
        index[used] = np.arange(len(used))
        part_V, part_faces = mesh.V[used], list(index[mesh.F[faces_c]])  # its own triangles, unless remeshed
        result = None
        if rank < _MOST_PARTS_ALONE:  # a soup of many parts: past the largest, each as it is
            result = _remesh_part(TriMesh(part_V, index[mesh.F[faces_c]]), used, mesh, spacing, feature_edges,
                                  options)
            if result is not None:
                part_V, part_faces = result.V, result.faces
                notes.append(f"Part {c} of the input ({len(faces_c)} triangles) was remeshed on its own with "
                             f"{len(part_faces)} faces.")
            else:
                notes.append(f"Part {c} of the input ({len(faces_c)} triangles) is kept as its own triangles: no "
                             "valid quad mesh of it was found.")
        pure = pure and result is not None and result.pure_quad
        pieces.append(part_V)
        polygons += [np.asarray(f, dtype=np.int64) + count for f in part_faces]
        count += len(part_V)
    if len(bad) > _MOST_PARTS_ALONE:
        notes.append(f"{len(bad) - _MOST_PARTS_ALONE} more parts of the input are kept as their own triangles.")
    # the vertices of the polygons taken out go
    V = np.concatenate(pieces)
    used = np.unique(np.concatenate(polygons))
    index = np.full(len(V), -1, dtype=np.int64)
    index[used] = np.arange(len(used))
    return V[used], [index[f] for f in polygons], pure, notes
