"""Streamlines of face-based directional fields, traced for every direction.

Example: streamlines of bumpy's field, N lines from every seed

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> field = core.CartesianField.from_extrinsic(bundle, core.read_raw_field("../shared/data/bumpy.rawfield")[1])
>>> lines = core.trace_streamlines(field, seed=1)
>>> len(lines.line_seed) % 4, bool(np.all(np.diff(lines.offsets) >= 1))
(0, True)
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .errors import UnsupportedError
from .matching import principal_matching
from .sampling import sample_poisson_disk, sample_uniform


@dataclass(frozen=True, eq=False)
class Streamlines:
    """Polylines on the surface.

    Attributes
    ----------
    points : (P, 3) float64
    offsets : (L + 1,) int64      line i is ``points[offsets[i]:offsets[i + 1]]``.
    point_face : (P,) int64       face each point lies in (the face the line leaves it through).
    point_direction : (P,) int64  index of the field vector followed at each point, in
                                  that face's ordering.
    line_seed : (L,) int64        seed every line started from.
    line_direction : (L,) int64   vector index at the seed.
    """

    points: np.ndarray
    offsets: np.ndarray
    point_face: np.ndarray
    point_direction: np.ndarray
    line_seed: np.ndarray
    line_direction: np.ndarray

    @property
    def n_lines(self):
        return len(self.offsets) - 1

    def lines(self):
        """List of (k, 3) arrays, one per line."""
        return [self.points[a:b] for a, b in zip(self.offsets[:-1], self.offsets[1:])]


# Lines closer than the separation stop only when nearly parallel (within 30 degrees):
# the lines of the other directions of an N-field cross them by design.
_PARALLEL = np.cos(np.pi / 6)


def _cross(a, b):
    return (np.conj(a) * b).imag


def _cross_face(bundle, unit, corners, origin, f, point, direction, entry_edge):
    """One step of every live line: straight across its face ``f`` ((k,) int64) from
    ``point`` ((k, 3)) along vector ``direction`` of ``unit`` ((nF, N) unit intrinsic
    vectors), to the edge it leaves by (not ``entry_edge``, the one it came in by).

    Returns (stuck (k,) bool: no exit, the exit point (k, 3), the exit edge (k,), the face
    beyond it ((k,), -1 at the boundary), the heading (k, 3) extrinsic, and the vector
    (k,) of the face beyond closest to the heading transported into it)."""
    mesh = bundle.mesh
    rows = np.arange(len(f))
    z = bundle.to_intrinsic(f, point - origin[f])
    w = unit[f, direction]
    A = corners[f]
    B = corners[f][:, [1, 2, 0]]
    edge = B - A
    denom = _cross(w[:, None], edge)
    rel = A - z[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = _cross(rel, edge) / denom
        s = _cross(rel, w[:, None]) / denom
    is_entry = mesh.FE[f] == entry_edge[:, None]
    valid = (np.abs(denom) > 1e-300) & (t > -1e-12) & (s >= -1e-9) & (s <= 1 + 1e-9) & ~is_entry
    t = np.where(valid, t, np.inf)
    j = np.argmin(t, axis=1)
    t_exit = t[rows, j]
    stuck = ~np.isfinite(t_exit) | (np.abs(w) == 0)
    s_exit = np.clip(s[rows, j], 0.0, 1.0)
    a = mesh.F[f, j]
    b = mesh.F[f, (j + 1) % 3]
    exit_point = mesh.V[a] + s_exit[:, None] * (mesh.V[b] - mesh.V[a])
    e = mesh.FE[f, j]
    other = np.where(mesh.EF[e, 0] == f, mesh.EF[e, 1], mesh.EF[e, 0])

    # transport the direction into the next face and pick the closest vector there
    w3 = bundle.to_extrinsic(f, w)
    g = np.maximum(other, 0)
    wg = bundle.to_intrinsic(g, w3)
    score = (unit[g] * np.conj(wg)[:, None]).real
    new_dir = np.argmax(score, axis=1)
    return stuck, exit_point, e, other, w3, new_dir


def trace_streamlines(
    field,
    n_seeds=None,
    spacing=None,
    seeding="poisson",
    separation=None,
    max_steps=None,
    seed=0,
):
    """Seed and trace streamlines of every vector of a face-based field.

    From every seed, one line per direction (N lines) runs straight across each face along
    the current vector and continues in the next face along the vector closest to the
    transported one. A line stops at the boundary, on entering a face that touches a
    singular vertex, when it comes closer than ``separation`` to a nearly parallel line from
    another seed, where the vector in a face points back across the edge the line came in
    by (the field runs along that edge), or after ``max_steps`` faces.

    Parameters
    ----------
    field : CartesianField on a FaceTangentBundle
    n_seeds : int, optional
        Number of seeds for uniform seeding (default: about nF / 50).
    spacing : float, optional
        Seed spacing for Poisson-disk seeding (default: from ``n_seeds``).
    seeding : {"poisson", "uniform"}
    separation : float, optional
        Minimal distance to other lines (default: half the seed spacing).
    max_steps : int, optional
        Faces crossed at most (default: 4 sqrt(nF)).
    seed : int
        Random seed.

    Returns
    -------
    Streamlines
    """
    bundle = field.bundle
    if bundle.element_kind != "face":
        raise UnsupportedError("Streamlines are traced on face-based fields.")
    mesh = bundle.mesh
    nF = mesh.n_faces
    total_area = mesh.face_areas.sum()
    if n_seeds is None:
        n_seeds = max(1, nF // 50)
    if spacing is None:
        spacing = np.sqrt(total_area / max(1, n_seeds))
    if separation is None:
        separation = 0.5 * spacing
    if max_steps is None:
        max_steps = int(4 * np.sqrt(nF)) + 10
    if seeding == "poisson":
        seed_faces, seed_points = sample_poisson_disk(mesh, spacing, seed)
    elif seeding == "uniform":
        seed_faces, seed_points = sample_uniform(mesh, n_seeds, seed)
    else:
        raise ValueError(f"seeding must be 'poisson' or 'uniform', not {seeding!r}")

    if field.sing_local_cycles is None:
        field = principal_matching(field)
    raw = field.raw
    length = np.abs(raw)
    unit = np.divide(raw, length, out=np.zeros_like(raw), where=length > 0)
    N = field.N
    near_singularity = np.zeros(nF, dtype=bool)
    is_singular = np.zeros(len(mesh.V), dtype=bool)
    is_singular[field.sing_local_cycles] = True
    near_singularity[np.any(is_singular[mesh.F], axis=1)] = True

    origin = mesh.V[mesh.F[:, 0]]
    corners = bundle.to_intrinsic(
        np.repeat(np.arange(nF), 3), (mesh.V[mesh.F] - origin[:, None, :]).reshape(-1, 3)
    ).reshape(nF, 3)

    n_lines = len(seed_faces) * N
    line_seed = np.repeat(np.arange(len(seed_faces)), N)
    line_direction = np.tile(np.arange(N), len(seed_faces))
    face = seed_faces[line_seed].copy()
    point = seed_points[line_seed].copy()
    direction = line_direction.copy()
    entry_edge = np.full(n_lines, -1, dtype=np.int64)
    alive = np.ones(n_lines, dtype=bool)

    rec_line = [np.arange(n_lines)]
    rec_point = [point.copy()]
    rec_face = [face.copy()]
    rec_dir = [direction.copy()]
    rec_heading = [bundle.to_extrinsic(face, unit[face, direction])]
    tree, tree_seed, tree_heading = None, None, None
    for step in range(max_steps):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        f = face[idx]
        stuck, exit_point, e, other, w3, new_dir = _cross_face(bundle, unit, corners, origin, f, point[idx],
                                                               direction[idx], entry_edge[idx])
        g = np.maximum(other, 0)

        point[idx] = np.where(stuck[:, None], point[idx], exit_point)
        rec_line.append(idx[~stuck])
        rec_point.append(exit_point[~stuck])
        rec_face.append(np.where(other >= 0, other, f)[~stuck])
        rec_dir.append(np.where(other >= 0, new_dir, direction[idx])[~stuck])
        rec_heading.append(w3[~stuck])

        stop = stuck | (other < 0)
        stop |= near_singularity[g] & (other >= 0)
        if tree is not None:
            k = min(16, tree.n)
            dist, nb = tree.query(exit_point, k=k, distance_upper_bound=separation)
            dist, nb = dist.reshape(len(idx), -1), nb.reshape(len(idx), -1)
            found = np.isfinite(dist)
            nb = np.minimum(nb, tree.n - 1)
            parallel = np.abs(np.einsum("ikj,ij->ik", tree_heading[nb], w3)) > _PARALLEL
            foreign = tree_seed[nb] != line_seed[idx][:, None]
            stop |= np.any(found & foreign & parallel, axis=1)
        face[idx] = np.where(other >= 0, other, f)
        direction[idx] = np.where(other >= 0, new_dir, direction[idx])
        entry_edge[idx] = e
        alive[idx[stop]] = False
        if step % 4 == 3:
            all_points = np.concatenate(rec_point)
            tree = cKDTree(all_points)
            tree_seed = line_seed[np.concatenate(rec_line)]
            tree_heading = np.concatenate(rec_heading)

    line_of = np.concatenate(rec_line)
    order = np.argsort(line_of, kind="stable")
    counts = np.bincount(line_of, minlength=n_lines)
    return Streamlines(
        points=np.concatenate(rec_point)[order],
        offsets=np.r_[0, np.cumsum(counts)].astype(np.int64),
        point_face=np.concatenate(rec_face)[order].astype(np.int64),
        point_direction=np.concatenate(rec_dir)[order].astype(np.int64),
        line_seed=line_seed.astype(np.int64),
        line_direction=line_direction.astype(np.int64),
    )
