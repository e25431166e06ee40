"""Matching of fields across adjacencies, effort, and the indices of cycles.

Example: poincare-Hopf: the indices of bumpy's field add up to N times its Euler characteristic

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> field = core.CartesianField.from_extrinsic(bundle, core.read_raw_field("../shared/data/bumpy.rawfield")[1])
>>> matched = core.principal_matching(field)
>>> int(matched.sing_indices.sum()) == 4 * mesh.euler_characteristic
True
"""

from dataclasses import replace

import numpy as np

from .errors import FieldError, UnsupportedError


def _wrap(angle):
    """Angles reduced to [-pi, pi]."""
    return angle - 2 * np.pi * np.rint(angle / (2 * np.pi))


def _angles(field):
    """Angles of every vector in its space (n_spaces, N), of the connection (nA,), and the
    vectors' angles gathered at both ends of every adjacency."""
    bundle = field.bundle
    theta = np.angle(field.raw)
    return theta[bundle.adjacency[:, 0]], theta[bundle.adjacency[:, 1]], np.angle(bundle.connection)


def _effort_for(theta_f, theta_g, gamma, matching):
    """Sum over k of the rotation from transported vector k to vector k + matching."""
    N = theta_f.shape[1]
    idx = (np.arange(N)[None, :] + matching[:, None]) % N
    rotation = np.take_along_axis(theta_g, idx, axis=1) - theta_f - gamma[:, None]
    return _wrap(rotation).sum(axis=1)


def effort_to_indices(bundle, effort, N):
    """Index numerators of every cycle: ``round((H @ effort + N * curvature) / 2 pi)``.

    Parameters
    ----------
    bundle : TangentBundle
    effort : (nA,) float64
    N : int

    Returns
    -------
    (n_cycles,) int64
    """
    total = bundle.cycles @ effort + N * bundle.cycle_curvature
    return np.rint(total / (2 * np.pi)).astype(np.int64)


def _with_matching(field, matching, effort):
    bundle = field.bundle
    indices = effort_to_indices(bundle, effort, field.N)
    local = indices[: bundle.n_local_cycles]
    singular = np.flatnonzero(local)
    return replace(
        field,
        matching=matching.astype(np.int64),
        effort=effort,
        cycle_indices=indices,
        sing_local_cycles=bundle.local_cycle_elements[singular],
        sing_indices=local[singular],
    )


def with_matching(field, matching):
    """The field with a given matching attached, and the effort, cycle indices and
    singularities that follow from it (as :func:`principal_matching` does for its own).

    Parameters
    ----------
    field : CartesianField
    matching : (nA,) int64

    Returns
    -------
    CartesianField
    """
    matching = np.asarray(matching, dtype=np.int64).ravel()
    if matching.shape != (len(field.bundle.adjacency),):
        raise FieldError(f"Expected one matching per adjacency ({len(field.bundle.adjacency)}).")
    return _with_matching(field, matching % field.N, _effort_for(*_angles(field), matching % field.N))


def matching_for_rotations(field, rotations):
    """(nA,) int64 matching that takes vector 0 to the vector whose rotation from its
    parallel transport is nearest ``rotations`` (nA,) radians (which may exceed pi / N)."""
    theta_f, theta_g, gamma = _angles(field)
    rotations = np.asarray(rotations, dtype=np.float64)
    return np.argmin(np.abs(_wrap(theta_g - theta_f[:, :1] - gamma[:, None] - rotations[:, None])), axis=1)


def principal_matching(field):
    """Matching of least effort, and the singularities it implies.

    Across every adjacency, vector 0 is matched to the vector it reaches with the
    smallest rotation from its parallel transport; the matching is then shifted by whole
    turns so that the effort (the sum of the N rotation angles) lies in [-pi, pi]. Local
    cycles of boundary vertices do not exist; the index of every boundary loop is in
    ``boundary_indices``, and the indices of local cycles and boundary loops add up to
    ``N * chi``.

    Parameters
    ----------
    field : CartesianField

    Returns
    -------
    CartesianField
        A new one (same representation) carrying ``matching``, ``effort``,
        ``cycle_indices`` and the singular local cycles.
    """
    theta_f, theta_g, gamma = _angles(field)
    first = _wrap(theta_g - (theta_f[:, :1] + gamma[:, None]))
    m0 = np.argmin(np.abs(first), axis=1)
    effort = _effort_for(theta_f, theta_g, gamma, m0)
    turns = np.rint(effort / (2 * np.pi)).astype(np.int64)
    return _with_matching(field, m0 - turns, effort - 2 * np.pi * turns)


def curl_matching(field):
    """Matching that minimises the curl across every inner edge (face bundles only).

    For each adjacency the cyclic shift m minimising ``sum_k <u_g[k + m] - u_f[k], e>^2``
    is chosen (e the shared edge, written in each face's basis); effort and indices then
    follow from that matching as in :func:`principal_matching`.

    Parameters
    ----------
    field : CartesianField on a FaceTangentBundle

    Returns
    -------
    CartesianField
        With ``matching``, ``effort``, ``cycle_indices`` and the singularities.
    """
    along_f, along_g = edge_components(field, "curl_matching")
    N = field.N
    cost = np.stack(
        [np.sum((np.roll(along_g, -m, axis=1) - along_f) ** 2, axis=1) for m in range(N)], axis=1
    )
    matching = np.argmin(cost, axis=1)
    return _with_matching(field, matching, _effort_for(*_angles(field), matching))


def curl(field):
    """Curl of every matched pair of vectors across every inner edge.

    Parameters
    ----------
    field : CartesianField on a FaceTangentBundle
        Its ``matching`` is used (principal matching if it has none).

    Returns
    -------
    (nA, N) float64
    """
    along_f, along_g = edge_components(field, "curl")
    if field.matching is None:
        field = principal_matching(field)
    N = field.N
    idx = (np.arange(N)[None, :] + field.matching[:, None]) % N
    return np.take_along_axis(along_g, idx, axis=1) - along_f


def edge_components(field, what="This operation"):
    """Components of every vector along the shared inner edge (EV0 -> EV1, not normalised)
    in the two faces of every adjacency: two (nA, N) float64 arrays (face bundles only)."""
    bundle = field.bundle
    if not bundle.has_cochain_complex:
        raise UnsupportedError(f"{what} needs a face-based tangent bundle.")
    f, g = bundle.adjacency[:, 0], bundle.adjacency[:, 1]
    ef, eg = bundle.edge_coordinates()
    raw = field.raw
    return (raw[f] * np.conj(ef)[:, None]).real, (raw[g] * np.conj(eg)[:, None]).real
